"""What the vertical model costs: real-time factor of the full moving model with
the vertical DOFs off, the thesis's three masses, and the seed-001 structure
coupled to the rope model (:mod:`liftsim_ros.physics.coupled_vertical`).

The trip is :mod:`liftsim_ros.bench.speed`'s: the thesis high-rise lift (or the
same shaft roped 2:1), 236 m at 4 m/s (a = j = 1.8), harmonic thesis sway, nonlinear stretching, guides off
while travelling. Each variant runs the modal stepper at its default step
(0.1 s, error-controlled sub-steps) and, as a reference, at an eighth of it (12.5 ms); the error is the
largest difference of the rope displacement relative to the walls (V − ξ at
s = 1/4, 1/2, 3/4 of every section, both planes, every 0.1 s) over its
largest value, and for the coupled variants the same for the car (frame)
vertical displacement. The real-time factor is simulated seconds per wall
second on one core (set OPENBLAS_NUM_THREADS=1).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from liftsim_ros.bench.speed import _build, _observe, _run_stepper
from liftsim_ros.errors import ConfigError
from liftsim_ros.physics.config import load_lift_case
from liftsim_ros.physics.coupled_vertical import lift_params_nroping
from liftsim_ros.physics.model import RopeCarModel
from liftsim_ros.physics.vertical_nroping import load_vertical_params

CONFIG_DIR = Path(__file__).resolve().parent.parent.parent / "config"
DEFAULT_VERTICAL_CONFIG = CONFIG_DIR / "vertical_1to1.yaml"
VERTICAL_2TO1 = CONFIG_DIR / "vertical_2to1.yaml"
VARIANTS: tuple[str, ...] = (
    "off", "thesis", "seed001", "seed001_modal", "seed001_2to1", "seed001_2to1_speed", "seed001_2to1_sheave_falls"
)


def run_vertical_bench(
    config: str,
    n_modes: int = 4,
    vertical_config: str | Path | None = None,
    log: Callable[[str], None] = print,
    reference: bool = True,
) -> list[dict[str, object]]:
    """One dict per variant: DOFs, steps, wall time, RTF, errors.

    Variants: ``off`` (``vertical: false``), ``thesis`` (three masses),
    ``seed001`` (coupled, seed-001 element dampers), ``seed001_modal``
    (coupled, modal ζ_long damping instead), ``seed001_2to1`` (the same shaft
    roped 2:1 with ``config/vertical_2to1.yaml``: pulleys and terminals in
    series, every fall a lateral section, sheave held), ``seed001_2to1_speed``
    (that, with the PI speed controller on the sheave) and
    ``seed001_2to1_sheave_falls`` (held, only the falls over the traction
    sheave as lateral sections: ``lateral_falls: sheave``).
    """
    base = load_lift_case(config)
    vcfg = Path(vertical_config) if vertical_config is not None else DEFAULT_VERTICAL_CONFIG
    if not vcfg.is_file():
        raise ConfigError("vertical_config", str(vcfg), "seed-001 vertical YAML not found")
    out: list[dict[str, object]] = []
    for variant in VARIANTS:
        if variant == "off":
            case = base.with_options(vertical=False, vertical_model="thesis", vertical_config=None)
        elif variant == "thesis":
            case = base.with_options(vertical=True, vertical_model="thesis", vertical_config=None)
        elif variant.startswith("seed001_2to1"):
            drive = "speed_controller" if variant.endswith("_speed") else "held"
            falls = "sheave" if variant.endswith("_sheave_falls") else "all"
            case = base.with_options(
                vertical=True, vertical_model="seed001", vertical_config=str(VERTICAL_2TO1), vertical_drive=drive,
                lateral_falls=falls,
            )
        else:
            case = base.with_options(vertical=True, vertical_model="seed001", vertical_config=str(vcfg))
        model, inputs, t_end = _build(case, n_modes)
        if variant == "seed001_modal":  # the same structure with modal instead of element damping
            guides_on = bool(model.n_junctions[0])
            params = lift_params_nroping(case, load_vertical_params(vcfg), guides_on, damping="modal")
            model = RopeCarModel(params)
        t_eval = np.arange(0.0, t_end, 0.1)
        log(f"vertical={variant}: modal stepper, h = 0.1 s, over {t_end:.1f} s ({model.n_dof} DOFs) ...")
        wall0 = time.perf_counter()
        q, wall, steps = _run_stepper(model, inputs, t_eval, t_end, 0.1)
        total = time.perf_counter() - wall0
        row: dict[str, object] = {
            "vertical": variant,
            "n_modes": n_modes,
            "n_dof": model.n_dof,
            "n_vert": model.n_vert,
            "sim_s": round(t_end, 3),
            "steps": steps,
            "wall_s": round(wall, 4),
            "rtf": round(t_end / wall, 2),
            "ms_per_step": round(1e3 * total / max(steps, 1), 3),
        }
        if reference:
            log(f"vertical={variant}: reference, h = 12.5 ms ...")
            q_ref, _, _ = _run_stepper(model, inputs, t_eval, t_end, 0.0125)
            y_ref = _observe(model, inputs, t_eval, q_ref)
            y = _observe(model, inputs, t_eval, q)
            row["rope_rel_error"] = float(f"{np.max(np.abs(y - y_ref)) / np.max(np.abs(y_ref)):.3e}")
            if model.n_vert:
                vb = model.vert_base
                ref_car = q_ref[:, vb]
                row["car_vertical_rel_error"] = float(
                    f"{np.max(np.abs(q[:, vb] - ref_car)) / max(np.max(np.abs(ref_car)), 1e-300):.3e}"
                )
                row["car_vertical_max_m"] = float(f"{np.max(np.abs(ref_car)):.4e}")
        out.append(row)
    return out
