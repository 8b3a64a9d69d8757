"""Plans in which a constraint set must bind, solved from the default
guess: the optimizer has to find where, and the set is reported active.

Each config pushes the task past one bound: a wrench limit below the
friction the circle needs, a force profile whose peak (or trough) leaves
``[min_normal_force, max_normal_force]``, a joint-limit margin that cuts
the path's postures, joint-rate limits below the motion's rates, a
duration short enough for the centripetal friction set.
"""

import pytest

from drake_softcto.planning import plan
from drake_softcto.problem.config import load_config

BASE = ("task: {{path: circle, size: 0.025{task}}}\n"
        "solver: {{horizon: 30}}\n{extra}")

CASES = {
    # ~4 N of friction and inertia needed; 3.5 N allowed.
    "wrench_force": (", duration: 2.0",
                     "constraints: {wrench_force_limit: 3.5}\n",
                     "input_limits"),
    # F_d(t) = 5 + sin(2 pi t): peaks at 6 N, capped at 5.5 N.
    "max_normal_force": (", duration: 2.0, force_profile: sine, "
                         "force_amplitude: 1.0, force_period: 1.0, "
                         "max_normal_force: 5.5", "", "max_normal_force"),
    # F_d(t) ramps from 5 N to 1 N, floored at 2 N.
    "min_normal_force": (", duration: 2.0, force_profile: ramp, "
                         "force_amplitude: -4.0, min_normal_force: 2.0", "",
                         "min_normal_force"),
    # Joint 4 comes within 0.34 rad of its lower limit on the IK path
    # (0.42 rad at the start); 0.40 rad is kept.
    "joint_positions": (", duration: 2.0",
                        "constraints: {joint_limit_margin: 0.4}\n",
                        "joint_limits"),
    # Joint 4 needs 0.47 rad/s; 30 % of its 1.31 rad/s limit is 0.39.
    "joint_velocities": (", duration: 2.0",
                         "constraints: {velocity_limit_fraction: 0.3}\n",
                         "joint_limits"),
    # Joint 2 needs 16.5 % of its 320 N m to hold, 18.6 % on the IK path;
    # 17.5 % allowed. (Without solver.balancing_hold, rho flip-flopped
    # between 0.4 and 0.8 every iteration here: 200 iterations.)
    "effort": (", duration: 2.0",
               "constraints: {effort_limit_fraction: 0.175}\n",
               "input_limits"),
    # The circle in 0.6 s: 0.49 m/s at its peak, where m |kappa| v^2 <=
    # mu F_z allows 0.43 m/s.
    "centripetal_friction": (", duration: 0.6", "",
                             "centripetal_friction"),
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
    assert result.iterations <= 120
    # The certificate: SNOPT started at the ADMM's answer (same problem,
    # same judge) finds no cost lower by 0.1 % at equal or smaller
    # violation.
    _certify(result, plan(result.config, "snopt",
                          warm_start=(result.x_trj, result.u_trj)))


def _certify(admm, nlp) -> None:
    # SNOPT's info 3 ("requested accuracy could not be achieved") is a
    # point it cannot improve; the cost test below still applies (seen on
    # the friction case: 1 major iteration, cost -1e-7 relative; IPOPT
    # certifies the same plan in 191 iterations, +5e-9).
    assert nlp.status == "converged" or "SNOPT info 3" in nlp.message, (
        nlp.message)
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
    nlp = plan(config, "ipopt", warm_start=(admm.x_trj, admm.u_trj))
    _certify(admm, nlp)
    assert nlp.active_constraints[name] > 0
