"""The study grid (storms x policy variants x traffic periods) on Dask ``distributed``.

A study file (``config/study.yaml``) names the lift case, the storms, the traffic periods,
the policies (each optionally with a ``grid`` of parameter values, giving one variant per
combination) and a ``quick`` reduction (a subset of storms and policies, a shorter duration
to which each synthetic storm's wind history — ramp, peak, decay — is compressed).
:func:`expand` turns it into case specs (plain dicts, picklable, the case YAML text inside
so a remote worker needs no files except a recording's); :func:`run_case_spec` runs one on
a worker and never raises: a failing case comes back with its traceback. :func:`run_study`
submits the grid to an embedded ``LocalCluster`` (loopback, one thread per worker process) or to ``scheduler``
(``tcp://HOST:8786``), draws a progress line, and stores each finished case at once in
``<out>/cases/<id>.json`` (+ its time line in ``<out>/timelines/<id>.npz``), so a re-run
skips every case whose stored spec hash matches; at the end it writes ``results.parquet``.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import sys
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import yaml

from liftsim_ros.errors import ConfigError
from liftsim_ros.study.metrics import REQUIRED_COLUMNS

_TOP_KEYS = {"kind", "name", "case", "duration_s", "options", "traffic", "storms", "policies", "quick"}


@dataclass
class StudySpec:
    """A parsed study file."""

    name: str
    source: Path
    case_yaml: str
    case_source: str
    duration_s: float
    options: dict[str, Any]
    traffic: list[dict[str, Any]]
    storms: list[dict[str, Any]]
    policies: list[tuple[str, str, dict[str, Any]]]  # (label, policy name, params)
    quick: dict[str, Any] = field(default_factory=dict)


def _label_value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, (list, tuple)):
        return "-".join(_label_value(x) for x in v)
    return str(v)


def _named(items: Any, what: str) -> list[dict[str, Any]]:
    if isinstance(items, Mapping):
        items = [items]
    if not isinstance(items, list) or not items:
        raise ConfigError(what, items, "must be a non-empty list of mappings")
    out, seen = [], set()
    for i, it in enumerate(items):
        if not isinstance(it, Mapping):
            raise ConfigError(f"{what}[{i}]", it, "must be a mapping")
        d = dict(it)
        d.setdefault("name", f"{what}{i}")
        if d["name"] in seen:
            raise ConfigError(f"{what}[{i}].name", d["name"], "appears twice")
        seen.add(d["name"])
        out.append(d)
    return out


def load_study(path: str | Path) -> StudySpec:
    """Parse and validate a study file (names the key, value and rule on error)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError("study", str(p), "must be an existing YAML file")
    data = yaml.safe_load(p.read_text(encoding="utf-8"))
    if not isinstance(data, Mapping) or data.get("kind") != "study":
        raise ConfigError("kind", data.get("kind") if isinstance(data, Mapping) else data, "must be 'study'", str(p))
    for k in data:
        if k not in _TOP_KEYS:
            raise ConfigError(k, data[k], f"unknown key; allowed {sorted(_TOP_KEYS)}", str(p))
    if "case" not in data:
        raise ConfigError("case", None, "is required (the lift case YAML, relative to this file)", str(p))
    case_path = Path(str(data["case"]))
    if not case_path.is_absolute():
        case_path = p.parent / case_path
    if not case_path.is_file():
        raise ConfigError("case", str(data["case"]), f"no such file ({case_path})", str(p))
    dur = data.get("duration_s", 1800.0)
    if isinstance(dur, bool) or not isinstance(dur, (int, float)) or not (math.isfinite(dur) and dur > 0):
        raise ConfigError("duration_s", dur, "must be a number of seconds > 0", str(p))
    opts = data.get("options", {}) or {}
    if not isinstance(opts, Mapping):
        raise ConfigError("options", opts, "must be a mapping", str(p))
    storms = _named(data.get("storms"), "storms")
    traffic = _named(data.get("traffic", {"name": "interfloor"}), "traffic")
    policies: list[tuple[str, str, dict[str, Any]]] = []
    for i, pol in enumerate(_named(data.get("policies"), "policies")):
        kind = str(pol.get("policy", pol["name"]))
        params = dict(pol.get("params", {}) or {})
        grid = pol.get("grid", {}) or {}
        if not isinstance(grid, Mapping):
            raise ConfigError(f"policies[{i}].grid", grid, "must map parameter names to lists of values")
        for k in pol:
            if k not in ("name", "policy", "params", "grid"):
                raise ConfigError(f"policies[{i}].{k}", pol[k], "unknown key; allowed name, policy, params, grid")
        keys = list(grid)
        for k in keys:
            if not isinstance(grid[k], list) or not grid[k]:
                raise ConfigError(f"policies[{i}].grid.{k}", grid[k], "must be a non-empty list of values")
        for combo in itertools.product(*(grid[k] for k in keys)) if keys else [()]:
            pv = {**params, **dict(zip(keys, combo, strict=True))}
            label = pol["name"] + "".join(f"[{k}={_label_value(v)}]" for k, v in zip(keys, combo, strict=True))
            policies.append((label, kind, pv))
    quick = data.get("quick", {}) or {}
    if not isinstance(quick, Mapping):
        raise ConfigError("quick", quick, "must be a mapping", str(p))
    for k in quick:
        if k not in ("duration_s", "storms", "policies", "traffic"):
            raise ConfigError(f"quick.{k}", quick[k], "unknown key; allowed duration_s, storms, policies, traffic")
    spec = StudySpec(
        str(data.get("name", p.stem)), p, case_path.read_text(encoding="utf-8"), str(case_path), float(dur),
        dict(opts), traffic, storms, policies, dict(quick),
    )  # fmt: skip
    # validate everything here, not on a worker an hour later
    from liftsim_ros.study.policies import make_policy
    from liftsim_ros.study.storms import storm_from_spec

    for _label, kind, pv in policies:
        make_policy(kind, pv)
    for s in storms:
        if s.get("kind", "synthetic") == "synthetic":
            storm_from_spec({k: v for k, v in s.items() if k != "name"} | {"duration_s": 200.0}, f"storms.{s['name']}")
    return spec


def expand(spec: StudySpec, quick: bool = False, duration_s: float | None = None) -> list[dict[str, Any]]:
    """Case specs (plain dicts) of the grid; ``quick`` applies the study's ``quick`` reduction."""
    storms, pols, traffic = spec.storms, spec.policies, spec.traffic
    dur = spec.duration_s
    if quick:
        q = spec.quick
        if "storms" in q:
            storms = [s for s in storms if s["name"] in q["storms"]]
        if "policies" in q:
            pols = [p for p in pols if p[0] in q["policies"] or p[1] in q["policies"]]
        if "traffic" in q:
            traffic = [t for t in traffic if t["name"] in q["traffic"]]
        dur = float(q.get("duration_s", dur))
    if duration_s is not None:
        dur = duration_s
    out = []
    base = str(spec.source.parent)
    if quick and "duration_s" in spec.quick:
        storms = [_compressed(s, dur) for s in storms]
    for s, (label, kind, pv), tr in itertools.product(storms, pols, traffic):
        case_id = _safe(f"{s['name']}__{label}__{tr['name']}")
        body = {
            "id": case_id, "storm_name": s["name"], "storm": {k: v for k, v in s.items() if k != "name"},
            "policy_label": label, "policy": kind, "params": pv, "traffic_name": tr["name"],
            "traffic": {k: v for k, v in tr.items() if k != "name"}, "duration_s": dur, "options": spec.options,
            "case_yaml": spec.case_yaml, "case_source": spec.case_source, "base_dir": base,
        }  # fmt: skip
        body["hash"] = spec_hash(body)
        out.append(body)
    return out


def _compressed(storm: Mapping[str, Any], duration_s: float) -> dict[str, Any]:
    """A synthetic storm's wind history (ramp, peak, decay) scaled to fit ``duration_s`` (the quick grid)."""
    s = dict(storm)
    w = dict(s.get("wind", {}) or {})
    if s.get("kind", "synthetic") != "synthetic" or not w:
        return s
    parts = [float(w.get(k, d)) for k, d in (("ramp_s", 300.0), ("peak_s", 600.0), ("decay_s", 300.0))]
    total = sum(parts)
    if total > duration_s > 0:
        f = duration_s / total
        w.update({"ramp_s": parts[0] * f, "peak_s": parts[1] * f, "decay_s": parts[2] * f})
        s["wind"] = w
    return s


def _safe(s: str) -> str:
    return "".join(c if c.isalnum() or c in "-_.=[]" else "_" for c in s)


def spec_hash(body: Mapping[str, Any]) -> str:
    """What makes a case the same case: every input, the lift case by its parsed content (a
    comment edited in the case file does not invalidate finished cases)."""
    keep = {k: v for k, v in body.items() if k not in ("hash", "base_dir", "case_source")}
    if "case_yaml" in keep:
        keep["case_yaml"] = yaml.safe_load(str(keep["case_yaml"]))
    return hashlib.sha256(json.dumps(keep, sort_keys=True, default=str).encode()).hexdigest()[:16]


def run_case_spec(body: Mapping[str, Any]) -> dict[str, Any]:
    """Run one case (on a worker). Never raises: ``error`` holds the traceback of a failure."""
    import os

    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    wall0 = time.perf_counter()
    try:
        from liftsim_ros.physics.config import LiftCase, parse_case
        from liftsim_ros.study.case import CaseOptions, CaseSim
        from liftsim_ros.study.metrics import case_row
        from liftsim_ros.study.policies import make_policy
        from liftsim_ros.study.storms import storm_duration_s, storm_from_spec
        from liftsim_ros.study.traffic import TrafficSpec

        case = parse_case(yaml.safe_load(body["case_yaml"]), body["case_source"])
        if not isinstance(case, LiftCase):
            raise ConfigError("case", body["case_source"], "must be a lift case (kind: lift)")
        storm_spec = dict(body["storm"])
        dur = float(body["duration_s"])
        if storm_spec.get("kind", "synthetic") == "synthetic":
            storm_spec.setdefault("duration_s", dur)
        storm = storm_from_spec(storm_spec, f"storms.{body['storm_name']}", Path(body["base_dir"]))
        dur = min(dur, storm_duration_s(storm))
        opts = CaseOptions(duration_s=dur, **dict(body.get("options") or {}))
        policy = make_policy(body["policy"], body["params"])
        sim = CaseSim(case, storm, TrafficSpec.from_mapping(body["traffic"]), policy, opts)
        res = sim.run()
        row = case_row(body["storm_name"], body["policy_label"], res, {
            "traffic": body["traffic_name"], "policy_kind": body["policy"], "case_id": body["id"],
            "params": json.dumps(body["params"], sort_keys=True), "hash": body["hash"], "error": "",
        })  # fmt: skip
        return {"id": body["id"], "row": row, "timeline": {k: v.tolist() for k, v in res.timeline.items()}, "error": ""}
    except Exception:  # a failing case is reported, the study goes on
        return {
            "id": body["id"], "row": None, "timeline": None, "error": traceback.format_exc(),
            "wall_s": time.perf_counter() - wall0,
        }  # fmt: skip


def _stored(out: Path, body: Mapping[str, Any]) -> dict[str, Any] | None:
    f = out / "cases" / f"{body['id']}.json"
    if not f.is_file():
        return None
    try:
        row = json.loads(f.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    return row if isinstance(row, dict) and row.get("hash") == body["hash"] else None


def _store(out: Path, res: Mapping[str, Any]) -> None:
    (out / "cases").mkdir(parents=True, exist_ok=True)
    (out / "timelines").mkdir(parents=True, exist_ok=True)
    if res["timeline"] is not None:
        arrays: dict[str, Any] = {k: np.asarray(v) for k, v in res["timeline"].items()}
        np.savez_compressed(out / "timelines" / f"{res['id']}.npz", **arrays)
    tmp = out / "cases" / f"{res['id']}.json.tmp"
    tmp.write_text(json.dumps(res["row"], default=float), encoding="utf-8")
    tmp.replace(out / "cases" / f"{res['id']}.json")  # atomic: a half-written case is never "finished"


class _Progress:
    def __init__(self, total: int, stream: TextIO | None):
        self.total, self.stream, self.done, self.failed = total, stream, 0, 0
        self.wall0 = time.perf_counter()
        self.tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)())

    def tick(self, label: str, failed: bool = False) -> None:
        self.done += 1
        self.failed += int(failed)
        if self.stream is None:
            return
        el = time.perf_counter() - self.wall0
        eta = el / self.done * (self.total - self.done)
        n = 24
        fill = round(n * self.done / max(self.total, 1))
        failed_txt = f", {self.failed} failed" if self.failed else ""
        line = (f"study [{'#' * fill}{'.' * (n - fill)}] {self.done}/{self.total} cases{failed_txt}, "
                f"{el:.0f} s, ETA {eta:.0f} s  {label}")  # fmt: skip
        if self.tty:
            self.stream.write("\r" + line[:160].ljust(160))
            if self.done == self.total:
                self.stream.write("\n")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


@dataclass
class StudyOutcome:
    rows: list[dict[str, Any]]
    failures: list[tuple[str, str]]
    skipped: int
    ran: int
    wall_s: float
    workers: int
    ran_sim_s: float = 0.0


def run_study(
    cases: Sequence[Mapping[str, Any]],
    out: str | Path,
    workers: int = 2,
    scheduler: str | None = None,
    stream: TextIO | None = sys.stderr,
    runner: Callable[[Mapping[str, Any]], dict[str, Any]] = run_case_spec,
) -> StudyOutcome:
    """Run the cases not yet stored in ``out`` on Dask; store each as it finishes (module docstring)."""
    from distributed import Client, LocalCluster, as_completed

    outp = Path(out)
    outp.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    todo = []
    for body in cases:
        old = _stored(outp, body)
        if old is not None:
            rows.append(old)
        else:
            todo.append(body)
    failures: list[tuple[str, str]] = []
    wall0 = time.perf_counter()
    n_workers = 0
    ran_sim_s = 0.0
    if todo:
        cluster = None
        if scheduler:
            client = Client(scheduler)
        else:
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address="127.0.0.1:0", silence_logs=40, memory_limit=0,
            )  # fmt: skip
            client = Client(cluster)
        try:
            n_workers = len(client.scheduler_info().get("workers", {})) or workers
            prog = _Progress(len(todo), stream)
            futures = client.map(runner, todo, key=[f"case-{b['id']}-{b['hash']}" for b in todo], pure=False)
            by_key = {f.key: b for f, b in zip(futures, todo, strict=True)}
            for fut in as_completed(futures):
                body = by_key[fut.key]
                try:
                    res = fut.result()
                except Exception:  # the worker itself died
                    res = {"id": body["id"], "row": None, "timeline": None, "error": traceback.format_exc()}
                if res["error"]:
                    failures.append((body["id"], res["error"]))
                    (outp / "failures").mkdir(exist_ok=True)
                    (outp / "failures" / f"{body['id']}.txt").write_text(res["error"], encoding="utf-8")
                    if stream is not None:
                        stream.write(f"\ncase {body['id']} FAILED:\n{res['error']}\n")
                    prog.tick(body["id"], failed=True)
                    continue
                _store(outp, res)
                fail_file = outp / "failures" / f"{body['id']}.txt"
                if fail_file.exists():
                    fail_file.unlink()
                rows.append(res["row"])
                ran_sim_s += float(res["row"]["sim_s"])
                prog.tick(body["id"])
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    return StudyOutcome(
        rows, failures, len(cases) - len(todo), len(todo), time.perf_counter() - wall0, n_workers, ran_sim_s
    )


def load_timelines(out: str | Path, rows: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, np.ndarray]]:
    """Stored time lines of the given result rows, by policy label."""
    got: dict[str, dict[str, np.ndarray]] = {}
    for r in rows:
        f = Path(out) / "timelines" / f"{r['case_id']}.npz"
        if f.is_file():
            with np.load(f) as z:
                got[str(r["policy"])] = {k: z[k] for k in z.files}
    return got


def write_parquet(rows: Sequence[Mapping[str, Any]], path: str | Path) -> None:
    """``results.parquet``: the required columns first, then every other column of the rows."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = list(REQUIRED_COLUMNS)
    for r in rows:
        cols += [k for k in r if k not in cols]
    data = {c: [r.get(c) for r in rows] for c in cols}
    pq.write_table(pa.table(data), str(path))


__all__ = ["StudyOutcome", "StudySpec", "expand", "load_study", "load_timelines", "run_case_spec", "run_study",
           "spec_hash", "write_parquet"]  # fmt: skip
