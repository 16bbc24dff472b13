"""Study plots: availability against rope contacts per policy, and a storm's time line."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def availability_vs_contacts(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """One point per case (x: rope contacts, y: trips served / requested), a marker per policy."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    ok = [r for r in rows if not r.get("error")]
    policies = sorted({str(r["policy"]) for r in ok})
    markers = "osD^v<>pPX*"
    for i, pol in enumerate(policies):
        rs = [r for r in ok if r["policy"] == pol]
        x = [r["contacts"] for r in rs]
        y = [r["trips_served"] / max(r["trips_requested"], 1) for r in rs]
        ax.scatter(x, y, marker=markers[i % len(markers)], s=60, label=pol, alpha=0.8)
        for r, xi, yi in zip(rs, x, y, strict=True):
            ax.annotate(str(r["storm"]), (xi, yi), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel("rope contacts (events, all sections)")
    ax.set_ylabel("availability: trips served / trips requested")
    ax.set_title("Service against rope contacts, per policy (one point per storm)")
    ax.set_ylim(-0.02, 1.05)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def storm_timeline(
    storm: str, timelines: Mapping[str, Mapping[str, np.ndarray]], path: str | Path, clearance_note: str = ""
) -> Path:
    """Sway, car position, mode and smallest margin over time, one line per policy (``timelines``: policy → arrays)."""
    plt = _plt()
    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    first = next(iter(timelines.values()))
    t = np.asarray(first["t_s"]) / 60.0
    axes[0].plot(t, first["sway_in_plane_m"], lw=0.6, label="in-plane S")
    axes[0].plot(t, first["sway_out_of_plane_m"], lw=0.6, label="out-of-plane S")
    axes[0].plot(t, first["sway_level_m"], lw=1.2, color="k", label="sway level (√2·RMS)")
    axes[0].set_ylabel("sway m")
    axes[0].legend(fontsize=7, loc="upper right")
    for pol, tl in timelines.items():
        tt = np.asarray(tl["t_s"]) / 60.0
        axes[1].plot(tt, tl["car_m"], lw=0.7, label=pol)
        axes[2].step(tt, tl["mode"], where="post", lw=0.9, label=pol)
        axes[3].plot(tt, np.clip(tl["margin_m"], -1.0, None), lw=0.7, label=pol)
    axes[1].set_ylabel("car height m")
    axes[2].set_yticks([0, 1, 2, 3], ["normal", "reduced", "parked", "held"])
    axes[2].set_ylabel("mode")
    axes[3].axhline(0.0, color="r", lw=0.8)
    axes[3].set_ylabel("smallest margin m")
    axes[3].set_xlabel("time min")
    axes[1].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"storm {storm}: sway, car, mode and rope margin per policy {clearance_note}".strip())
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


__all__ = ["availability_vs_contacts", "storm_timeline"]
