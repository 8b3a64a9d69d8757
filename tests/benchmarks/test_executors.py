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
