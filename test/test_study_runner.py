"""The study on Dask: a local cluster of two workers (loopback), results.parquet, resume, a failing case."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from liftsim_ros.errors import ConfigError
from liftsim_ros.study import runner
from liftsim_ros.study.metrics import REQUIRED_COLUMNS

ROOT = Path(__file__).resolve().parents[1]

STUDY = f"""
kind: study
name: tiny
case: {ROOT / "config" / "highrise.yaml"}
duration_s: 4.0
options: {{n_points: 5}}
traffic: {{name: busy, period: up_peak, arrival_rate_per_h: 1800.0, seed: 3}}
storms:
  - name: calm
    freq_hz: [0.2, 0.18]
    damping_ratio: 0.015
    seed: 1
    response: {{rms_ref_m: [0.01, 0.01]}}
  - name: broken
    kind: accel_csv
    path: no_such_recording.csv
policies:
  - name: none
  - name: threshold
    params: {{slow_m: 0.05, park_m: 0.1}}
    grid: {{calm_s: [10.0, 20.0]}}
"""


def test_study_file_expands_to_the_grid(tmp_path):
    f = tmp_path / "study.yaml"
    f.write_text(STUDY)
    spec = runner.load_study(f)
    cases = runner.expand(spec)
    assert len(cases) == 2 * 3
    assert {c["policy_label"] for c in cases} == {"none", "threshold[calm_s=10]", "threshold[calm_s=20]"}
    assert len({c["hash"] for c in cases}) == 6
    f.write_text(STUDY.replace("slow_m: 0.05", "slow_m: 0.5"))
    with pytest.raises(ConfigError, match=r"threshold\.park_m"):
        runner.load_study(f)


@pytest.mark.slow
def test_study_on_two_local_workers_resumes_and_reports_failures(tmp_path):
    import pyarrow.parquet as pq

    f = tmp_path / "study.yaml"
    f.write_text(STUDY)
    cases = runner.expand(runner.load_study(f))
    out = tmp_path / "out"
    log = io.StringIO()
    res = runner.run_study(cases, out, workers=2, stream=log)
    assert res.workers == 2 and res.ran == 6 and res.skipped == 0
    failed = {cid for cid, _ in res.failures}
    assert failed == {c["id"] for c in cases if c["storm_name"] == "broken"}
    tb = dict(res.failures)[next(iter(failed))]
    assert "Traceback" in tb and "no_such_recording.csv" in tb
    assert "FAILED" in log.getvalue() and "6/6 cases" in log.getvalue()
    assert len(res.rows) == 3
    runner.write_parquet(res.rows, out / "results.parquet")
    table = pq.read_table(out / "results.parquet")
    assert table.column_names[: len(REQUIRED_COLUMNS)] == list(REQUIRED_COLUMNS)
    assert table.num_rows == 3
    # re-run: the finished cases are skipped, the failed ones tried again
    again = runner.run_study(cases, out, workers=2, stream=None)
    assert again.skipped == 3 and again.ran == 3 and len(again.failures) == 3
    assert sorted(r["case_id"] for r in again.rows) == sorted(r["case_id"] for r in res.rows)
