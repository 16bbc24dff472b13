"""``liftsim frequencies <config>``: the resonance map along the travel, and the floors to avoid."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from liftsim_ros.commands.argtypes import bounded_float, bounded_int, existing_path, output_file

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from liftsim_ros.physics.modes import ResonanceMap

#: the convergence a frequency must reach for `liftsim frequencies` to call it converged
CONVERGENCE_TOL = 1e-3

#: the most car positions of a map (the eigen-analysis runs once per position)
MAX_HEIGHTS = 2000

TITLES = {
    "susp_car": "suspension, car side",
    "comp_car": "compensating, car side",
    "comp_cw": "compensating, cw side",
    "susp_cw": "suspension, cw side",
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", nargs="?", default=None, type=existing_path,
                   help="installation YAML (default: the embedded thesis case)")
    p.add_argument("--heights", type=bounded_int(2, MAX_HEIGHTS), default=237,
                   help=f"car positions along the travel, 2..{MAX_HEIGHTS} (default 237)")
    p.add_argument("--speed", type=bounded_float(0.0, 25.0, unit="m/s"), default=0.0,
                   help="car speed for the moving (gyroscopic) map, 0..25 m/s")
    p.add_argument("--modes", type=bounded_int(1, 32), default=None,
                   help="modes per section, 1..32 (default: the case's n_modes)")
    p.add_argument("--plot", type=output_file, default="resonance_map.png", help="PNG output path ('' for none)")
    p.add_argument("--band", type=bounded_float(0.0, 1000.0, lo_open=True, unit="m"), default=5.0,
                   help="floors within this distance (> 0 m) of a crossing are risky, m")
    p.add_argument("--json", action="store_true", help="print crossings and car-side curves as JSON")


def run(args: argparse.Namespace) -> int:
    from liftsim_ros.physics.config import default_case_path, load_lift_case
    from liftsim_ros.physics.convergence import modes_needed
    from liftsim_ros.physics.modes import floors_to_avoid, resonance_map

    args.config = args.config or str(default_case_path())
    case = load_lift_case(args.config)
    rmap = resonance_map(case, n_heights=args.heights, speed_m_s=args.speed, n_freqs=args.modes)
    risky = floors_to_avoid(rmap, case.installation.floors_m, args.band)
    need = modes_needed(case, n_freqs=4, tol=CONVERGENCE_TOL)
    if args.plot:
        plot_resonance_map(rmap, Path(args.plot), case.installation.name)
    if args.json:
        out = {
            "config": args.config,
            "sway_hz": {"in_plane": rmap.sway_hz[0], "out_of_plane": rmap.sway_hz[1]},
            "crossings": [c.as_dict() for c in rmap.crossings],
            "car_side_hz": {
                "car_height_m": rmap.heights_m.round(3).tolist(),
                "in_plane": rmap.car_side_hz[:, 0, :].round(5).T.tolist(),
                "out_of_plane": rmap.car_side_hz[:, 1, :].round(5).T.tolist(),
            },
            "floors_to_avoid_m": risky,
            "modes_needed_for_0p1_percent": {
                "n_modes": case.scenario.model.n_modes,
                "by_section_and_mode": {name: need[i].tolist() for i, name in enumerate(TITLES)},
            },
            "plot": args.plot or None,
        }
        print(json.dumps(out, indent=2))
        return 0
    print(format_report(rmap, risky, case.installation.floors_m))
    print("\n" + format_modes_needed(need, case.scenario.model.n_modes))
    if args.plot:
        print(f"\nplot: {args.plot}")
    return 0


def format_modes_needed(need: NDArray[np.int64], n_modes: int) -> str:
    """The N each section's modes 1-4 need for 0.1 % (the worst car height), against the case's N."""
    lines = [
        f"sine modes N each frequency needs to be within {CONVERGENCE_TOL:.1%} of the converged value "
        f"(worst along the travel; this case uses N = {n_modes}):",
        f"{'section':<9} " + " ".join(f"{'f' + str(k + 1):>4}" for k in range(need.shape[1])),
    ]
    for i, name in enumerate(TITLES):
        lines.append(f"{name:<9} " + " ".join(f"{int(n):>4}" for n in need[i]))
    short = sorted({k + 1 for k in range(need.shape[1]) if int(need[:, k].max()) > n_modes})
    lines.append(
        "all within 0.1 % at this N"
        if not short
        else f"at N = {n_modes}: mode(s) {', '.join(map(str, short))} not within 0.1 % (set scenario.model.n_modes "
        f"to {int(need.max())} for all four)"
    )
    return "\n".join(lines)


def format_report(rmap: ResonanceMap, risky: list[float], floors: tuple[float, ...]) -> str:
    import numpy as np

    h = rmap.heights_m
    lines = [
        f"sway: {rmap.sway_hz[0]:.3f} Hz in-plane, {rmap.sway_hz[1]:.3f} Hz out-of-plane"
        + (f"; car speed {rmap.speed_m_s:g} m/s" if rmap.speed_m_s else "; car parked"),
        "",
        "natural frequencies (Hz), in-plane, mode 1 of each section, and the coupled car side:",
        f"{'car m':>7} {'susp_car':>9} {'comp_car':>9} {'comp_cw':>9} {'susp_cw':>9} {'car-side 1':>11} "
        f"{'car-side 2':>11} {'vertical 1':>11}",
    ]
    for k in np.linspace(0, h.size - 1, min(13, h.size)).astype(int):
        f = rmap.section_hz[k, 0, :, 0]
        lines.append(
            f"{h[k]:7.1f} {f[0]:9.4f} {f[1]:9.4f} {f[2]:9.4f} {f[3]:9.4f} {rmap.car_side_hz[k, 0, 0]:11.4f} "
            f"{rmap.car_side_hz[k, 0, 1]:11.4f} {rmap.vertical_hz[k, 0]:11.4f}"
        )
    head = f"{'car m':>7}  {'kind':<14} {'section':<9} {'plane':<13} mode  f_n Hz"
    lines += ["", f"crossings ({len(rmap.crossings)}):", head]
    for c in rmap.crossings:
        lines.append(f"{c.car_height_m:7.1f}  {c.kind:<14} {c.section:<9} {c.plane:<13} {c.mode:>4}  {c.freq_hz:.4f}")
    lines += ["", "floors to avoid (parked car near a crossing): " + (", ".join(f"{f:g} m" for f in risky) or "none")]
    safe = [f for f in floors if f not in risky]
    lines.append("floors clear: " + (", ".join(f"{f:g} m" for f in safe) or "none"))
    return "\n".join(lines)


def plot_resonance_map(rmap: ResonanceMap, path: Path, title: str) -> None:
    """Frequencies against car height with the sway frequencies (like thesis Fig. 4.2)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = rmap.heights_m
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.5), sharey=True)
    ax = axes[0]
    for k in range(rmap.car_side_hz.shape[2]):
        ax.plot(h, rmap.car_side_hz[:, 0, k], lw=2, label=f"coupled car side, mode {k + 1}")
    ax.plot(h, rmap.section_hz[:, 0, 0, 0], "m--", lw=1.2, label="suspension f1 (car fixed)")
    ax.plot(h, rmap.section_hz[:, 0, 1, 0], "k--", lw=1.2, label="compensating f1 (car fixed)")
    ax.set_title("car side, in-plane (guides on)")
    panels = ((axes[1], (0, 1), "car side, uncoupled"), (axes[2], (2, 3), "counterweight side"))
    for ax2, secs, ttl in panels:
        for i in secs:
            for k in range(min(4, rmap.section_hz.shape[3])):
                ax2.plot(h, rmap.section_hz[:, 0, i, k], ("-" if i in (0, 3) else "--"), lw=1.2,
                         label=f"{TITLES[('susp_car', 'comp_car', 'comp_cw', 'susp_cw')[i]]} f{k + 1}")
        ax2.set_title(ttl + ", in-plane")
    for v in range(3):
        axes[2].plot(h, rmap.vertical_hz[:, v], ":", color="grey", lw=1.5, label="vertical modes" if v == 0 else None)
    for ax3 in axes:
        ax3.axhline(rmap.sway_hz[0], color="r", ls="-.", lw=1.2, label=f"sway in-plane {rmap.sway_hz[0]:.2f} Hz")
        ax3.axhline(rmap.sway_hz[1], color="b", ls="-.", lw=1.2, label=f"sway out-of-plane {rmap.sway_hz[1]:.2f} Hz")
        ax3.set_xlabel("car height above bottom landing (m)")
        ax3.set_ylim(0.0, 1.2)
        ax3.grid(alpha=0.3)
        ax3.legend(fontsize=7, loc="upper center")
    for c in rmap.crossings:
        if c.kind == "primary" and c.plane == "in_plane":
            axes[1 if c.section in ("susp_car", "comp_car") else 2].plot(c.car_height_m, c.freq_hz, "ko", ms=5)
    axes[0].set_ylabel("natural frequency (Hz)")
    fig.suptitle(f"{title}: natural frequencies vs car position (dots: primary resonance with in-plane sway)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
