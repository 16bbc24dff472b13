"""Supervision of a running graph: a node gone silent and a dead executor thread are reported,
and ``liftsim run`` exits 1 with the reason when the graph cannot recover.

Wall-time graphs of drive_profile alone (cheap: no model); the watchdog is checked by hand
(:meth:`Watchdog.check`) so the test does not depend on its polling thread's timing.
"""

from __future__ import annotations

import argparse
import itertools
import threading
import time

import pytest
from ros_fixtures import domain_id

from liftsim_ros.commands import run as run_cmd
from liftsim_ros.nodes import graph as graph_mod
from liftsim_ros.nodes.graph import Graph, Watchdog


@pytest.fixture()
def g():
    gr = Graph(("drive_profile",), domain_id=domain_id(__name__), parameter_services=False)
    gr.start()
    yield gr
    gr.shutdown()


def _until(pred, timeout_s: float) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.05)
    return pred()


def test_silent_node_reported_then_given_up_then_recovered(g):
    lines: list[str] = []
    fatal: list[str] = []
    dog = Watchdog(g, silent_s=1.0, give_up_s=2.5, report=lines.append, on_fatal=fatal.append, startup_grace_s=0.0)
    assert _until(lambda: not dog.check(), 5.0)  # healthy: the drive's 100 Hz timer beats
    node = g["drive_profile"]
    g.executor.remove_node(node)  # no callback of it runs any more
    assert _until(lambda: any("drive_profile silent" in p for p in dog.check()), 5.0)
    assert any(line.startswith("liftsim watchdog: node drive_profile silent for") for line in lines)
    assert not fatal
    assert _until(lambda: bool(dog.check() and fatal), 5.0)
    assert "drive_profile silent" in fatal[0] and "for over 2.5 s" in fatal[0]
    g.executor.add_node(node)
    assert _until(lambda: not dog.check(), 5.0)
    assert lines[-1] == "liftsim watchdog: recovered: node drive_profile silent"


def test_dead_executor_thread_is_fatal_at_once(g):
    fatal: list[str] = []
    dog = Watchdog(g, silent_s=3.0, give_up_s=60.0, report=lambda s: None, on_fatal=fatal.append)
    assert not dog.check()
    g.executor.shutdown(timeout_sec=2.0)  # the spin thread ends while the context is still up
    assert _until(lambda: not g.spinning, 5.0)
    probs = dog.check()
    assert probs and probs[0].startswith("executor thread died") and fatal
    assert "cannot recover" in fatal[0]


def test_liftsim_run_exits_1_with_the_reason(monkeypatch, capsys):
    """``liftsim run`` whose executor dies under it: the watchdog gives up and run() returns 1."""
    real_start = Graph.start

    def start_then_kill(self):
        out = real_start(self)
        threading.Timer(2.0, lambda: self.executor.shutdown(timeout_sec=2.0)).start()
        return out

    monkeypatch.setattr(graph_mod.Graph, "start", start_then_kill)
    p = argparse.ArgumentParser()
    run_cmd.add_arguments(p)
    args = p.parse_args(["--no-monitors", "--duration", "60", "--status-every", "100",
                         "--domain-id", str(domain_id(__name__) % 100 + 100)])  # fmt: skip
    t0 = time.monotonic()
    assert run_cmd.run(args) == 1
    assert time.monotonic() - t0 < 50.0  # it did not wait for --duration
    err = capsys.readouterr().err
    assert "cannot recover" in err and "executor thread died" in err


@pytest.mark.slow
def test_overloaded_twin_resyncs_instead_of_holding_the_executor():
    """Wall time: a twin whose integration is starved (each advance takes 0.4 s of wall time) falls more
    than resync_after_s behind; it restarts at the clock from its state (counted, WARN), never holds the
    executor for the whole backlog, and its output stamps keep increasing."""
    from ros_fixtures import Probe

    from liftsim_ros.io import messages as m

    gr = Graph(("building_sway", "drive_profile", "twin"), domain_id=domain_id(__name__) + 1,
               params={"twin": {"forecast": False}})  # fmt: skip
    gr.start()
    try:
        probe = gr.add_node(Probe(gr.context, ["/twin/car/imu"]))
        twin = gr["twin"]
        assert _until(lambda: twin.core is not None and probe.count("/twin/car/imu") > 20, 60.0)
        core = twin.core
        real = core.advance_to

        def starved(t_s: float) -> None:
            time.sleep(0.4)
            real(t_s)

        resyncs, skipped = twin.resyncs, twin.skipped_backlog_s  # (a loaded machine may resync at start-up)
        core.advance_to = starved
        assert _until(lambda: twin.resyncs > resyncs, 30.0)
        assert twin.core is not core and twin.skipped_backlog_s - skipped > 2.0
        level, message, values = twin.status.current()
        assert level >= 1 and values["resyncs"] == twin.resyncs, message
        # the overloaded WARN is among the twin's checks (the published message is the worst one, and
        # on a loaded host the lag's ERROR may outrank it)
        checks = twin._health_checks()
        assert any(lvl >= 1 and "overloaded" in why for lvl, why in checks), (message, checks)
        n = probe.count("/twin/car/imu")
        assert _until(lambda: probe.count("/twin/car/imu") > n + 20, 30.0)  # serving again
        stamps = [m.time_to_ns(x.header.stamp) for x in probe.get("/twin/car/imu")]
        assert all(b > a for a, b in itertools.pairwise(stamps))
    finally:
        gr.shutdown()
