"""The paper's three tasks, on short horizons, solved by DDP-ADMM."""

import numpy as np
import pytest

from drake_softcto.paper import layout as L
from drake_softcto.planning import plan
from drake_softcto.problem.config import load_config

SHORT = {"line": 0.06, "circle": 0.025, "eight": 0.03}
DURATION = {"line": 2.0, "circle": 2.0, "eight": 3.0}
HORIZON = {"line": 30, "circle": 30, "eight": 45}


def _config(path, extra=""):
    return load_config(text=(
        f"task: {{path: {path}, duration: {DURATION[path]}, size: "
        f"{SHORT[path]}}}\nsolver: {{horizon: {HORIZON[path]}}}\n"
        + extra))


@pytest.mark.parametrize("path", sorted(SHORT))
def test_task_converges_and_meets_the_constraints(path):
    result = plan(_config(path))
    assert result.status == "converged", result.message
    assert result.primal_residual <= 1e-3
    assert result.max_constraint_violation <= 1e-3
    for name, value in result.violations.items():
        assert value <= 1e-3, name
    force = result.config.task.desired_normal_force
    assert result.metrics["normal_force_rmse_N"] <= 0.01 * force
    assert result.metrics["path_rmse_m"] <= 2e-3
    # The plan is a rollout of the model from the preloaded start.
    x, u = result.x_trj, result.u_trj
    assert x[0, L.F][2] == pytest.approx(force)
    assert np.all(np.isfinite(x)) and u.shape == (HORIZON[path], L.NU)


def test_time_limit_is_reported_not_hidden():
    result = plan(_config("line", "solver: {time_limit: 0.001}\n"))
    assert result.status == "time_limit"
    assert not result.converged
