"""Results writing: percentiles as numpy computes them, limit violations counted on
trajectories built to break each limit once."""

from __future__ import annotations

import json

import numpy as np

from scenarios.report import limit_violations, p50_p99, write_results


def test_percentiles_are_numpys_rounded_to_a_tenth():
    v = np.random.default_rng(0).exponential(3.0, 1001)
    assert p50_p99(v) == {"p50": round(float(np.percentile(v, 50)), 1),
                          "p99": round(float(np.percentile(v, 99)), 1)}


def test_each_broken_limit_is_counted_and_a_trajectory_within_them_counts_nothing():
    dt = 0.001
    t = np.arange(0, 1, dt)
    q = 0.1 * np.sin(2 * np.pi * t)[:, None]
    dq, ddq = np.gradient(q, dt, axis=0), np.gradient(np.gradient(q, dt, axis=0), dt, axis=0)
    lim = dict(q_min=np.array([-1.0]), q_max=np.array([1.0]), v_max=np.array([1.0]),
               a_max=np.array([10.0]), j_max=np.array([1e3]), dt_s=dt)
    assert limit_violations(q, dq, ddq, **lim) == {"position": 0, "velocity": 0, "acceleration": 0, "jerk": 0}
    q2, dq2, ddq2 = q.copy(), dq.copy(), ddq.copy()
    q2[10], dq2[20], ddq2[30] = 1.5, 2.0, 20.0
    got = limit_violations(q2, dq2, ddq2, **lim)
    assert got["position"] == 1 and got["velocity"] == 1 and got["acceleration"] == 1 and got["jerk"] >= 1


def test_results_are_written_as_json_and_markdown(tmp_path, capsys):
    write_results(tmp_path / "r.json", {"a": 1}, "| a |\n| 1 |\n")
    assert json.loads((tmp_path / "r.json").read_text()) == {"a": 1}
    assert (tmp_path / "r.md").read_text().startswith("| a |") and "| 1 |" in capsys.readouterr().out


def test_a_full_run_writes_its_results_page_with_command_commit_and_machine(tmp_path, monkeypatch):
    from scenarios.report import write_results_page

    monkeypatch.setenv("GESTUREARM_RESULTS_DIR", str(tmp_path / "results"))
    path = write_results(tmp_path / "r.json", {"a": 1}, "| a |\n| 1 |\n", page="bench-x",
                         command="gesturearm bench x --json r.json")
    text = path.read_text()
    assert path == tmp_path / "results" / "bench-x.md"
    assert "`gesturearm bench x --json r.json`" in text and "- commit: " in text and "cores" in text
    assert text.endswith("| a |\n| 1 |\n")
    monkeypatch.delenv("GESTUREARM_RESULTS_DIR")
    assert write_results_page("y", "t", "c", results_dir=tmp_path / "absent" / "results") is None
