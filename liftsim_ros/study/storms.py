"""Storms: building sway driven by a wind-speed history, and storms from recordings.

Synthetic storm (:class:`StormSway`), per plane d (in-plane, out-of-plane):

    S_d(t) = σ_d(U(t)) · x_d(t)

- ``x_d(t)``: unit-RMS narrow-band random motion, the response of the building mode
  (frequency f_d, damping ratio ζ_d) to a Davenport wind-load spectrum, synthesised by
  :class:`~liftsim_ros.physics.sway.StochasticSway` (seeded; exact RMS over the record);
- ``U(t)``: the wind-speed history (:class:`WindHistory`): a mean ``U_m(t)`` rising from
  ``calm_m_s`` to ``peak_m_s`` over ``ramp_s`` (C² quintic ramp), holding for ``peak_s``,
  falling back to ``calm_m_s`` over ``decay_s``, times a gust factor
  ``1 + I·g(t)`` with ``g`` a seeded unit-RMS sum of cosines with periods between
  ``gust_period_min_s`` and ``gust_period_max_s`` (``I`` = ``gust_intensity``);
- ``σ_d(U)``: the **response law** (:class:`ResponseLaw`)
  ``σ_d(U) = rms_ref_d · (U / ref_wind_m_s) ** exponent``: the RMS machine-room sway at
  the reference wind speed, scaled by a power of the wind speed. Along-wind resonant
  response grows roughly as U² (quasi-steady buffeting, exponent ≈ 2); across-wind
  (vortex) response faster (exponent 2.5–3.5); the exponent and the reference point are
  parameters of the storm, not constants of the code.

S, Ṡ, S̈ are exact derivatives of that product (the history and the gusts are smooth), so
the rope-end excitation is consistent. Storms from recordings:

- :func:`storm_from_accel_csv`: a CSV of top-floor accelerations with stamps (columns
  ``t_s`` or ``stamp_ns``, ``ax_m_s2``, ``ay_m_s2``), double-integrated drift-free by the
  monitors' :class:`~liftsim_ros.monitors.sway_estimate.AccelToDisplacement`;
- :func:`storm_from_bag`: the sway topics of any bag (``/building/sway/state``, else
  ``/building/sway/displacement``, else ``/building/sway/accel``), read with
  :class:`~liftsim_ros.io.BagReader`.

Both return a :class:`~liftsim_ros.physics.sway.SampledSway`, held at its last sample after
the record ends (the study's case duration is clipped to the record).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from liftsim_ros.errors import ConfigError
from liftsim_ros.physics.sway import SampledSway, StochasticSway, _smoothstep5

FloatArray = NDArray[np.float64]
TWO_PI = 2.0 * math.pi


def _num(name: str, value: Any, minimum: float = 0.0, strict: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(name, value, "must be a finite number")
    v = float(value)
    if v < minimum or (strict and v == minimum):
        raise ConfigError(name, value, f"must be {'>' if strict else '>='} {minimum:g}")
    return v


@dataclass(frozen=True)
class WindHistory:
    """Mean wind speed (m/s, at the reference height) over the storm, with gusts.

    Times in s from the storm's start: ramp ``[0, ramp_s]``, peak ``[ramp_s, ramp_s + peak_s]``,
    decay over the next ``decay_s``, calm after. ``gust_intensity`` I (0 = no gusts) is the
    RMS of the gust factor's fluctuation; gust periods are uniformly spread (seeded
    frequencies and phases) between ``gust_period_min_s`` and ``gust_period_max_s``.
    """

    calm_m_s: float = 5.0
    peak_m_s: float = 30.0
    ramp_s: float = 300.0
    peak_s: float = 600.0
    decay_s: float = 300.0
    gust_intensity: float = 0.15
    gust_period_min_s: float = 20.0
    gust_period_max_s: float = 300.0
    gust_components: int = 24
    seed: int = 0

    def __post_init__(self) -> None:
        _num("wind.calm_m_s", self.calm_m_s, 0.0, strict=True)
        _num("wind.peak_m_s", self.peak_m_s, 0.0, strict=True)
        for n in ("ramp_s", "peak_s", "decay_s", "gust_intensity"):
            _num(f"wind.{n}", getattr(self, n))
        if self.gust_intensity >= 0.5:
            raise ConfigError(
                "wind.gust_intensity", self.gust_intensity, "must be < 0.5 (the gust factor must stay > 0)"
            )
        lo = _num("wind.gust_period_min_s", self.gust_period_min_s, 0.0, strict=True)
        if _num("wind.gust_period_max_s", self.gust_period_max_s, 0.0, strict=True) < lo:
            raise ConfigError("wind.gust_period_max_s", self.gust_period_max_s, "must be >= gust_period_min_s")
        if not isinstance(self.gust_components, int) or self.gust_components < 1:
            raise ConfigError("wind.gust_components", self.gust_components, "must be an integer >= 1")
        if not isinstance(self.seed, int):
            raise ConfigError("wind.seed", self.seed, "must be an integer")
        rng = np.random.default_rng(self.seed)
        f = rng.uniform(1.0 / self.gust_period_max_s, 1.0 / self.gust_period_min_s, self.gust_components)
        ph = rng.uniform(0.0, TWO_PI, self.gust_components)
        # unit-RMS sum: each cosine has RMS 1/sqrt(2) -> amplitude sqrt(2/n)
        object.__setattr__(self, "_gw", TWO_PI * f)
        object.__setattr__(self, "_gph", ph)
        object.__setattr__(self, "_ga", math.sqrt(2.0 / self.gust_components))

    @property
    def duration_s(self) -> float:
        """End of the decay (s): the storm's natural length."""
        return self.ramp_s + self.peak_s + self.decay_s

    def mean(self, t_s: float) -> tuple[float, float, float]:
        """Mean wind U_m and its first two time derivatives at t_s (m/s, m/s², m/s³)."""
        du = self.peak_m_s - self.calm_m_s
        if t_s < self.ramp_s:
            if self.ramp_s <= 0.0:
                return self.peak_m_s, 0.0, 0.0
            r, r1, r2 = _smoothstep5(t_s / self.ramp_s)
            return self.calm_m_s + du * r, du * r1 / self.ramp_s, du * r2 / self.ramp_s**2
        t_d = t_s - self.ramp_s - self.peak_s
        if t_d <= 0.0:
            return self.peak_m_s, 0.0, 0.0
        if self.decay_s <= 0.0:
            return self.calm_m_s, 0.0, 0.0
        r, r1, r2 = _smoothstep5(t_d / self.decay_s)
        return self.peak_m_s - du * r, -du * r1 / self.decay_s, -du * r2 / self.decay_s**2

    def gust(self, t_s: float) -> tuple[float, float, float]:
        """Gust factor G = 1 + I·g(t) and its first two time derivatives."""
        if self.gust_intensity == 0.0:
            return 1.0, 0.0, 0.0
        w: FloatArray = self._gw  # type: ignore[attr-defined]
        arg = w * t_s + self._gph  # type: ignore[attr-defined]
        a = self.gust_intensity * self._ga  # type: ignore[attr-defined]
        c, s = np.cos(arg), np.sin(arg)
        return 1.0 + a * float(np.sum(c)), -a * float(np.dot(w, s)), -a * float(np.dot(w * w, c))

    def speed(self, t_s: float) -> tuple[float, float, float]:
        """Wind speed U = U_m·G and its first two time derivatives (m/s, m/s², m/s³)."""
        m0, m1, m2 = self.mean(t_s)
        g0, g1, g2 = self.gust(t_s)
        return m0 * g0, m1 * g0 + m0 * g1, m2 * g0 + 2.0 * m1 * g1 + m0 * g2


@dataclass(frozen=True)
class ResponseLaw:
    """RMS machine-room sway as a function of wind speed: σ = rms_ref_m · (U/ref_wind_m_s)^exponent.

    ``rms_ref_m`` is (in-plane, out-of-plane) in m at ``ref_wind_m_s`` (m/s).
    """

    ref_wind_m_s: float = 30.0
    rms_ref_m: tuple[float, float] = (0.10, 0.10)
    exponent: float = 2.0

    def __post_init__(self) -> None:
        _num("response.ref_wind_m_s", self.ref_wind_m_s, 0.0, strict=True)
        _num("response.exponent", self.exponent, 0.0, strict=True)
        if len(self.rms_ref_m) != 2:
            raise ConfigError("response.rms_ref_m", self.rms_ref_m, "must be [in_plane, out_of_plane] in m")
        for i, v in enumerate(self.rms_ref_m):
            _num(f"response.rms_ref_m[{i}]", v)

    def rms_m(self, u_m_s: float, u1: float = 0.0, u2: float = 0.0) -> FloatArray:
        """σ per plane and its first two time derivatives for U, U̇, Ü: shape (2, 3)."""
        k = self.exponent
        x = max(u_m_s, 1e-9) / self.ref_wind_m_s
        f = x**k
        g1 = k * u1 / max(u_m_s, 1e-9)  # σ̇/σ
        g2 = k * (u2 / max(u_m_s, 1e-9) + (k - 1.0) * (u1 / max(u_m_s, 1e-9)) ** 2)  # σ̈/σ
        ref = np.asarray(self.rms_ref_m, dtype=float)
        s = ref * f
        return np.stack([s, s * g1, s * g2], axis=1)


class StormSway:
    """A synthetic storm: a :class:`~liftsim_ros.physics.sway.SwaySource` (see the module docstring).

    Parameters: ``freq_hz`` (in-plane, out-of-plane) building modal frequencies (Hz);
    ``damping_ratio`` (one, or per plane); ``wind`` the history; ``response`` the law;
    ``seed`` of the narrow-band motion; ``duration_s`` of the record (default the wind
    history's; the narrow-band record repeats after it); ``dt_s`` its grid.
    """

    def __init__(
        self,
        freq_hz: tuple[float, float],
        damping_ratio: float | tuple[float, float],
        wind: WindHistory,
        response: ResponseLaw,
        seed: int,
        duration_s: float | None = None,
        dt_s: float = 0.05,
    ):
        zeta = (damping_ratio, damping_ratio) if isinstance(damping_ratio, (int, float)) else tuple(damping_ratio)
        if len(zeta) != 2:
            raise ConfigError("damping_ratio", damping_ratio, "must be one number or [in_plane, out_of_plane]")
        self.freq_hz = (float(freq_hz[0]), float(freq_hz[1]))
        self.damping_ratio = (float(zeta[0]), float(zeta[1]))
        self.wind = wind
        self.response = response
        self.seed = int(seed)
        dur = wind.duration_s if duration_s is None else _num("duration_s", duration_s, 0.0, strict=True)
        dur = max(dur, 64 * dt_s * 2)
        self.duration_s = dur
        # one unit-RMS narrow-band record per plane (own damping): StochasticSway rows
        self._x = [
            StochasticSway(
                self.freq_hz[0], self.freq_hz[1], self.damping_ratio[d], 1.0, 1.0,
                seed=self.seed * 2 + d, duration_s=dur, dt_s=dt_s, spectrum="davenport",
                mean_wind_m_s=wind.peak_m_s,
            )
            for d in range(2)
        ]  # fmt: skip
        self._buf = np.empty((2, 3))

    @property
    def dominant_freq_hz(self) -> tuple[float, float]:
        return self.freq_hz

    def rms_m(self, t_s: float) -> FloatArray:
        """σ per plane (m) at t_s, shape (2,)."""
        u = self.wind.speed(t_s)
        return np.asarray(self.response.rms_m(*u)[:, 0])

    def sample(self, t_s: float, out: FloatArray | None = None) -> FloatArray:
        """[[S, Ṡ, S̈]_v, [S, Ṡ, S̈]_w] at t_s (m, m/s, m/s²), shape (2, 3)."""
        res = np.empty((2, 3)) if out is None else out
        sig = self.response.rms_m(*self.wind.speed(t_s))
        for d in range(2):
            x = self._x[d].sample(t_s, self._buf)[d]
            a0, a1, a2 = sig[d]
            res[d, 0] = a0 * x[0]
            res[d, 1] = a1 * x[0] + a0 * x[1]
            res[d, 2] = a2 * x[0] + 2.0 * a1 * x[1] + a0 * x[2]
        return res


# ---------------------------------------------------------------------------
# configuration
# ---------------------------------------------------------------------------


def _sub(data: Mapping[str, Any], key: str, where: str) -> dict[str, Any]:
    v = data.get(key, {})
    if not isinstance(v, Mapping):
        raise ConfigError(f"{where}.{key}", v, "must be a mapping")
    return dict(v)


def _known(data: Mapping[str, Any], allowed: set[str], where: str) -> None:
    for k in data:
        if k not in allowed:
            raise ConfigError(f"{where}.{k}", data[k], f"unknown key; allowed {sorted(allowed)}")


def storm_from_spec(spec: Mapping[str, Any], where: str = "storm", base_dir: Path | None = None) -> Any:
    """Build a storm from its YAML mapping (see config/study.yaml for every key).

    ``kind: synthetic`` (default): ``freq_hz: [fv, fw]``, ``damping_ratio``, ``seed``,
    ``wind: {...WindHistory}``, ``response: {ref_wind_m_s, rms_ref_m: [v, w], exponent}``;
    ``kind: accel_csv`` with ``path``; ``kind: bag`` with ``path``.
    """
    if not isinstance(spec, Mapping):
        raise ConfigError(where, spec, "must be a mapping")
    kind = spec.get("kind", "synthetic")
    if kind in ("accel_csv", "bag"):
        _known(spec, {"kind", "name", "path", "highpass_hz"}, where)
        if "path" not in spec:
            raise ConfigError(f"{where}.path", None, "is required")
        p = Path(str(spec["path"]))
        if base_dir is not None and not p.is_absolute() and not p.exists():
            p = base_dir / p
        if kind == "accel_csv":
            return storm_from_accel_csv(p, float(spec.get("highpass_hz", 0.05)))
        return storm_from_bag(p, float(spec.get("highpass_hz", 0.05)))
    if kind != "synthetic":
        raise ConfigError(f"{where}.kind", kind, "must be synthetic, accel_csv or bag")
    _known(spec, {"kind", "name", "freq_hz", "damping_ratio", "seed", "wind", "response", "duration_s"}, where)
    for key in ("freq_hz", "damping_ratio", "seed"):
        if key not in spec:
            raise ConfigError(f"{where}.{key}", None, "is required")
    fr = spec["freq_hz"]
    if not isinstance(fr, (list, tuple)) or len(fr) != 2:
        raise ConfigError(f"{where}.freq_hz", fr, "must be [in_plane_hz, out_of_plane_hz]")
    freq = (_num(f"{where}.freq_hz[0]", fr[0], 0.0, True), _num(f"{where}.freq_hz[1]", fr[1], 0.0, True))
    z = spec["damping_ratio"]
    zeta: float | tuple[float, float]
    if isinstance(z, (list, tuple)):
        if len(z) != 2:
            raise ConfigError(f"{where}.damping_ratio", z, "must be one number or [in_plane, out_of_plane]")
        zeta = (_num(f"{where}.damping_ratio[0]", z[0], 0.0, True), _num(f"{where}.damping_ratio[1]", z[1], 0.0, True))
    else:
        zeta = _num(f"{where}.damping_ratio", z, 0.0, True)
    seed = spec["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ConfigError(f"{where}.seed", seed, "must be an integer")
    w = _sub(spec, "wind", where)
    _known(w, {f.name for f in fields(WindHistory)}, f"{where}.wind")
    w.setdefault("seed", seed + 1000)
    r = _sub(spec, "response", where)
    _known(r, {"ref_wind_m_s", "rms_ref_m", "exponent"}, f"{where}.response")
    if "rms_ref_m" in r:
        rr = r["rms_ref_m"]
        if not isinstance(rr, (list, tuple)):
            raise ConfigError(f"{where}.response.rms_ref_m", rr, "must be [in_plane_m, out_of_plane_m]")
        r["rms_ref_m"] = tuple(rr)
    try:
        wind = WindHistory(**w)
        resp = ResponseLaw(**r)
    except ConfigError as exc:
        raise ConfigError(f"{where}.{exc.field}", exc.value, exc.rule) from None
    dur = spec.get("duration_s")
    return StormSway(freq, zeta, wind, resp, seed, None if dur is None else _num(f"{where}.duration_s", dur, 0, True))


# ---------------------------------------------------------------------------
# recordings
# ---------------------------------------------------------------------------


def _accel_to_sway(t_ns: NDArray[np.int64], acc: FloatArray, highpass_hz: float, source: str) -> SampledSway:
    from liftsim_ros.monitors.sway_estimate import AccelToDisplacement

    if t_ns.size < 16:
        raise ConfigError(source, int(t_ns.size), "needs at least 16 acceleration samples")
    dt = np.diff(t_ns)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise ConfigError(f"{source}: stamp[{i + 1}]", int(t_ns[i + 1]), "must be > the previous stamp")
    if not np.all(np.isfinite(acc)):
        raise ConfigError(source, "non-finite", "accelerations must be finite")
    fs = 1e9 / float(np.median(dt))
    filt = AccelToDisplacement(fs, highpass_hz=highpass_hz, reset_gap_s=max(0.5, 20.0 / fs))
    disp = filt.process(t_ns, acc)
    t = (t_ns - t_ns[0]).astype(float) / 1e9
    return SampledSway(t, disp[:, 0], disp[:, 1])


def storm_from_accel_csv(path: str | Path, highpass_hz: float = 0.05) -> SampledSway:
    """Top-floor accelerations from a CSV (header row: ``t_s`` or ``stamp_ns``, ``ax_m_s2``,
    ``ay_m_s2``; x in-plane, y out-of-plane) → machine-room sway, time from the first stamp."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError("storm.path", str(p), "must be an existing CSV file")
    with p.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise ConfigError(str(p), "empty", "needs a header row and samples")
    cols = set(rows[0])
    tcol = "stamp_ns" if "stamp_ns" in cols else ("t_s" if "t_s" in cols else None)
    if tcol is None or not {"ax_m_s2", "ay_m_s2"} <= cols:
        raise ConfigError(str(p), sorted(cols), "needs columns t_s (or stamp_ns), ax_m_s2, ay_m_s2")
    try:
        if tcol == "stamp_ns":
            t_ns = np.array([int(r["stamp_ns"]) for r in rows], dtype=np.int64)
        else:
            t_ns = np.array([round(float(r["t_s"]) * 1e9) for r in rows], dtype=np.int64)
        acc = np.array([[float(r["ax_m_s2"]), float(r["ay_m_s2"])] for r in rows])
    except (TypeError, ValueError) as exc:
        raise ConfigError(str(p), "unparsable row", f"every value must be a number ({exc})") from None
    return _accel_to_sway(t_ns, acc, highpass_hz, str(p))


def _stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def storm_from_bag(path: str | Path, highpass_hz: float = 0.05) -> SampledSway:
    """The sway recorded in a bag: ``/building/sway/state`` (S), else ``/building/sway/displacement``,
    else ``/building/sway/accel`` (double-integrated); stamps from the message headers,
    time from the first stamp."""
    from liftsim_ros.io import BagReader, cdr

    with BagReader(path) as reader:
        topics = reader.topics
        topic = next(
            (t for t in ("/building/sway/state", "/building/sway/displacement", "/building/sway/accel") if t in topics),
            None,
        )
        if topic is None:
            raise ConfigError("storm.path", str(path), "the bag holds no /building/sway/{state,displacement,accel}")
        type_name = topics[topic].type_name
        t_l: list[int] = []
        v_l: list[tuple[float, float]] = []
        for msg in reader.messages(topic):
            obj = cdr.deserialize(msg.data, type_name)
            st = _stamp_ns(obj.header)
            if topic == "/building/sway/state":
                vals = (float(obj.position[0]), float(obj.position[1]))
            elif topic == "/building/sway/displacement":
                vals = (float(obj.vector.x), float(obj.vector.y))
            else:
                vals = (float(obj.linear_acceleration.x), float(obj.linear_acceleration.y))
            if (t_l and st <= t_l[-1]) or not all(math.isfinite(x) for x in vals):
                continue
            t_l.append(st)
            v_l.append(vals)
    t_ns = np.array(t_l, dtype=np.int64)
    vals_a = np.array(v_l, dtype=float).reshape(-1, 2)
    if topic == "/building/sway/accel":
        return _accel_to_sway(t_ns, vals_a, highpass_hz, f"{path}:{topic}")
    if t_ns.size < 2:
        raise ConfigError(f"{path}:{topic}", int(t_ns.size), "needs at least 2 samples")
    return SampledSway((t_ns - t_ns[0]) / 1e9, vals_a[:, 0], vals_a[:, 1])


def storm_duration_s(storm: Any) -> float:
    """How long a storm lasts (s): the synthetic record, or a recording's span."""
    if isinstance(storm, StormSway):
        return storm.duration_s
    t0, t1 = storm.t_range_s
    return float(t1 - t0)


__all__ = [
    "ResponseLaw",
    "StormSway",
    "WindHistory",
    "storm_duration_s",
    "storm_from_accel_csv",
    "storm_from_bag",
    "storm_from_spec",
]
