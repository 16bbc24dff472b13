"""The kernel's warm-up on two processes (physics/warm_up.py): what decides it, and a helper that fails."""

from __future__ import annotations

import logging
import sys

import pytest

from liftsim_ros.physics import warm_up as wu


@pytest.mark.parametrize(("raw", "jobs"), [("1", 1), ("2", 2), (" 2 ", 2), ("0", 1)])
def test_the_jobs_variable_sets_the_process_count(monkeypatch: pytest.MonkeyPatch, raw: str, jobs: int) -> None:
    monkeypatch.setenv(wu.JOBS_ENV, raw)
    assert wu._default_jobs() == jobs


def test_a_jobs_variable_that_is_not_a_number_means_one_process(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setenv(wu.JOBS_ENV, "two")
    with caplog.at_level(logging.WARNING, logger=wu.__name__):
        assert wu._default_jobs() == 1
    assert "LIFTSIM_COMPILE_JOBS='two' is not an integer" in caplog.text


def test_without_the_variable_two_processes_on_two_cores(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(wu.JOBS_ENV, raising=False)
    monkeypatch.setattr(wu.os, "cpu_count", lambda: 1)
    assert wu._default_jobs() == 1
    monkeypatch.setattr(wu.os, "cpu_count", lambda: 8)
    assert wu._default_jobs() == 2


def test_the_cache_is_cold_until_it_holds_the_step_loop(tmp_path: object) -> None:
    from pathlib import Path

    cache = Path(str(tmp_path))
    assert wu.cache_is_cold(cache)
    (cache / "kernel.assemble-650.py311.nbi").write_bytes(b"")
    assert wu.cache_is_cold(cache)  # the shared half alone: the modal half still compiles
    (cache / "kernel_loop.modal_advance-266.py311.nbi").write_bytes(b"")
    assert not wu.cache_is_cold(cache)


def test_the_shared_entries_go_to_the_first_process_that_claims_them(tmp_path: object) -> None:
    claims = str(tmp_path)
    assert wu.claim(claims)  # the first asks: it compiles them
    assert not wu.claim(claims)  # the other does not
    assert not wu.claim(claims)
    assert wu.claim(None)  # one process: it compiles everything
    assert wu.claim(str(tmp_path) + "/no/such/dir")  # an unusable directory: compile (at worst twice)


def test_the_ready_line_releases_the_caller_and_a_clean_exit_is_quiet(caplog: pytest.LogCaptureFixture) -> None:
    code = f"print('compiling ...'); print({wu.PHYSICS_READY!r}, flush=True); import sys; sys.stdin.read()"
    helper = wu._Helper.start([sys.executable, "-c", code])
    assert helper is not None
    helper.wait_for(wu.PHYSICS_READY)  # returns on the line, while the helper still runs (reading its empty stdin)
    with caplog.at_level(logging.WARNING, logger=wu.__name__):
        helper.finish()
    assert helper.proc.returncode == 0
    assert caplog.text == ""
    assert not helper.err_path.exists()


def test_a_helper_that_fails_is_reported_with_its_error(caplog: pytest.LogCaptureFixture) -> None:
    code = "import sys; sys.stderr.write('numba exploded\\n'); sys.exit(3)"
    helper = wu._Helper.start([sys.executable, "-c", code])
    assert helper is not None
    helper.wait_for(wu.PHYSICS_READY)  # returns at the end of its output: the caller then compiles what is missing
    with caplog.at_level(logging.WARNING, logger=wu.__name__):
        helper.finish()
    assert "kernel compile helper failed (exit 3)" in caplog.text
    assert "numba exploded" in caplog.text
    assert not helper.err_path.exists()


def test_a_helper_that_cannot_start_means_one_process(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.WARNING, logger=wu.__name__):
        assert wu._Helper.start(["/nonexistent/liftsim-python"]) is None
    assert "did not start" in caplog.text


_NO_COMPILE_AFTER_WARM_UP = """
from numba.core import event
from liftsim_ros.physics.warm_up import warm_up
from liftsim_ros.physics.builders import build_lift
from liftsim_ros.physics.config import default_case_path, load_lift_case
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip
from liftsim_ros.physics.modal_stepper import ModalStepper
from liftsim_ros.physics.stepper import MidpointStepper
from liftsim_ros.physics.sway import CubicModeShape, HarmonicSway

with event.install_recorder("numba:compile") as rec:
    warm_up()
    # another model than the warm-up's (N = 4, a longer trip): the same argument types, so nothing compiles
    case = load_lift_case(default_case_path()).with_options(n_modes=4)
    trip = SCurveTrip.plan(1.0, 60.0, DriveLimits(4.0, 1.0, 1.5))
    model, inputs = build_lift(case, trip, HarmonicSway(0.2, 0.25, 0.05, 0.3), CubicModeShape(), moving=True)
    ModalStepper(model, inputs, kernel="numba").advance_to(3.0)
    per_step = ModalStepper(model, inputs, kernel="numba")
    per_step.use_compiled_loop = False  # the path of the inputs the loop does not cover
    per_step.advance_to(1.0)
    MidpointStepper(model, inputs, kernel="numba").advance_to(0.5)
names = sorted({e.data["dispatcher"].py_func.__qualname__ for _, e in rec.buffer
                if e.is_start and e.data["dispatcher"].py_func.__module__.startswith("liftsim_ros")})
print("compiled:", ",".join(names))
"""


def test_after_a_warm_up_a_new_process_compiles_nothing() -> None:
    """Every function the steppers call is in numba's cache after one warm-up (a first process compiles
    it if it is not yet), so a second process's steppers, on another model, compile nothing."""
    import subprocess

    first = subprocess.run([sys.executable, "-c", "from liftsim_ros.physics.warm_up import warm_up; warm_up()"],
                           capture_output=True, text=True, timeout=900, check=False)  # fmt: skip
    assert first.returncode == 0, first.stderr[-3000:]
    second = subprocess.run([sys.executable, "-c", _NO_COMPILE_AFTER_WARM_UP], capture_output=True, text=True,
                            timeout=900, check=False)  # fmt: skip
    assert second.returncode == 0, second.stderr[-3000:]
    assert second.stdout.strip().splitlines()[-1] == "compiled:", second.stdout
