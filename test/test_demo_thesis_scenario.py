"""The monitors in the thesis scenario, end to end through the whole graph.

``liftsim demo`` (building_sway, drive_profile, twin, monitors, recorder on lock-step
sim time) for the up trip 0 → 236 m at 4 m/s under the thesis sway: the resonance
monitor must flag the car-side ropes where the model's own resonance map puts
the primary crossings with the 0.30 Hz in-plane sway — the suspension rope near
71.5 m and the compensating rope near 90 m (mode 1) and 203 m (mode 2). (The
thesis reads ≈50, ≈100 and ≈200 m off its Ch. 5 figures; test_physics_published
documents why the suspension-rope figure differs.) With the building at rest the
same graph raises nothing.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from liftsim_ros.batch.findings import read_findings
from liftsim_ros.physics.config import default_case_path, load_lift_case
from liftsim_ros.physics.modes import resonance_map

pytestmark = pytest.mark.slow


def _demo(out: Path, duration_s: float, *extra: str) -> Path:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.run(
        [sys.executable, "-m", "liftsim_ros.cli", "demo", "--duration", str(duration_s), "--out", str(out),
         "--domain", str(20 + os.getpid() % 40), "--no-report", "--no-control", *extra],
        capture_output=True, text=True, timeout=900, env=env, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out / "1-no-control"


@pytest.fixture(scope="module")
def crossings() -> dict[tuple[str, int], float]:
    rmap = resonance_map(load_lift_case(default_case_path()), n_heights=119)
    return {
        (c.section, c.mode): c.car_height_m for c in rmap.crossings if c.kind == "primary" and c.plane == "in_plane"
    }


def test_resonance_flagged_where_the_physics_says(tmp_path: Path, crossings: dict[tuple[str, int], float]) -> None:
    bag = _demo(tmp_path / "sway", 68.0)  # the up trip: 1 s start delay + 62.2 s
    eps = read_findings(bag).resonance
    assert eps, "no resonance episode at all"

    def flagged(rope: str, height_m: float, band_m: float = 12.0) -> bool:
        return any(
            e.rope == rope and e.plane == "in_plane" and e.level == 2 and abs(e.car_m - height_m) < band_m
            for e in eps
        )

    for (section, mode), h in ((("susp_car", 1), 71.5), (("comp_car", 1), 90.4), (("comp_car", 2), 202.8)):
        assert crossings[(section, mode)] == pytest.approx(h, abs=1.0)  # the map itself
        assert flagged(section, crossings[(section, mode)]), (
            f"{section} mode {mode}: no ERROR near {crossings[(section, mode)]:.1f} m; episodes: "
            + "; ".join(f"{e.rope}/{e.plane} {e.level} at {e.car_m:.0f} m" for e in eps)
        )


def test_building_at_rest_raises_nothing(tmp_path: Path) -> None:
    f = read_findings(_demo(tmp_path / "calm", 30.0, "--no-sway"))
    assert f.impact == [] and f.resonance == [], f.text()
    assert f.monitored, "the impact monitor reported nothing"
