"""Plots and a summary table from a bag of the twin's topics (``liftsim report``).

Rope displacement relative to the shaft walls is rebuilt from ``/twin/rope/markers``
(absolute displacement at the envelope points, magnified; the magnification is in the
bag's metadata or the markers' text) minus the building's displacement at each point's
height, ψ(z/H)·S(t), with S from ``/building/sway/state`` (or ``displacement``) and the mode
shape and H from the bag's metadata (cubic, H = the highest marker point, if absent).

Figures (PNG, in the output directory):

- ``displacement.png``: V − ξ (in-plane) and W − ξ (out-of-plane) at the worst point of each
  section vs time, with ± the twin's instantaneous worst |V − ξ| (``/twin/rope/envelope``);
- ``envelopes.png``: max |V − ξ| vs height along each section, both planes;
- ``orbits.png``: in-plane vs out-of-plane relative displacement (whirling) at the worst
  point of the worst section, coloured by time;
- ``frequencies.png``: rope, car-side coupled and vertical natural frequencies vs time with
  the sway frequencies (and half of them, the parametric condition), and the car height;
- ``monitors.png``: every ``/diagnostics`` status level and ``/twin/risk`` level over time;
- ``ride_quality.png`` (if ``/twin/car/imu`` is recorded): car accelerations and speed, with
  the ISO 18738-1 figures when the IMU is sampled above 200 Hz.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from liftsim_ros.batch import bagio
from liftsim_ros.contract import PLANES, SECTIONS
from liftsim_ros.errors import BagError, ConfigError
from liftsim_ros.io import BagReader
from liftsim_ros.io import messages as m

TITLES = {
    "susp_car": "suspension, car side",
    "comp_car": "compensating, car side",
    "comp_cw": "compensating, cw side",
    "susp_cw": "suspension, cw side",
}
PLANE_TITLES = {"in_plane": "in-plane (V)", "out_of_plane": "out-of-plane (W)"}
LEVEL_LABELS = ("OK", "WARN", "ERROR", "STALE")


@dataclass
class RopeRecord:
    """Relative displacement at the marker points: t_s (n_t,), z_m (n_t, 4, n_p), rel_m (n_t, 2, 4, n_p)."""

    t_s: np.ndarray
    z_m: np.ndarray
    rel_m: np.ndarray


@dataclass
class Report:
    files: list[Path] = field(default_factory=list)
    lines: list[str] = field(default_factory=list)

    def text(self) -> str:
        return "\n".join(self.lines)


def _mode_shape(name: str) -> Any:
    from liftsim_ros.physics.sway import CubicModeShape, EulerBernoulliModeShape

    return EulerBernoulliModeShape() if name == "euler_bernoulli" else CubicModeShape()


def _sway_series(reader: BagReader) -> tuple[np.ndarray, np.ndarray]:
    """(t_s (n,), S (n, 2)) from /building/sway/state or /displacement; empty if neither."""
    for topic in ("/building/sway/state", "/building/sway/displacement"):
        rows = bagio.read_topic(reader, topic)
        if rows:
            t, s = [], []
            for _, msg in rows:
                if topic.endswith("state"):
                    t_ns, s23 = m.sway_state_from_msg(msg)
                    s.append(s23[:, 0])
                else:
                    t_ns, d = m.sway_displacement_from_msg(msg)
                    s.append(np.array(d))
                t.append(t_ns / m.NS_PER_S)
            return np.array(t), np.array(s)
    return np.zeros(0), np.zeros((0, 2))


def _rope_record(
    reader: BagReader, custom: dict[str, str], sway_t: np.ndarray, sway_s: np.ndarray
) -> RopeRecord | None:
    rows = bagio.read_topic(reader, "/twin/rope/markers")
    if not rows:
        return None
    magnify = float(custom.get(bagio.KEY_MAGNIFY, "nan"))
    t_l, z_l, abs_l = [], [], []
    for _, msg in rows:
        strips = {mk.id: mk for mk in msg.markers if mk.type == mk.LINE_STRIP}
        if not math.isfinite(magnify):
            text = next((mk.text for mk in msg.markers if mk.text), "")
            found = re.search(r"x([0-9.eE+-]+)", text)
            magnify = float(found.group(1)) if found else 1.0
        if len(strips) < len(SECTIONS):
            continue
        pts = [strips[i].points for i in range(len(SECTIONS))]
        n_p = min(len(p) for p in pts)
        z = np.array([[p[k].z for k in range(n_p)] for p in pts])
        v = np.array(
            [
                [(p[k].x - m.SECTION_X_M[sec]) / magnify for k in range(n_p)]
                for sec, p in zip(SECTIONS, pts, strict=True)
            ]
        )
        w = np.array([[p[k].y / magnify for k in range(n_p)] for p in pts])
        t_l.append(m.time_to_ns(msg.markers[0].header.stamp) / m.NS_PER_S)
        z_l.append(z)
        abs_l.append(np.stack([v, w]))
    if not t_l:
        return None
    t = np.array(t_l)
    z_arr = np.array(z_l)
    absolute = np.array(abs_l)
    height = float(custom.get(bagio.KEY_BUILDING_HEIGHT, "nan"))
    if not math.isfinite(height):
        height = float(np.max(z_arr))
    shape = _mode_shape(custom.get(bagio.KEY_MODE_SHAPE, "cubic"))
    psi = np.asarray(shape.value(np.clip(z_arr / height, 0.0, 1.0).reshape(-1))).reshape(z_arr.shape)
    if sway_t.size:
        s_at = np.stack([np.interp(t, sway_t, sway_s[:, p]) for p in range(2)], axis=1)  # (n_t, 2)
    else:
        s_at = np.zeros((t.size, 2))
    rel = absolute - psi[:, None, :, :] * s_at[:, :, None, None]
    return RopeRecord(t, z_arr, rel)


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path, rep: Report) -> None:
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    rep.files.append(path)


def _worst_points(rope: RopeRecord) -> np.ndarray:
    """Index of the worst point per section (largest |rel| in either plane over time), (4,)."""
    peak = np.max(np.abs(rope.rel_m), axis=(0, 1))  # (4, n_p)
    return np.argmax(peak, axis=1)


def _clearance_of(clearances: Any, section: str) -> Any:
    """The section's :class:`SectionClearance` (None: no clearances given, or the section is not monitored)."""
    if clearances is None:
        return None
    try:
        return clearances.of(section)
    except KeyError:
        return None


def plot_displacement(
    rope: RopeRecord, env: dict[str, np.ndarray], out: Path, rep: Report, clearances: Any = None
) -> None:
    plt = _plt()
    k_w = _worst_points(rope)
    n_p = rope.rel_m.shape[3]
    fig, axes = plt.subplots(4, 1, figsize=(11, 10), sharex=True)
    for i, sec in enumerate(SECTIONS):
        ax = axes[i]
        k = int(k_w[i])
        if env:
            ax.fill_between(
                env["t"],
                -np.max(env["worst"][:, :, i], axis=1),
                np.max(env["worst"][:, :, i], axis=1),
                color="0.88",
                label="± worst |V−ξ| along the section",
            )
        ax.plot(rope.t_s, rope.rel_m[:, 0, i, k], color="tab:blue", lw=1.1, label="in-plane V − ξ")
        ax.plot(rope.t_s, rope.rel_m[:, 1, i, k], color="tab:orange", lw=1.1, label="out-of-plane W − ξ")
        c = _clearance_of(clearances, sec)
        if c is not None:
            for value, colour, name in ((c.in_plane_m, "tab:blue", "in-plane"), (c.out_of_plane_m, "tab:orange",
                                                                               "out-of-plane")):  # fmt: skip
                ax.axhline(value, color=colour, ls="--", lw=1.0, label=f"± {name} clearance ({value:g} m)")
                ax.axhline(-value, color=colour, ls="--", lw=1.0)
            for value, name in ((c.neighbour_rope_m, "neighbour rope"), (c.travelling_cable_m, "travelling cable")):
                if value is not None:
                    ax.axhline(value, color="tab:red", ls=":", lw=1.0, label=f"{name} gap ({value:g} m, radial)")
                    ax.axhline(-value, color="tab:red", ls=":", lw=1.0)
        ax.set_ylabel("m")
        ax.set_title(
            f"{TITLES[sec]}: point {k}/{n_p - 1} along the section (worst), now at z = {rope.z_m[-1, i, k]:.0f} m",
            fontsize=10,
        )
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    axes[-1].set_xlabel("sim time (s)")
    title = "Rope displacement relative to the shaft walls at the worst point of each section"
    fig.suptitle(title + ("; dashed: the clearances (beyond them the rope touches)" if clearances else ""))
    fig.tight_layout()
    _save(fig, out / "displacement.png", rep)


def plot_envelopes(rope: RopeRecord, out: Path, rep: Report, clearances: Any = None) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, 4, figsize=(13, 6), sharey=True)
    grid = np.arange(math.floor(float(np.min(rope.z_m))), math.ceil(float(np.max(rope.z_m))) + 1.0, 1.0)
    for i, sec in enumerate(SECTIONS):
        ax = axes[i]
        for p, (plane, colour) in enumerate(zip(PLANES, ("tab:blue", "tab:orange"), strict=True)):
            env = np.full(grid.size, np.nan)
            for k in range(rope.t_s.size):
                z = rope.z_m[k, i]
                order = np.argsort(z)
                zs = z[order]
                inside = (grid >= zs[0]) & (grid <= zs[-1])
                # the displacement between the sampled points, linearly interpolated along the rope
                a = np.abs(np.interp(grid[inside], zs, rope.rel_m[k, p, i, order]))
                env[inside] = np.fmax(env[inside], a)
            ax.plot(env, grid, color=colour, lw=1.4, label=PLANE_TITLES[plane])
        c = _clearance_of(clearances, sec)
        if c is not None:
            ax.axvline(c.in_plane_m, color="tab:blue", ls="--", lw=1.0, label=f"in-plane clearance {c.in_plane_m:g} m")
            ax.axvline(c.out_of_plane_m, color="tab:orange", ls="--", lw=1.0,
                       label=f"out-of-plane clearance {c.out_of_plane_m:g} m")  # fmt: skip
            for value, name in ((c.neighbour_rope_m, "neighbour rope"), (c.travelling_cable_m, "travelling cable")):
                if value is not None:
                    ax.axvline(value, color="tab:red", ls=":", lw=1.0, label=f"{name} gap {value:g} m (radial)")
            ax.legend(loc="lower right", fontsize=7)
        ax.set_title(TITLES[sec], fontsize=10)
        ax.set_xlabel("max |V − ξ| (m)")
        ax.grid(alpha=0.3)
        ax.set_xlim(left=0.0)
    axes[0].set_ylabel("height above the bottom landing (m)")
    if clearances is None:
        axes[0].legend(loc="best", fontsize=8)
    fig.suptitle("Envelopes along the ropes: largest displacement relative to the walls at each height"
                 + ("; dashed: the clearances" if clearances is not None else ""))  # fmt: skip
    fig.tight_layout()
    _save(fig, out / "envelopes.png", rep)


def plot_orbit(rope: RopeRecord, out: Path, rep: Report) -> tuple[str, int]:
    plt = _plt()
    k_w = _worst_points(rope)
    radial = np.sqrt(rope.rel_m[:, 0] ** 2 + rope.rel_m[:, 1] ** 2)  # (n_t, 4, n_p)
    peak = np.array([np.max(radial[:, i, k_w[i]]) for i in range(4)])
    i = int(np.argmax(peak))
    k = int(k_w[i])
    v, w = rope.rel_m[:, 0, i, k], rope.rel_m[:, 1, i, k]
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5.5), gridspec_kw={"width_ratios": [1.1, 1]})
    sc = ax.scatter(v, w, c=rope.t_s, s=6, cmap="viridis")
    ax.plot(v, w, color="0.6", lw=0.5, zorder=0)
    lim = 1.1 * max(float(np.max(np.abs(v))), float(np.max(np.abs(w))), 1e-6)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.axhline(0, color="0.7", lw=0.6)
    ax.axvline(0, color="0.7", lw=0.6)
    ax.set_xlabel("in-plane V − ξ (m)")
    ax.set_ylabel("out-of-plane W − ξ (m)")
    ax.set_title(f"orbit: {TITLES[SECTIONS[i]]}, point {k}", fontsize=10)
    fig.colorbar(sc, ax=ax, label="sim time (s)")
    ax2.plot(rope.t_s, radial[:, i, k], color="tab:purple", lw=1.1)
    ax2.set_xlabel("sim time (s)")
    ax2.set_ylabel("radial |(V − ξ, W − ξ)| (m)")
    ax2.set_title("radial displacement at that point", fontsize=10)
    ax2.grid(alpha=0.3)
    fig.suptitle("Whirling: in-plane vs out-of-plane at the worst point of the worst section")
    fig.tight_layout()
    _save(fig, out / "orbits.png", rep)
    return SECTIONS[i], k


def plot_frequencies(
    freq: list[tuple[float, m.FrequencyValues]],
    sway_hz: np.ndarray,
    sway_t: np.ndarray,
    car: tuple[np.ndarray, np.ndarray],
    out: Path,
    rep: Report,
) -> None:
    plt = _plt()
    t = np.array([x[0] for x in freq])
    fig, (ax, axh) = plt.subplots(2, 1, figsize=(13.5, 8), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    colours = ("tab:red", "tab:orange", "tab:blue", "tab:green")
    for i, sec in enumerate(SECTIONS):
        f1 = np.array([x[1].rope_hz[0, i, 0] for x in freq])
        ax.plot(t, f1, color=colours[i], lw=1.3, label=f"{sec} f1")
        if freq[0][1].rope_hz.shape[2] > 1:
            f2 = np.array([x[1].rope_hz[0, i, 1] for x in freq])
            ax.plot(t, f2, color=colours[i], lw=0.8, ls=":", label=f"{sec} f2")
    kc = freq[0][1].car_side_hz.shape[1]
    for k in range(min(kc, 2)):
        ax.plot(
            t,
            [x[1].car_side_hz[0, k] for x in freq],
            color="k",
            lw=1.0,
            ls="-." if k else "-",
            label=f"car side (coupled) f{k + 1}",
        )
    if freq[0][1].vertical_hz.size:
        ax.plot(t, [x[1].vertical_hz[0] for x in freq], color="tab:brown", lw=1.0, ls="--", label="vertical f1")
    for p, (plane, colour) in enumerate(zip(PLANES, ("tab:purple", "tab:gray"), strict=True)):
        ax.plot(sway_t, sway_hz[:, p], color=colour, lw=2.2, alpha=0.8, label=f"sway {plane}")
        ax.plot(
            sway_t, 0.5 * sway_hz[:, p], color=colour, lw=1.2, ls="--", alpha=0.8, label=f"sway/2 {plane} (parametric)"
        )
    hi = 1.2 * max(float(np.nanmax(sway_hz)) if sway_hz.size else 0.5, 0.5)
    ax.set_ylim(0.0, max(hi, 1.2))
    ax.set_ylabel("frequency (Hz)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
    ax.set_title("Natural frequencies (in-plane) vs sway frequency: crossings are resonance conditions", fontsize=10)
    axh.plot(car[0], car[1], color="tab:blue")
    axh.set_ylabel("car height (m)")
    axh.set_xlabel("sim time (s)")
    axh.grid(alpha=0.3)
    fig.tight_layout()
    _save(fig, out / "frequencies.png", rep)


def _merge_levels(series: list[list[tuple[float, int]]]) -> list[tuple[float, int]]:
    """The worst of several level step series at every time any of them reports (the
    diagnostic_aggregator parent rule: :func:`~liftsim_ros.monitors.twin_health.worst_level`)."""
    from liftsim_ros.monitors.twin_health import worst_level

    events = sorted((t, k, lv) for k, pts in enumerate(series) for t, lv in pts)
    now = [0] * len(series)
    out: list[tuple[float, int]] = []
    for t, k, lv in events:
        now[k] = lv
        worst = worst_level(now)
        if out and out[-1][0] == t:
            out[-1] = (t, worst)
        else:
            out.append((t, worst))
    return out


def monitor_rows(levels: dict[str, list[tuple[float, int]]]) -> dict[str, list[tuple[float, int]]]:
    """One row per rope and monitor for the monitor plot, then one per node.

    ``impact_monitor: <section>`` becomes ``impact: <rope>``; the resonance monitor's planes of a
    rope merge into one ``resonance: <rope>`` row (the worse plane at each time); ``/twin/risk``
    rows are shown only where ``/diagnostics`` has no status for that rope (they carry the same
    levels); the monitors' parent statuses are summaries of the rows and are left out.
    """
    ropes = (*SECTIONS, "car_side")
    rows: dict[str, list[tuple[float, int]]] = {}
    for k, rope in enumerate(ropes):
        title = TITLES.get(rope, "car side (coupled)")
        impact = levels.get(f"impact_monitor: {rope}") or levels.get(f"risk: impact/{rope}/level")
        if impact:
            rows[f"{k} impact: {title}"] = impact
        planes = [levels.get(f"resonance_monitor: {rope}/{pl}") or levels.get(f"risk: resonance/{rope}/{pl}/level")
                  for pl in PLANES]  # fmt: skip
        found = [pts for pts in planes if pts]
        if found:
            rows[f"{k} resonance: {title}"] = _merge_levels(found)
    skip = {"impact_monitor", "resonance_monitor"}
    for name, pts in levels.items():
        if name.startswith(("risk:", "impact_monitor: ", "resonance_monitor: ")) or name in skip:
            continue
        rows[f"9 {name}"] = pts
    return rows


def plot_monitors(levels: dict[str, list[tuple[float, int]]], monitors_found: bool, out: Path, rep: Report) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(11, 1.6 + 0.45 * max(len(levels), 1)))
    names = sorted(levels)
    shown = [n.split(" ", 1)[1] if n[:1].isdigit() and " " in n else n for n in names]
    cmap = {0: "tab:green", 1: "gold", 2: "tab:red", 3: "0.6"}
    for row, name in enumerate(names):
        pts = levels[name]
        t = np.array([p[0] for p in pts])
        lv = np.array([p[1] for p in pts])
        for code, colour in cmap.items():
            sel = lv == code
            if np.any(sel):
                ax.scatter(
                    t[sel], np.full(int(sel.sum()), row), color=colour, s=14, marker="s", label=LEVEL_LABELS[code]
                )
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles, strict=False))
    if uniq:
        ax.legend(uniq.values(), uniq.keys(), loc="upper right", fontsize=8, ncol=4)
    ax.set_yticks(range(len(names)))
    ax.set_yticklabels(shown, fontsize=8)
    ax.set_ylim(len(names) - 0.3 + 0.6, -0.7)
    ax.set_xlabel("sim time (s)")
    ax.grid(alpha=0.3, axis="x")
    title = "Monitor levels per rope (impact: walls and neighbours; resonance: worse plane) and node health"
    if not monitors_found:
        title += (
            "\nno monitor levels recorded (resonance / impact / ride-quality monitors did not run): node health only"
        )
    if not names:
        ax.text(0.5, 0.5, "no /diagnostics or /twin/risk recorded", ha="center", va="center", transform=ax.transAxes)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    _save(fig, out / "monitors.png", rep)


def ride_quality_from_imu(t: np.ndarray, acc: np.ndarray, vel: np.ndarray | None) -> tuple[Any, str]:
    """(RideQuality or None, note)."""
    from liftsim_ros.physics.ride_quality import ride_quality

    if t.size < 16:
        return None, "too few car IMU samples for ride quality"
    fs = 1.0 / float(np.median(np.diff(t)))
    if fs <= 200.0:
        return None, (
            f"car IMU sampled at {fs:.0f} Hz: the ISO 18738-1 weighting filters need > 200 Hz "
            "(simulate with --rate 250 or more for the ride-quality table)"
        )
    try:
        return ride_quality(t, acc[:, 2], acc[:, 0], acc[:, 1], vel), ""
    except ConfigError as exc:
        return None, f"ride quality not computed: {exc}"


def plot_ride(
    t: np.ndarray, acc: np.ndarray, vel: np.ndarray | None, rq: Any, note: str, out: Path, rep: Report
) -> None:
    plt = _plt()
    fig, (ax, axv) = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    ax.plot(t, acc[:, 2], color="tab:blue", lw=0.9, label="vertical a_z (gravity removed)")
    ax.plot(t, acc[:, 0], color="tab:orange", lw=0.9, label="in-plane a_x")
    ax.plot(t, acc[:, 1], color="tab:green", lw=0.9, label="out-of-plane a_y")
    ax.set_ylabel("car acceleration (m/s²)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    if rq is not None:
        txt = (
            f"ISO 18738-1: max acc {rq.max_acceleration_m_s2:.3f}, max dec {rq.max_deceleration_m_s2:.3f} m/s², "
            f"max jerk {rq.max_jerk_m_s3:.3f} m/s³, V max {rq.v_max_m_s:.3f} m/s, "
            f"max pk-pk z (Wk) {rq.max_pk_pk_z_m_s2:.4f} m/s²"
        )
    else:
        txt = note
    ax.set_title(txt, fontsize=9)
    if vel is not None:
        axv.plot(t, vel, color="tab:purple")
    axv.set_ylabel("car speed (m/s)")
    axv.set_xlabel("sim time (s)")
    axv.grid(alpha=0.3)
    fig.suptitle("Ride quality: virtual car accelerometer (/twin/car/imu)")
    fig.tight_layout()
    _save(fig, out / "ride_quality.png", rep)


def _case_clearances(custom: dict[str, str]) -> Any:
    """The clearances of the case the bag names (``liftsim.case_source``), None if there are none or it is gone."""
    src = custom.get(bagio.KEY_CASE_SOURCE, "")
    if not src or not Path(src).is_file():
        return None
    from liftsim_ros.physics.config import load_lift_case

    try:
        return load_lift_case(src).installation.clearances
    except Exception:  # a report must not fail on a case file that changed since the run
        return None


def make_report(bag: str | Path, out_dir: str | Path, clearances: Any = None, findings: Any = None) -> Report:
    """Write the PNGs into ``out_dir`` (created) and return them with the summary lines.

    ``clearances`` (:class:`~liftsim_ros.physics.clearances.Clearances`) draws the clearance lines on
    the displacement and envelope plots; None: the case named in the bag's metadata, if it can be read.
    ``findings`` (:class:`~liftsim_ros.batch.findings.Findings` of this bag): used instead of reading
    them again from the bag.
    """
    from liftsim_ros.physics.ride_quality import format_table

    out = Path(out_dir)
    rep = Report()
    with BagReader(bag) as reader:
        topics = reader.topics
        if not topics:
            raise BagError(f"{bag}: the bag holds no topics")
        custom = dict(reader.metadata.custom_data) if reader.metadata is not None else {}
        out.mkdir(parents=True, exist_ok=True)
        sway_t, sway_s = _sway_series(reader)
        rope = _rope_record(reader, custom, sway_t, sway_s)
        env_rows = [m.envelope_from_msg(msg) for _, msg in bagio.read_topic(reader, "/twin/rope/envelope")]
        freq = [
            (m.time_to_ns(msg.header.stamp) / m.NS_PER_S, m.frequencies_from_msg(msg))
            for _, msg in bagio.read_topic(reader, "/twin/rope/frequencies")
        ]
        est = [m.sway_estimate_from_msg(msg) for _, msg in bagio.read_topic(reader, "/building/sway/estimate")]
        drive = [m.drive_state_from_msg(msg) for _, msg in bagio.read_topic(reader, "/drive/state")]
        diag = bagio.read_topic(reader, "/diagnostics")
        # each risk topic's names, prefixed with its monitor (resonance/..., impact/...)
        risk = [(f"{topic.rsplit('/', 1)[1]}/", msg) for topic in ("/twin/risk/resonance", "/twin/risk/impact")
                for _, msg in bagio.read_topic(reader, topic)]  # fmt: skip
        # the twin's >= 256 Hz car vibration record when there is one, else the 100 Hz car IMU
        imu_topic = "/twin/car/vibration" if "/twin/car/vibration" in topics else "/twin/car/imu"
        imu = [m.imu_from_msg(msg) for _, msg in bagio.read_topic(reader, imu_topic)]
        t0, t1 = reader.start_time_ns or 0, reader.end_time_ns or 0

    rep.lines.append(f"bag: {bag}  ({(t1 - t0) / m.NS_PER_S:.1f} s of sim time, {len(topics)} topics)")
    if custom.get(bagio.KEY_CASE_SOURCE):
        rep.lines.append(f"case: {custom[bagio.KEY_CASE_SOURCE]}")
    env: dict[str, np.ndarray] = {}
    if env_rows:
        env = {
            "t": np.array([e.t_ns / m.NS_PER_S for e in env_rows]),
            "worst": np.array([e.worst_m for e in env_rows]),
            "z": np.array([e.worst_z_m for e in env_rows]),
            "envelope": np.array([e.envelope_m for e in env_rows]),
        }

    car_t = np.array([d[0] / m.NS_PER_S for d in drive])
    car_h = np.array([d[1][0] for d in drive])
    car_v = np.array([d[1][1] for d in drive])

    if rope is not None:
        if clearances is None:
            clearances = _case_clearances(custom)
        plot_displacement(rope, env, out, rep, clearances)
        plot_envelopes(rope, out, rep, clearances)
        sec, k = plot_orbit(rope, out, rep)
        rep.lines += [
            "",
            "rope displacement relative to the walls |V - xi| (m), from the markers at 10 Hz:",
            f"{'section':<9} {'plane':<13} {'worst m':>8} {'at z m':>7} {'at t s':>7} {'car m':>7} {'envelope m':>10}",
        ]
        for i, s_name in enumerate(SECTIONS):
            for p, plane in enumerate(PLANES):
                a = np.abs(rope.rel_m[:, p, i, :])
                j = np.unravel_index(int(np.argmax(a)), a.shape)
                t_w = float(rope.t_s[j[0]])
                car_w = float(np.interp(t_w, car_t, car_h)) if car_t.size else math.nan
                env_max = float(np.max(env["envelope"][:, p, i])) if env else math.nan
                rep.lines.append(
                    f"{s_name:<9} {plane:<13} {float(a[j]):8.3f} {float(rope.z_m[j[0], i, j[1]]):7.1f} "
                    f"{t_w:7.2f} {car_w:7.1f} {env_max:10.3f}"
                )
        rep.lines.append(f"worst whirl: {sec} point {k} (orbits.png)")
    else:
        rep.lines.append("no /twin/rope/markers recorded: no displacement, envelope or orbit plots")

    if freq:
        sway_hz_t = np.array([e.t_ns / m.NS_PER_S for e in est if e.valid])
        sway_hz = np.array([e.freq_hz for e in est if e.valid]).reshape(-1, 2)
        if sway_hz.size == 0 and bagio.KEY_SWAY_HZ in custom:
            f = [float(x) for x in custom[bagio.KEY_SWAY_HZ].split()]
            sway_hz_t = np.array([freq[0][0], freq[-1][0]])
            sway_hz = np.array([f, f])
        plot_frequencies(freq, sway_hz, sway_hz_t, (car_t, car_h), out, rep)
        f1 = np.array([[x[1].rope_hz[0, i, 0] for i in range(4)] for x in freq])
        rep.lines += [
            "",
            "in-plane f1 range over the run (Hz): "
            + ", ".join(f"{s} {f1[:, i].min():.3f}-{f1[:, i].max():.3f}" for i, s in enumerate(SECTIONS)),
        ]
        if sway_hz.size:
            rep.lines.append(f"sway: {sway_hz[-1, 0]:.3f} Hz in-plane, {sway_hz[-1, 1]:.3f} Hz out-of-plane")
    else:
        rep.lines.append("no /twin/rope/frequencies recorded: no frequency plot")

    levels: dict[str, list[tuple[float, int]]] = {}
    for _, msg in diag:
        t = m.time_to_ns(msg.header.stamp) / m.NS_PER_S
        for st in msg.status:
            levels.setdefault(st.name, []).append((t, m.level_of(st)))
    for prefix, msg in risk:
        t = m.time_to_ns(msg.header.stamp) / m.NS_PER_S
        for name, value in m.named_values(msg).items():
            if name.endswith("/level") and math.isfinite(value):
                levels.setdefault(f"risk: {prefix}{name}", []).append((t, round(value)))
    monitor_names = [n for n in levels if "monitor" in n or n.startswith("risk:")]
    plot_monitors(monitor_rows(levels), bool(monitor_names), out, rep)
    rep.lines += ["", "levels (worst over the run):"]
    for name in sorted(levels):
        worst = max(lv for _, lv in levels[name])
        rep.lines.append(f"  {name:<40} {LEVEL_LABELS[worst] if 0 <= worst < 4 else worst}")
    if not monitor_names:
        rep.lines.append("  no monitor levels recorded (no /twin/risk/*, no monitor status on /diagnostics)")

    if imu:
        t_imu = np.array([x[0] / m.NS_PER_S for x in imu])
        acc = np.array([x[1] for x in imu])
        acc[:, 2] -= float(custom.get(bagio.KEY_GRAVITY, m.GRAVITY_M_S2))
        vel = np.interp(t_imu, car_t, car_v) if car_t.size >= 2 else None
        rq, note = ride_quality_from_imu(t_imu, acc, vel)
        plot_ride(t_imu, acc, vel, rq, note, out, rep)
        rep.lines += [""] + ([format_table(rq)] if rq is not None else [f"ride quality: {note}"])
    else:
        rep.lines.append("no /twin/car/imu recorded: no ride-quality plot")
    if monitor_names:
        from liftsim_ros.batch.findings import read_findings

        if findings is None:  # (the demo passes the findings it has already read from this bag)
            findings = read_findings(bag)
        rep.lines += ["", findings.text()]  # the monitors' episodes in words, verdict first
    rep.lines += ["", "plots:"] + [f"  {p}" for p in rep.files]
    return rep


__all__ = ["Report", "RopeRecord", "make_report", "monitor_rows", "ride_quality_from_imu"]
