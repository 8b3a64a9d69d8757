"""Plans in which a constraint set must bind, solved from the default
guess: the optimizer has to find where, and the set is reported active.

Each config pushes the task past one bound: a wrench limit below the
friction the circle needs, a force profile whose peak (or trough) leaves
``[min_normal_force, max_normal_force]``, a joint-limit margin that cuts
the path's postures, joint-rate limits below the motion's rates, a
duration short enough for the centripetal friction set.
"""

import pytest

from drake_softcto.benchmarks.cases import (
    BINDING_CASES,
    PROFILE_CASES,
    binding_case_config,
)
from drake_softcto.planning import plan
from drake_softcto.problem.config import load_config


@pytest.mark.parametrize("name", sorted(BINDING_CASES))
def test_binding_set_is_found_met_and_reported(name):
    violation = BINDING_CASES[name][2]
    result = plan(load_config(text=binding_case_config(name, 30)))
    assert result.status == "converged", result.message
    assert result.active_constraints[name] > 0
    # In the constraint's own unit (N).
    assert result.violations[violation] <= 1e-4
    assert result.max_constraint_violation <= 1e-4
    assert result.iterations <= 120
    # The certificate: SNOPT started at the ADMM's answer (same problem,
    # same judge) finds no cost lower by 0.1 % at equal or smaller
    # violation.
    _certify(result, plan(result.config, "snopt",
                          warm_start=(result.model_x, result.model_u)))


@pytest.mark.parametrize("name", sorted(PROFILE_CASES))
def test_force_profiles_and_the_torque_limit_bind_and_converge(name):
    """The force sets under constant and ramp or sine profiles, and the
    wrench torque limit: certified, the set active and met."""
    (binding,) = PROFILE_CASES[name][2]
    result = plan(load_config(text=binding_case_config(name, 30)))
    assert result.status == "converged", result.message
    assert result.kkt is not None and result.kkt.passed
    assert result.active_constraints[binding] > 0
    assert result.max_constraint_violation <= 1e-4
    assert result.iterations <= 120


def test_joint_limit_at_n100_ends_with_an_active_set_step():
    """The joint-limit case at N = 100: the ADMM's active set holds
    knots whose multipliers point into the set; the polish releases them
    (without that step every polish was refused for a wrong sign and 200
    iterations ended at a violation of 4.7e-4)."""
    result = plan(load_config(text=binding_case_config("joint_positions",
                                                       100)))
    assert result.status == "converged", result.message
    assert result.stopping_rule == "early_polish"
    assert result.active_constraints["joint_positions"] > 0
    assert result.max_constraint_violation <= 1e-4
    assert result.iterations <= 120


def _certify(admm, nlp) -> None:
    # SNOPT's info 3 ("requested accuracy could not be achieved") is a
    # point it cannot improve; the cost test below still applies (seen on
    # the friction case: 1 major iteration, cost -1e-7 relative; IPOPT
    # certifies the same plan in 191 iterations, +5e-9).
    # IPOPT started at an optimum may wander and end at its iteration cap
    # (docs: warm starts): its end point must then pass the KKT judge.
    # The ADMM's plan itself passed the judge (status converged).
    assert admm.kkt is not None and admm.kkt.passed
    assert (nlp.status == "converged" or "SNOPT info 3" in nlp.message
            or (nlp.kkt is not None and nlp.kkt.passed)), nlp.message
    lower = nlp.cost < admm.cost * (1 - 1e-3)
    as_feasible = (nlp.max_constraint_violation
                   <= admm.max_constraint_violation + 1e-6)
    assert not (lower and as_feasible), (nlp.cost, admm.cost)


# Tiny horizons for the NLP certificate (IPOPT is slow on the long ones:
# the benchmark issue's matter). A short line, N = 4. (No wrench case
# here: on this line a binding wrench limit is not solved by the ADMM in
# 200 iterations, see the closing note of the planning issue.)
TINY = ("task: {{path: line, duration: 0.32, size: 0.005{task}}}\n"
        "solver: {{horizon: 4, workers: 1}}\n{extra}")
TINY_CASES = {
    "max_normal_force": (", force_profile: ramp, force_amplitude: 2.0, "
                         "max_normal_force: 5.5", ""),
    "min_normal_force": (", force_profile: ramp, force_amplitude: -4.0, "
                         "min_normal_force: 3.0", ""),
}


@pytest.mark.parametrize("name", sorted(TINY_CASES))
def test_nlp_started_at_the_admm_answer_finds_nothing_better(name):
    """The certificate: IPOPT, started at the ADMM's converged plan of
    the same problem, must not lower the cost by more than 0.1 % at equal
    or smaller violation."""
    task, extra = TINY_CASES[name]
    config = load_config(text=TINY.format(task=task, extra=extra))
    admm = plan(config)
    assert admm.status == "converged", admm.message
    assert admm.active_constraints[name] > 0
    assert admm.max_constraint_violation <= 1e-4
    nlp = plan(config, "ipopt", warm_start=(admm.model_x, admm.model_u))
    _certify(admm, nlp)
    assert nlp.active_constraints[name] > 0
