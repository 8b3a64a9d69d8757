"""Campaign cases on the local pool and on a local Ray instance."""

import subprocess
import sys

import pytest

from drake_softcto.benchmarks import campaign
from drake_softcto.benchmarks.executors import check_executor, run_unordered


def test_ray_and_the_local_pool_give_the_same_rows(tmp_path):
    """Two real cases (a plain and a rate-limited one of the seed-0
    draw) solved as Ray tasks and in the process pool: the same
    statuses, iterations and costs."""
    pytest.importorskip("ray")
    cases = {c.name: c for c in campaign.draw_cases(20, seed=0)}
    chosen = [cases["case_005"], cases["case_017"]]
    rows = {}
    for executor in ("local", "ray"):
        out = tmp_path / executor
        out.mkdir()
        got = dict(run_unordered(campaign.solve_case,
                                 [(c, str(out)) for c in chosen], executor,
                                 workers=2))
        rows[executor] = [got[i] for i in range(len(chosen))]
    for a, b in zip(rows["local"], rows["ray"], strict=True):
        assert a["status"] == b["status"] != "error", (a, b)
        assert a["iterations"] == b["iterations"]
        assert a["cost"] == pytest.approx(b["cost"], rel=1e-12)


def test_bad_executor_flags_are_one_line_and_exit_2(tmp_path):
    with pytest.raises(ValueError, match="--executor must be one of"):
        check_executor("slurm", None)
    with pytest.raises(ValueError, match="--address needs --executor ray"):
        check_executor("local", "auto")
    out = tmp_path / "b"
    for extra in (["--executor", "ray"], ["--address", "auto"]):
        done = subprocess.run(
            [sys.executable, "-m", "drake_softcto", "benchmark",
             "--out", str(out), *extra], capture_output=True, text=True)
        assert done.returncode == 2, done.stderr
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and "--" in lines[0], done.stderr
        assert "Traceback" not in done.stderr


def test_solver_benchmark_cases_in_a_pool_as_in_process():
    """The solver benchmark's (task, horizon) cases through the pool of
    two workers give the section of the in-process run, in the suite's
    order: the same statuses, iterations, costs and verdicts (the welded
    model's short cases solve in about a second each)."""
    from drake_softcto.benchmarks import solvers

    kw = dict(suite="tasks", horizons=(20,), solvers=("admm",),
              reaching_horizons=(), time_limit=120.0,
              cases=("line", "circle"))
    here = solvers.run(**kw)
    pool = solvers.run(**kw, executor="local", workers=2)
    assert here["executor"] == {"kind": "in process", "workers": 1}
    assert pool["executor"] == {"kind": "local", "workers": 2}
    assert here["skipped"] == pool["skipped"] == []

    def key(section):
        return [(c["task"], c["horizon"], c["solver"], c["status"],
                 c["iterations"], round(c["cost"], 9), c["kkt_passed"])
                for c in section["cases"]]

    assert key(here) == key(pool)
    assert [k[:2] for k in key(pool)] == [("line", 20), ("circle", 20)]
    assert all(k[3] == "converged" and k[6] for k in key(pool))
