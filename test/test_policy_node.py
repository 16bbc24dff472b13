"""The policy node on the lock-step graph (building_sway, drive_profile, policy; in process, own domain).

- ``none``: a trip request runs: the drive takes the car to the requested height.
- ``threshold``: a harmonic sway whose level (√2 × RMS = its amplitude) is above ``park_m``
  takes the car out of service: it goes to ``park_floor_m`` and stands there, a trip request
  is held (never sent to the drive), and the node reports ``parked`` (WARN) on /diagnostics.
- gated (the controller gate): the sim clock stands at a control instant while the controller
  withholds its answer and moves on once it answers; the policy node, gated, answers each step.

Every wait is on a condition (sim-time bound, generous wall bound), never a fixed delay.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import pytest
from rclpy.node import Node
from ros_fixtures import Probe, domain_id
from std_msgs.msg import Float64, Header

from liftsim_ros.io import messages as m
from liftsim_ros.nodes import ros_env
from liftsim_ros.nodes.graph import Graph, LockstepClock

SWAY = {"source": "harmonic", "amp_in_plane_m": 0.2, "freq_in_plane_hz": 1.0, "amp_out_of_plane_m": 0.1,
        "freq_out_of_plane_hz": 0.8}  # fmt: skip
DRIVE = {"start_m": 0.0, "trips": [0.0], "start_delay_s": 0.0}  # the drive's own script: a zero-length leg
WALL_LIMIT_S = 120.0  # generous: a loaded 2-core host


class Requester(Node):
    """Publishes /lift/trip_request (the dispatcher's side)."""

    def __init__(self, context: Any):
        super().__init__("test_dispatcher", context=context)
        self.pub = self.create_publisher(Float64, "/lift/trip_request", ros_env.topic_qos("/lift/trip_request"))

    def request(self, target_m: float) -> None:
        self.pub.publish(Float64(data=float(target_m)))


@contextmanager
def lockstep(policy: str, policy_params: str = "", gated: bool = False, extra: dict | None = None
             ) -> Iterator[tuple[Graph, Any, Probe, Requester]]:  # fmt: skip
    node_params = {"policy": policy, "policy_params": policy_params, "gated": gated, **(extra or {})}
    params = {"building_sway": SWAY, "drive_profile": DRIVE, "policy": node_params}
    g = Graph(("building_sway", "drive_profile", "policy"), use_sim_time=True, params=params,
              domain_id=domain_id(__name__), parameter_services=False, background=False)  # fmt: skip
    g.start()
    try:
        probe = Probe(g.context, ["/drive/command", "/drive/speed_limit", "/diagnostics", "/controller/answer"])
        g.add_node(probe)
        req = Requester(g.context)
        g.add_node(req)
        yield g, g["policy"], probe, req
    finally:
        g.shutdown()


def run_until(clock: LockstepClock, cond: Callable[[], bool], max_sim_s: float) -> bool:
    """Step the clock until ``cond()`` (True) or ``max_sim_s`` more sim seconds / the wall limit (False)."""
    end = clock.t_s + max_sim_s
    wall_end = time.monotonic() + WALL_LIMIT_S
    while clock.t_s < end and time.monotonic() < wall_end:
        if cond():
            return True
        clock.step()
    return bool(cond())


def car_m(node: Any) -> float:
    return node.host.car[0] if node.host.car is not None else math.nan


def test_none_runs_a_requested_trip() -> None:
    with lockstep("none") as (g, node, probe, req):
        clock = LockstepClock(g, dt_s=0.01)
        assert run_until(clock, lambda: node.host.car is not None and node.host.counts.decisions >= 2, 5.0)
        req.request(40.0)
        assert run_until(clock, lambda: node.host.counts.approved == 1, 3.0), node.report()
        assert run_until(clock, lambda: abs(car_m(node) - 40.0) < 0.01 and node.host.car_idle(), 40.0), car_m(node)
        commands = [x.data for x in probe.get("/drive/command")]
        assert commands == [40.0]
        assert node.host.counts.held == 0 and node.host.mode == "normal"
        clock.close()


def test_threshold_parks_the_car_in_a_storm_and_holds_requests() -> None:
    params = "{slow_m: 0.05, park_m: 0.1, calm_s: 600.0, reduced_speed_m_s: 2.0, park_floor_m: 20.0}"
    with lockstep("threshold", params) as (g, node, probe, req):
        clock = LockstepClock(g, dt_s=0.01)
        # the sway level (√2 × RMS over the window) reaches the 0.2 m amplitude: parked at 20 m
        assert run_until(clock, lambda: node.host.mode == "parked", 10.0), node.report()
        level = node.host.observation(clock.t_ns).sway_level_m
        assert level >= 0.1, level
        assert run_until(clock, lambda: abs(car_m(node) - 20.0) < 0.01 and node.host.car_idle(), 40.0), car_m(node)
        req.request(60.0)
        assert run_until(clock, lambda: node.host.counts.held_out_of_service >= 3, 10.0), node.report()
        assert node.host.pending == 60.0
        assert [x.data for x in probe.get("/drive/command")] == [20.0]  # only the parking move
        assert abs(car_m(node) - 20.0) < 0.01  # the request was not run
        assert min(x.data for x in probe.get("/drive/speed_limit")) == 2.0  # parked at the reduced speed
        statuses = probe.statuses("liftsim/policy")
        assert run_until(clock, lambda: any(s.message.startswith("out of service") for s in probe.statuses(
            "liftsim/policy")), 3.0), [s.message for s in statuses[-3:]]  # fmt: skip
        assert m.level_of(probe.statuses("liftsim/policy")[-1]) == m.WARN
        clock.close()


class WithholdingController(Node):
    """Answers /controller/step only while ``release`` is set."""

    def __init__(self, context: Any):
        super().__init__("test_controller", context=context)
        self.release = threading.Event()
        self.requests: list[int] = []
        self.pub = self.create_publisher(Header, "/controller/answer", ros_env.topic_qos("/controller/answer"))
        self.create_subscription(Header, "/controller/step", self.on_step, ros_env.topic_qos("/controller/step"))

    def on_step(self, msg: Header) -> None:
        self.requests.append(m.time_to_ns(msg.stamp))
        if self.release.is_set():
            self.pub.publish(Header(stamp=msg.stamp, frame_id=self.get_name()))


def test_gated_clock_waits_for_the_controller_answer() -> None:
    from liftsim_ros.nodes.controller_gate import ControllerGate

    with lockstep("none") as (g, _node, _probe, _req):
        ctl = WithholdingController(g.context)
        g.add_node(ctl)
        gate = ControllerGate(g, control_period_s=0.5, dt_s=0.01, answer_timeout_s=60.0, request_resend_s=0.05)
        stepped = threading.Event()
        err: list[BaseException] = []

        def first_period() -> None:
            try:
                while gate.t_ns < m.s_to_ns(0.5):
                    gate.step()  # the step to 0.5 s waits for the answer
                stepped.set()
            except BaseException as exc:
                err.append(exc)

        # in process: the gate spins the executor in the calling thread, so it runs in a worker here
        th = threading.Thread(target=first_period, daemon=True)
        th.start()
        deadline = time.monotonic() + WALL_LIMIT_S
        while time.monotonic() < deadline and len(set(ctl.requests)) == 0 and not err:
            time.sleep(0.01)
        assert ctl.requests and not err, err
        # withheld: re-sent requests arrive, the clock stands at the control instant
        n0 = len(ctl.requests)
        while time.monotonic() < deadline and len(ctl.requests) < n0 + 3:
            time.sleep(0.01)
        assert len(ctl.requests) >= n0 + 3
        assert gate.waiting_for_ns == m.s_to_ns(0.5) and gate.t_ns == m.s_to_ns(0.5) and not stepped.is_set()
        assert set(ctl.requests) == {m.s_to_ns(0.5)}
        ctl.release.set()
        th.join(timeout=WALL_LIMIT_S)
        assert stepped.is_set() and not err, err
        assert gate.periods == 1
        # answered: the clock goes on to the next instant and waits there (the controller keeps answering)
        gate.run_until(1.2)
        assert gate.t_ns == m.s_to_ns(1.2) and gate.periods == 2
        assert set(ctl.requests) == {m.s_to_ns(0.5), m.s_to_ns(1.0)}
        gate.close()


def test_policy_node_gated_answers_each_control_period() -> None:
    from liftsim_ros.nodes.controller_gate import ControllerGate

    with lockstep("none", gated=True) as (g, node, probe, _req):
        gate = ControllerGate(g, control_period_s=1.0, dt_s=0.01, answer_timeout_s=60.0)
        gate.run_until(3.0)
        assert gate.periods == 3
        assert node.host.counts.decisions == 3  # one decision per control period, none in between
        assert node.answered_ns == m.s_to_ns(3.0)
        answers = {(m.time_to_ns(a.stamp), a.frame_id) for a in probe.get("/controller/answer")}
        assert {(m.s_to_ns(k), "policy") for k in (1.0, 2.0)} <= answers
        gate.close()


@pytest.mark.parametrize("bad", [-1.0, 1e6, math.nan])
def test_a_request_outside_the_shaft_is_rejected(bad: float) -> None:
    from liftsim_ros.physics.config import default_case_path, load_lift_case
    from liftsim_ros.study.live import PolicyHost

    host = PolicyHost(load_lift_case(str(default_case_path())), "none")
    host.on_drive(0, 0.0, 0.0, 0.0)
    assert host.on_trip_request(0, bad) == []
    assert host.counts.rejected_requests == 1 and host.pending is None
    level, message, _ = host.status()
    assert level == m.WARN and "/lift/trip_request" in message and "[0, 236.0]" in message


def test_run_options_route_trips_through_the_policy_node() -> None:
    import argparse

    from liftsim_ros.commands import run
    from liftsim_ros.errors import ConfigError

    p = argparse.ArgumentParser()
    run.add_arguments(p)
    args = p.parse_args(["--policy", "threshold", "--policy-params", "{slow_m: 0.05, park_m: 0.1}", "--trips", "60,0"])
    params = run.build_params(args)
    assert params["policy"] == {"policy": "threshold", "policy_params": "{slow_m: 0.05, park_m: 0.1}", "gated": False,
                                "use_modal_state": False, "requests": [60.0, 0.0]}  # fmt: skip
    start = params["drive_profile"]["start_m"]  # the drive's own script: one zero-length leg at its start
    assert params["drive_profile"] == {"start_m": start, "trips": [start], "start_delay_s": 0.0}
    assert "policy" in run.graph_nodes(args)
    gated = p.parse_args(["--controller", "policy", "--no-monitors"])
    assert run.build_params(gated)["policy"]["gated"] is True
    assert run.build_params(p.parse_args(["--policy", "forecast"]))["policy"]["use_modal_state"] is True
    assert run.graph_nodes(gated) == ["building_sway", "drive_profile", "twin", "policy"]
    assert "example_controller" in run.graph_nodes(p.parse_args(["--controller", "example_controller"]))
    with pytest.raises(ConfigError, match="policy_params"):
        run.build_params(p.parse_args(["--policy", "none", "--policy-params", "[1, 2]"]))


def test_example_controller_in_its_own_process_drives_the_gated_graph() -> None:
    """A controller in another process (over DDS, as a user's own node would run) answers every control
    period and its action reaches the drive: the sway estimate's 0.2 m is above its slow_amplitude_m."""
    import os
    import subprocess
    import sys

    from liftsim_ros.nodes.controller_gate import ControllerGate

    env = {**os.environ, "ROS_DOMAIN_ID": str(domain_id(__name__)), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    cmd = [sys.executable, "-m", "liftsim_ros.nodes.example_controller", "--ros-args", "-p", "slow_amplitude_m:=0.05"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        with lockstep("none", extra={"decision_rate_hz": 0.01}) as (g, _node, probe, _req):
            gate = ControllerGate(g, control_period_s=1.0, dt_s=0.01, answer_timeout_s=90.0)
            gate.run_until(4.0)
            assert gate.periods == 4
            answers = {(m.time_to_ns(a.stamp), a.frame_id) for a in probe.get("/controller/answer")}
            assert {(m.s_to_ns(k), "example_controller") for k in (1.0, 2.0, 3.0)} <= answers
            drive = g["drive_profile"]
            assert run_until(gate, lambda: drive.planner.limits.v_max_m_s == 2.0, 3.0), drive.planner.limits
            assert 2.0 in [x.data for x in probe.get("/drive/speed_limit")]
            gate.close()
    finally:
        proc.terminate()
        try:
            _, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
    assert proc.returncode in (0, -15), err.decode(errors="replace")[-2000:]


@pytest.mark.slow
def test_liftsim_run_gated_policy_with_the_twin_serves_the_scripted_trips() -> None:
    """The whole command on the core graph (the twin forecasts every plan in lock-step): the gated clock
    gets through every control period and the policy node sends both scripted trips to the drive."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    cmd = [sys.executable, "-m", "liftsim_ros.cli", "run", "--controller", "policy", "--policy", "none", "--trips",
           "40,0", "--duration", "30", "--no-monitors", "--status-every", "30", "--domain-id",
           str(domain_id(__name__ + ".cli"))]  # fmt: skip
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "30.0 s simulated" in r.stdout and "(30 control periods" in r.stdout, r.stdout[-2000:]
    assert "requests 2, approved 2, held 0" in r.stdout, r.stdout[-2000:]


def test_gated_clock_over_dds_with_two_controllers() -> None:
    """The gate on a graph spinning in its background thread (/clock over DDS, readiness polled) waits for
    both controllers it was told to expect: one answering alone does not move the clock."""
    from liftsim_ros.nodes.controller_gate import ControllerGate

    params = {"building_sway": SWAY, "drive_profile": DRIVE}
    g = Graph(("building_sway", "drive_profile", "example_controller"), use_sim_time=True, params=params,
              domain_id=domain_id(__name__ + ".dds"), parameter_services=False)  # fmt: skip
    g.start()
    try:
        other = WithholdingController(g.context)
        g.add_node(other)
        gate = ControllerGate(g, control_period_s=0.5, controllers=2, dt_s=0.01, answer_timeout_s=90.0,
                              request_resend_s=0.05)  # fmt: skip
        assert not gate.in_process
        err: list[BaseException] = []

        def first_period() -> None:
            try:
                gate.run_until(0.5)
            except BaseException as exc:
                err.append(exc)

        th = threading.Thread(target=first_period, daemon=True)
        th.start()
        assert g.wait_for(lambda: "example_controller" in gate.answered(m.s_to_ns(0.5)) or bool(err), WALL_LIMIT_S)
        assert not err, err
        assert g.wait_for(lambda: len(other.requests) >= 3, WALL_LIMIT_S)  # re-sent: still waiting
        assert gate.waiting_for_ns == m.s_to_ns(0.5) and th.is_alive()
        other.release.set()
        th.join(timeout=WALL_LIMIT_S)
        assert not th.is_alive() and not err, err
        assert gate.periods == 1 and gate.t_ns == m.s_to_ns(0.5)
        gate.close()
    finally:
        g.shutdown()
