"""Plans in which a constraint set must bind, solved from the default
guess: the optimizer has to find where, and the set is reported active.

Each config pushes the task past one bound: a force profile whose peak
(or trough) leaves ``[min_normal_force, max_normal_force]``.
"""

import pytest

from drake_softcto.planning import plan
from drake_softcto.problem.config import load_config

BASE = ("task: {{path: circle, duration: 2.0, size: 0.025{task}}}\n"
        "solver: {{horizon: 30}}\n{extra}")

# The wrench limit (circle, 3.5 N) is in test_tasks.py with looser ADMM
# tolerances: at the defaults its linear tail needs > 200 iterations.
CASES = {
    # F_d(t) = 5 + sin(2 pi t): peaks at 6 N, capped at 5.5 N.
    "max_normal_force": (", force_profile: sine, force_amplitude: 1.0, "
                         "force_period: 1.0, max_normal_force: 5.5", "",
                         "max_normal_force"),
    # F_d(t) ramps from 5 N to 1 N, floored at 2 N.
    "min_normal_force": (", force_profile: ramp, force_amplitude: -4.0, "
                         "min_normal_force: 2.0", "", "min_normal_force"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_binding_set_is_found_met_and_reported(name):
    task, extra, violation = CASES[name]
    result = plan(load_config(text=BASE.format(task=task, extra=extra)))
    assert result.status == "converged", result.message
    assert result.active_constraints[name] > 0
    # In the constraint's own unit (N).
    assert result.violations[violation] <= 1e-4
    assert result.max_constraint_violation <= 1e-4
