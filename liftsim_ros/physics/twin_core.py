"""The twin's engine: one object that both the ROS twin node and the batch runner drive.

:class:`TwinCore` owns the model and its stepper, takes live inputs (a drive
plan, sway samples) and produces plain-number snapshots: modal state, the rope
displacement relative to the shaft walls, its instantaneous and running
envelopes, natural frequencies, the car's accelerations. :meth:`TwinCore.forecast`
runs a copy of the model over a planned trip, faster than real time, under a
sway estimate, and returns the predicted worst rope amplitudes.

Nothing here imports rclpy: the same numbers come out live and in batch.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from liftsim_ros.physics.builders import SwaySource, build_lift
from liftsim_ros.physics.config import LiftCase
from liftsim_ros.physics.frequency_table import SectionFrequencyTable, section_frequency_table
from liftsim_ros.physics.galerkin import shape_matrix
from liftsim_ros.physics.modal_stepper import ModalStepper
from liftsim_ros.physics.model import PLANES, Array, InputFrame
from liftsim_ros.physics.modes import FrequencyAnalyser
from liftsim_ros.physics.stepper import make_stepper
from liftsim_ros.physics.sway import CubicModeShape, EulerBernoulliModeShape, HarmonicSway


class Profile(Protocol):
    """A drive profile: ``sample(t) -> (pos_m, vel_m_s, acc_m_s2, jerk_m_s3)`` and its phases."""

    @property
    def t_end_s(self) -> float: ...

    @property
    def phases(self) -> list[tuple[float, float, float]]: ...

    def sample(self, t_s: float) -> tuple[float, float, float, float]: ...


class PlanProfile:
    """A drive profile rebuilt exactly from its knots (phase boundaries).

    Between knots the jerk is constant, so position is the cubic through the
    knot state: p(t) = p0 + v0 τ + a0 τ²/2 + j τ³/6 with j = (a1 − a0)/Δt. This
    is how a plan travels on ``/drive/plan`` (one trajectory point per knot).
    """

    def __init__(self, t_s: Array, pos_m: Array, vel_m_s: Array, acc_m_s2: Array):
        self.t = np.asarray(t_s, dtype=float)
        self.p = np.asarray(pos_m, dtype=float)
        self.v = np.asarray(vel_m_s, dtype=float)
        self.a = np.asarray(acc_m_s2, dtype=float)
        if self.t.ndim != 1 or self.t.size < 1 or not (self.t.shape == self.p.shape == self.v.shape == self.a.shape):
            raise ValueError("plan knots: t, pos, vel, acc must be 1-D arrays of one length >= 1")
        if np.any(np.diff(self.t) < 0):
            raise ValueError("plan knots: times must not decrease")
        dt = np.diff(self.t)
        with np.errstate(divide="ignore", invalid="ignore"):
            self.j = np.where(dt > 0, np.diff(self.a) / np.where(dt > 0, dt, 1.0), 0.0)
        self._tl = self.t.tolist()

    @classmethod
    def from_profile(cls, profile: Profile) -> PlanProfile:
        knots = sorted({t for ph in profile.phases for t in ph[:2]})
        if not knots:
            pos = profile.sample(0.0)[0]
            return cls(np.array([0.0]), np.array([pos]), np.zeros(1), np.zeros(1))
        states = np.array([profile.sample(t)[:3] for t in knots])
        return cls(np.array(knots), states[:, 0], states[:, 1], states[:, 2])

    @property
    def t_end_s(self) -> float:
        return float(self.t[-1])

    @property
    def t0_s(self) -> float:
        return float(self.t[0])

    @property
    def target_m(self) -> float:
        return float(self.p[-1])

    @property
    def phases(self) -> list[tuple[float, float, float]]:
        return [(float(self.t[k]), float(self.t[k + 1]), float(self.j[k])) for k in range(self.t.size - 1)]

    def sample(self, t_s: float) -> tuple[float, float, float, float]:
        if t_s <= self._tl[0]:
            return (float(self.p[0]), 0.0, 0.0, 0.0)
        k = bisect.bisect_right(self._tl, t_s) - 1
        if k >= self.t.size - 1:
            return (float(self.p[-1]), float(self.v[-1]), float(self.a[-1]), 0.0)
        tau = t_s - self._tl[k]
        j = float(self.j[k])
        a0, v0 = float(self.a[k]), float(self.v[k])
        return (
            float(self.p[k]) + v0 * tau + 0.5 * a0 * tau * tau + j * tau**3 / 6.0,
            v0 + a0 * tau + 0.5 * j * tau * tau,
            a0 + j * tau,
            j,
        )

    @property
    def moving(self) -> bool:
        return bool(np.ptp(self.p) > 0.0)


class LiveSway:
    """Sway from a stream of samples (t, [[S, Ṡ, S̈] in-plane, out-of-plane]).

    Linear interpolation between the two samples around t; holds the newest
    sample after it (the twin never extrapolates a trend); samples older than
    ``keep_s`` behind the newest are dropped.
    """

    def __init__(self, keep_s: float = 30.0):
        self.keep_s = keep_s
        self._t: list[float] = []
        self._s: list[Array] = []
        self._period_s: float | None = None  # cached; reset by push

    def push(self, t_s: float, s23: Array) -> None:
        if self._t and t_s <= self._t[-1]:
            return
        self._t.append(float(t_s))
        self._s.append(np.asarray(s23, dtype=float).reshape(2, 3))
        self._period_s = None
        while len(self._t) > 2 and self._t[-1] - self._t[0] > self.keep_s:
            self._t.pop(0)
            self._s.pop(0)

    @property
    def newest_s(self) -> float:
        return self._t[-1] if self._t else -math.inf

    @property
    def period_s(self) -> float | None:
        """The stream's sample period (s): the median of the last (up to 16) stamp intervals; None
        before two samples. The median, so one lost sample does not stretch it."""
        if self._period_s is None and len(self._t) >= 2:
            self._period_s = float(np.median(np.diff(self._t[-17:])))
        return self._period_s

    def sample(self, t_s: float) -> Array:
        if not self._t:
            return np.zeros((2, 3))
        if t_s >= self._t[-1]:
            return self._s[-1].copy()
        if t_s <= self._t[0]:
            return self._s[0].copy()
        k = bisect.bisect_right(self._t, t_s) - 1
        t0, t1 = self._t[k], self._t[k + 1]
        w = (t_s - t0) / (t1 - t0)
        return (1.0 - w) * self._s[k] + w * self._s[k + 1]


@dataclass
class TwinSnapshot:
    """What the twin knows at one instant (SI; arrays indexed plane, section, ...).

    ``rel_m``: rope displacement relative to the shaft walls, V − ξ(z), at the
    envelope points, shape ``(2, n_sections, n_points)``; ``z_m`` their heights,
    shape ``(n_sections, n_points)``; ``worst_m`` / ``worst_z_m``: the largest
    |relative displacement| per plane and section and its height; ``radial_m``
    the largest sqrt(V_rel² + W_rel²) per section; ``freq_hz``: instantaneous
    rope frequencies ``(2, n_sections, N)``; ``car_acc_m_s2``: the car's
    acceleration (in-plane, out-of-plane, vertical incl. the drive's; the car body on its isolation
    blocks when the case couples seed 001's vertical structure).
    """

    t_s: float
    car: tuple[float, float, float, float]
    sway: Array
    q: Array
    v: Array
    modal: Array
    modal_rate: Array
    rel_m: Array
    abs_m: Array
    z_m: Array
    worst_m: Array
    worst_z_m: Array
    radial_m: Array
    freq_hz: Array
    vertical_m: Array
    car_acc_m_s2: Array
    steps: int
    status: str


@dataclass
class ForecastResult:
    """Predicted worst rope amplitudes over a planned trip (per plane and section).

    ``worst_m``, ``at_time_s`` and ``at_car_height_m`` have shape ``(2, n_sections)``;
    ``crossings`` are (time_s, car_height_m, section, plane, mode, kind) of the
    resonance conditions the plan passes; ``wall_s`` is what the forecast cost.
    """

    t_start_s: float
    t_end_s: float
    worst_m: Array
    at_time_s: Array
    at_car_height_m: Array
    crossings: list[tuple[float, float, str, str, int, str]] = field(default_factory=list)
    wall_s: float = 0.0
    sway_freq_hz: tuple[float, float] = (0.0, 0.0)
    sway_amp_m: tuple[float, float] = (0.0, 0.0)


def mode_shape_of(case: LiftCase) -> CubicModeShape | EulerBernoulliModeShape:
    return EulerBernoulliModeShape() if case.installation.building.mode_shape == "euler_bernoulli" else CubicModeShape()


class TwinCore:
    """Model + stepper + derived outputs for the 1:1 lift.

    Parameters
    ----------
    case : the installation and scenario.
    sway : the sway source (harmonic, stochastic, sampled or :class:`LiveSway`).
    profile : the drive profile; replace it with :meth:`set_profile`.
    n_points : points per section at which the displacement field is sampled.
    moving : the travelling-car (guides-off) model (default: unless the trip is 'stationary').
    vibration_rate_hz : rate of the car-vibration record (:meth:`take_vibration`, >= 256 Hz for
        the ISO 18738-1 weightings; 0 = none), sampled while advancing.
    energy_check : the stepper's growth sentinel ('reject' | 'flag' | 'off'; None: the stepper's default).
    """

    _vib_t_s: float  # the car-vibration grid is recorded up to this time

    def __init__(
        self,
        case: LiftCase,
        sway: SwaySource,
        profile: Profile,
        t0_s: float = 0.0,
        dt_s: float | None = None,
        n_points: int = 21,
        moving: bool | None = None,
        method: str = "modal",
        q0: Array | None = None,
        v0: Array | None = None,
        vibration_rate_hz: float = 0.0,
        energy_check: str | None = None,
    ):
        self.case = case
        self.shape = mode_shape_of(case)
        if moving is None:
            moving = case.scenario.trip.kind != "stationary"
        self._moving = moving
        self.model, self.inputs = build_lift(case, profile, sway, self.shape, moving)
        self.stepper = make_stepper(self.model, self.inputs, method, t0_s, q0, v0, dt_s, energy_check=energy_check)
        self.s_points = np.linspace(0.0, 1.0, n_points)
        self._phi = shape_matrix(case.scenario.model.n_modes, self.s_points)
        self.shaft = self.inputs.shaft
        # the vertical DOF the passengers ride on: the car body on its isolation blocks (seed 001),
        # else the car (thesis model)
        names = self.model.params.vertical_names
        self._car_body = names.index("y_ca_m") if "y_ca_m" in names else 0
        # the contract's four sections (an n:1 sling's other falls are in the model, not published)
        self.n_published = min(4, self.model.params.n_sections)
        self.envelope_m = np.zeros((2, self.n_published, n_points))
        self._analyser: FrequencyAnalyser | None = None
        self._freq_table: SectionFrequencyTable | None = None  # section_frequency_table(case), on first use
        self._modal_index: Array | None = None
        self._sec_index = np.arange(self.n_published)[None, :]
        self._init_vibration(float(vibration_rate_hz), t0_s)

    # -- inputs -----------------------------------------------------------
    @property
    def t_s(self) -> float:
        return self.stepper.t_s

    def set_profile(self, profile: Profile) -> None:
        """A new drive profile from now on (integration that ran ahead is redone)."""
        self.settle_checks()
        self.inputs.motion = profile
        self._resync()

    def set_sway(self, sway: SwaySource) -> None:
        self.settle_checks()
        self.inputs.sway = sway
        self._resync()

    def settle_checks(self) -> None:
        """Run the stepper's pending growth check (the midpoint stepper checks a step's energy balance
        after it, so the live twin can publish first; :meth:`MidpointStepper.settle_balance`)."""
        settle = getattr(self.stepper, "settle_balance", None)
        if settle is not None:
            settle()

    def _resync(self) -> None:
        resync = getattr(self.stepper, "resync", None)
        if resync is not None:
            resync()

    def reset_envelope(self) -> None:
        self.envelope_m[:] = 0.0

    def advance_to(self, t_s: float) -> None:
        """Integrate to ``t_s`` (recording the car vibration on its grid on the way)."""
        if self.vibration_rate_hz <= 0.0 or t_s <= self._vib_t_s:
            self.stepper.advance_to(t_s)
            return
        rate = self.vibration_rate_hz
        k0 = math.floor(self._vib_t_s * rate + 1e-9) + 1
        k1 = math.floor(t_s * rate + 1e-9)
        grid = [k / rate for k in range(k0, k1 + 1)]
        st = self.stepper
        if self._vib_dense:  # the stepper's dense output: every grid time is an interpolation in a step
            for tg in grid:
                st.advance_to(tg)
                self._vib_record(tg, st.last_acc[self._vib_idx])
            st.advance_to(t_s)
        else:  # no dense output (midpoint): linear between the steps' accelerations
            t_prev, a_prev = st.t_s, st.last_acc[self._vib_idx].copy()
            st.advance_to(t_s)
            a_new = st.last_acc[self._vib_idx]
            for tg in grid:
                w = (tg - t_prev) / (t_s - t_prev) if t_s > t_prev else 1.0
                self._vib_record(tg, (1.0 - w) * a_prev + w * a_new)
        self._vib_t_s = t_s

    # -- car vibration ------------------------------------------------------
    def _init_vibration(self, rate_hz: float, t0_s: float) -> None:
        if not (math.isfinite(rate_hz) and rate_hz >= 0.0):
            raise ValueError(f"vibration_rate_hz = {rate_hz!r}: must be a finite rate >= 0 Hz")
        self.vibration_rate_hz = rate_hz
        self._vib_dense = isinstance(self.stepper, ModalStepper)
        juncs = {pl: d for pl, d, _, _, _ in self.model._junc_idx}
        model = self.model
        vert = model.vert_base + self._car_body if model.n_vert else -1
        # DOFs whose acceleration the car feels: lateral junction (or -1: prescribed sway), vertical body (or -1)
        self._vib_dofs = (juncs.get(0, -1), juncs.get(1, -1), vert)
        self._vib_idx = np.array([max(d, 0) for d in self._vib_dofs], dtype=int)
        self._vib_t_s = t0_s
        self._vib_t: list[float] = []
        self._vib_a: list[Array] = []
        self._vib_end: tuple[float, Array] | None = None  # (t, prescribed lateral car acc) at the last take

    def _vib_record(self, t_s: float, dof_acc: Array) -> None:
        self._vib_t.append(t_s)
        self._vib_a.append(np.array(dof_acc, dtype=float))

    def take_vibration(self) -> tuple[Array, Array]:
        """The car's acceleration (in-plane, out-of-plane, vertical; as in :attr:`TwinSnapshot.car_acc_m_s2`)
        on the uniform ``vibration_rate_hz`` grid since the last call: times ``(n,)`` and values ``(n, 3)``.

        The model DOFs' accelerations come from the stepper's dense output (the modal stepper's
        quintic Hermite interpolant; linear between steps for the midpoint stepper), the drive's
        acceleration from its profile at each instant, and a prescribed lateral car motion
        (guides off: the sway at the car) linearly between the calls (a sub-Hz signal).
        """
        t = np.array(self._vib_t, dtype=float)
        out = np.zeros((t.size, 3))
        if t.size:
            a = np.array(self._vib_a)
            cached = getattr(self, "_frame_cache", None)
            fr = cached if cached is not None and cached.t_s == self.stepper.t_s else self.frame()
            end_now = fr.end_xi[:, 0, 1, 2].astype(float)
            t_prev, end_prev = self._vib_end if self._vib_end is not None else (fr.t_s, end_now)
            w = np.clip((t - t_prev) / (fr.t_s - t_prev), 0.0, 1.0) if fr.t_s > t_prev else np.ones(t.size)
            for p in range(2):
                if self._vib_dofs[p] >= 0:
                    out[:, p] = a[:, p]
                else:
                    out[:, p] = (1.0 - w) * end_prev[p] + w * end_now[p]
            drive = np.array([self.inputs.motion.sample(float(tk))[2] for tk in t])
            out[:, 2] = drive + (a[:, 2] if self._vib_dofs[2] >= 0 else 0.0)
            self._vib_end = (fr.t_s, end_now)
        self._vib_t, self._vib_a = [], []
        return t, out

    # -- outputs ----------------------------------------------------------
    @property
    def analyser(self) -> FrequencyAnalyser:
        if self._analyser is None:
            self._analyser = FrequencyAnalyser(self.case)
        return self._analyser

    def frame(self) -> InputFrame:
        """The input frame at the core's time (the midpoint stepper's own when it made it for its check)."""
        frame_at = getattr(self.stepper, "frame_at", None)
        if frame_at is not None:
            return frame_at(self.stepper.t_s)
        return self.inputs.frame(self.stepper.t_s)

    def snapshot(self) -> TwinSnapshot:
        st = self.stepper
        fr = self.frame()
        self._frame_cache = fr
        model = self.model
        nm = model.params.n_modes
        n_sec = self.n_published
        rel, absolute, z = self._relative(fr)
        abs_rel = np.abs(rel)
        np.maximum(self.envelope_m, abs_rel, out=self.envelope_m)
        k = np.argmax(abs_rel, axis=2)
        worst = abs_rel.max(axis=2)
        worst_z = z[self._sec_index, k]
        radial = np.sqrt(rel[0] ** 2 + rel[1] ** 2).max(axis=1)
        if self._modal_index is None:  # the published sections' lateral modal DOFs, (2, n_sec, N)
            self._modal_index = np.array(
                [np.arange(model.lat_base[p], model.lat_base[p] + n_sec * nm).reshape(n_sec, nm) for p in range(2)]
            )
        modal = st.q[self._modal_index]
        modal_rate = st.v[self._modal_index]
        # the model's own eigenfrequencies at the car height: the resonance map's computation, tabulated
        # along the travel once per case (physics/frequency_table.py), car parked
        if self._freq_table is None:
            self._freq_table = section_frequency_table(self.case)
        freq = self._freq_table.hz(float(fr.car[0]))[:, :n_sec, :nm]
        vert = st.q[model.vert_base : model.vert_base + model.n_vert].copy()
        acc = self._car_acceleration(fr)
        return TwinSnapshot(
            st.t_s,
            fr.car,
            fr.sway.copy(),
            st.q.copy(),
            st.v.copy(),
            modal,
            modal_rate,
            rel,
            absolute,
            z,
            worst,
            worst_z,
            radial,
            freq,
            vert,
            acc,
            st.stats.steps,
            st.status,
        )

    def _relative(self, fr: InputFrame, q: Array | None = None) -> tuple[Array, Array, Array]:
        """(V − ξ, V, z) at the sample points of the published sections, each ``(2, n_sec, n_points)``
        but z ``(n_sec, n_points)``, for the state ``q`` (default: the stepper's) at frame ``fr``."""
        model = self.model
        n_sec = self.n_published
        bnd = model.boundary_motion(fr)
        a = model.section_coeffs(model.extended(self.stepper.q if q is None else q, bnd))[:, :n_sec]
        absolute = a @ self._phi.T
        z = fr.z_top_m[:n_sec, None] - np.outer(fr.length_m[:n_sec], self.s_points)
        s_rel = (z / model.params.building_height_m).reshape(-1)
        psi = np.asarray(self.shape.value(s_rel)).reshape(z.shape)
        return absolute - psi[None] * fr.sway[:, 0][:, None, None], absolute, z

    def worst_now(self) -> tuple[Array, float]:
        """The forecast's part of :meth:`snapshot`: (max |V − ξ| over the sample points per plane and
        section ``(2, n_sec)``, car height m) now, without the snapshot's other outputs."""
        fr = self.frame()
        rel, _, _ = self._relative(fr)
        return np.abs(rel).max(axis=2), float(fr.car[0])

    def worst_along(self, times_s: Array) -> tuple[Array, Array] | None:
        """:meth:`advance_to` then :meth:`worst_now` at each of the ascending ``times_s``, with the stepper's
        outputs made in one call (``advance_through``, the modal stepper's compiled loop): (worst
        ``(n, 2, n_sec)``, car heights ``(n,)``), or None where the stepper or the car-vibration record
        needs the calls one by one."""
        through = getattr(self.stepper, "advance_through", None)
        if through is None or self.vibration_rate_hz > 0.0:
            return None
        t_out = np.empty(len(times_s))
        out = through(times_s, t_out)
        worst = np.empty((len(times_s), 2, self.n_published))
        heights = np.empty(len(times_s))
        for k, t in enumerate(t_out):
            fr = self.inputs.frame(float(t))  # the frame worst_now takes: at the stepper's output time
            rel, _, _ = self._relative(fr, out[k, 0])
            worst[k] = np.abs(rel).max(axis=2)
            heights[k] = float(fr.car[0])
        return worst, heights

    def _car_acceleration(self, fr: InputFrame) -> Array:
        model, st = self.model, self.stepper
        out = np.zeros(3)
        juncs = [(pl, d) for pl, d, _, _, _ in model._junc_idx]
        for p in range(2):
            dof = next((d for pl, d in juncs if pl == p), None)
            out[p] = st.last_acc[dof] if dof is not None else fr.end_xi[p, 0, 1, 2]
        out[2] = fr.car[2] + (st.last_acc[model.vert_base + self._car_body] if model.n_vert else 0.0)
        return out

    def coupled_frequencies_hz(self, height_m: float) -> tuple[Array, Array]:
        """Car-side coupled (guides on) ``(2, 4)`` and vertical ``(3,)`` frequencies at a car height."""
        return self.analyser.car_side_hz(height_m, 4), self.analyser.vertical_hz(height_m)

    # -- forecast ---------------------------------------------------------
    def forecast(
        self,
        profile: Profile,
        sway_freq_hz: tuple[float, float],
        sway_amp_m: tuple[float, float],
        t_start_s: float | None = None,
        t_end_s: float | None = None,
        crossings: list[tuple[float, float, str, str, int, str]] | None = None,
    ) -> ForecastResult:
        """Run the planned trip faster than real time under a harmonic sway estimate.

        Starts from the current state (or rest if ``t_start_s`` is before it)
        and returns the worst |V − ξ| per plane and section with when and where.
        """
        t0 = self.stepper.t_s if t_start_s is None else t_start_s
        t1 = profile.t_end_s + 5.0 if t_end_s is None else t_end_s
        f_v, f_w = (max(f, 1e-3) for f in sway_freq_hz)
        sway = HarmonicSway(sway_amp_m[0], f_v, sway_amp_m[1], f_w)
        # the forecast's model is the case's default (moving unless the trip is 'stationary'):
        # the state carries over when that is the same model as this one
        moving = self.case.scenario.trip.kind != "stationary"
        same = t_start_s is None and self._moving == moving
        q0 = self.stepper.q.copy() if same else None
        v0 = self.stepper.v.copy() if same else None
        return forecast_trip(
            self.case, sway, profile, t0, t1, q0, v0, len(self.s_points), moving,
            crossings=crossings, sway_freq_hz=(f_v, f_w), sway_amp_m=sway_amp_m,
        )  # fmt: skip


def forecast_trip(
    case: LiftCase,
    sway: SwaySource,
    profile: Profile,
    t0_s: float,
    t1_s: float,
    q0: Array | None,
    v0: Array | None,
    n_points: int,
    moving: bool,
    method: str = "modal",
    crossings: list[tuple[float, float, str, str, int, str]] | None = None,
    sway_freq_hz: tuple[float, float] = (0.0, 0.0),
    sway_amp_m: tuple[float, float] = (0.0, 0.0),
) -> ForecastResult:
    """Run a planned trip from a given state under a given sway, faster than real time.

    Returns the worst |V − ξ| per plane and section over 0.1 s output steps, with the
    time and car height at which it occurred. ``sway_freq_hz``/``sway_amp_m`` only label
    the result (the sway estimate the forecast was made under).
    """
    import time

    wall0 = time.perf_counter()
    twin = TwinCore(case, sway, profile, t0_s, None, n_points, moving=moving, method=method, q0=q0, v0=v0)
    n_sec = twin.n_published
    worst = np.zeros((2, n_sec))
    at_t = np.zeros((2, n_sec))
    at_h = np.zeros((2, n_sec))
    times = []
    t = t0_s
    while t < t1_s - 1e-9:
        t = min(t + 0.1, t1_s)
        times.append(t)
    along = twin.worst_along(np.array(times))
    for k, t in enumerate(times):
        if along is None:
            twin.advance_to(t)
            worst_m, car_h = twin.worst_now()
        else:
            worst_m, car_h = along[0][k], float(along[1][k])
        better = worst_m > worst
        worst = np.where(better, worst_m, worst)
        at_t = np.where(better, t, at_t)
        at_h = np.where(better, car_h, at_h)
    return ForecastResult(
        t0_s, t1_s, worst, at_t, at_h, crossings or [], time.perf_counter() - wall0, sway_freq_hz, sway_amp_m
    )


def string_frequencies_hz(fr: InputFrame, mass_per_length_kg_m: Array, n_modes: int) -> Array:
    """Instantaneous frequencies of every section, plane and mode (Hz), shape ``(2, n_sections, N)``.

    Axially moving taut string at the section's mean tension:
    f_n = n/(2L) sqrt(T/m) (1 − m w²/T). (The coupled car side and the
    vertical system come from :class:`~liftsim_ros.physics.modes.FrequencyAnalyser`.)
    """
    t_mean = 0.5 * (fr.tension_top_n + fr.tension_bot_n)
    c = np.sqrt(t_mean / mass_per_length_kg_m)
    f1 = c / (2.0 * fr.length_m) * (1.0 - mass_per_length_kg_m * fr.w_m_s**2 / t_mean)
    n = np.arange(1, n_modes + 1)
    out = f1[:, None] * n[None, :]
    return np.stack([out, out])


def plan_crossings(
    plan: Profile, analyser: FrequencyAnalyser, sway_hz: tuple[float, float], dt_s: float = 0.25
) -> list[tuple[float, float, str, str, int, str]]:
    """Times and car heights along a plan where primary or parametric conditions are met.

    Uses the stationary uncoupled rope frequencies at the car height (the
    moving corrections are of order m w²/T, below 0.1 % at 4 m/s).
    """
    t0 = plan.phases[0][0] if plan.phases else 0.0
    times = np.arange(t0, plan.t_end_s + dt_s, dt_s)
    heights = np.array([plan.sample(float(t))[0] for t in times])
    cache: dict[float, Array] = {}
    freqs = []
    for h in heights:
        key = round(float(h), 0)
        if key not in cache:
            cache[key] = analyser.section_hz(min(max(key, 0.0), analyser.case.installation.geometry.travel_m))
        freqs.append(cache[key])
    f = np.array(freqs)  # (n_t, 2, 4, N)
    out = []
    names = analyser.section_names
    for p, plane in enumerate(PLANES):
        fs = sway_hz[p]
        for i, name in enumerate(names):
            for k in range(f.shape[3]):
                for factor, kind in ((1.0, "primary"), (2.0, "parametric")):
                    d = factor * f[:, p, i, k] - fs
                    for idx in np.nonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0)[0]:
                        w = d[idx] / (d[idx] - d[idx + 1])
                        out.append(
                            (
                                float(times[idx] + w * dt_s),
                                float(heights[idx] + w * (heights[idx + 1] - heights[idx])),
                                name,
                                plane,
                                k + 1,
                                kind,
                            )
                        )
    out.sort()
    return out


__all__ = [
    "ForecastResult",
    "LiveSway",
    "PlanProfile",
    "TwinCore",
    "TwinSnapshot",
    "forecast_trip",
    "plan_crossings",
    "string_frequencies_hz",
]
