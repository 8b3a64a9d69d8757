"""Planning on the welded model (``model.kind: welded``)."""

import numpy as np
import pytest

from drake_softcto.benchmarks.cases import BINDING_CASES, binding_case_config
from drake_softcto.paper import layout as L
from drake_softcto.planning import make_problem, plan
from drake_softcto.problem.config import ConfigError, load_config
from drake_softcto.welded import layout as W
from tests.solvers.window_checks import check_window


@pytest.fixture(scope="module")
def circle():
    config = load_config(text="task: {path: circle}\n"
                         "solver: {horizon: 50}\nmodel: {kind: welded}\n")
    return config, plan(config)


def test_circle_converges_from_hold_and_tracks(circle):
    _, result = circle
    assert result.status == "converged", result.message
    assert result.metrics["normal_force_rmse_N"] < 0.05  # 1 % of F_d
    assert result.metrics["path_rmse_m"] < 1e-3
    assert result.max_constraint_violation <= 1e-6
    # The plan comes out in the paper's layout (what validation reads).
    assert result.x_trj.shape == (51, L.NX)
    assert result.u_trj.shape == (50, L.NU)
    assert result.model_x.shape == (51, W.NX)


def test_open_loop_rollout_follows_the_plan(circle):
    """No unstable mode: the planned torques replayed from the start
    state, and from a start 1 um / 1 urad / 1 mN off it, stay on the
    planned tip path."""
    config, result = circle
    problem = make_problem(config)
    dyn = problem.dynamics
    planned = dyn.kinematics(result.model_x).p_WE
    for offset in (0.0, 1e-6):
        x0 = result.model_x[0] + offset
        rolled = dyn.rollout(x0, result.model_u)
        tip = dyn.kinematics(rolled).p_WE
        assert np.max(np.linalg.norm(tip - planned, axis=1)) < 1e-3


def test_paper_layout_is_the_forward_kinematics(circle):
    config, result = circle
    problem = make_problem(config)
    kin = problem.dynamics.kinematics(result.model_x)
    assert np.allclose(result.x_trj[:, L.P_E], kin.p_WE, atol=1e-12)
    assert np.allclose(result.x_trj[:, L.V_E], kin.v_WE, atol=1e-12)
    assert np.allclose(result.u_trj[:, L.TAU_U], result.model_u)
    # The flange wrench holds the tool against gravity and the pad.
    assert np.all(np.abs(result.u_trj[:, L.W_FORCE][:, 2]
                         - (problem.tool.mass * 9.81 - 5.0)) < 0.2)


#: Binding sets of the welded problem, all nonlinear path constraints
#: (:data:`~drake_softcto.benchmarks.cases.BINDING_CASES`): the model.
#: On the friction case the margin is balanced like a block (the
#: multiplier rule alone had grown its penalty to 4e4 and did not
#: converge in 200 iterations).
BINDING = {"max_normal_force": "kind: welded",
           "centripetal_friction": "kind: welded, derivatives: pinocchio"}


@pytest.mark.parametrize("name", sorted(BINDING))
def test_binding_set_is_met_through_the_path_constraints(name):
    result = plan(load_config(text=binding_case_config(name, 30)
                              + f"model: {{{BINDING[name]}}}\n"))
    assert result.status == "converged", result.message
    assert result.active_constraints[name] > 0
    assert result.violations[BINDING_CASES[name][2]] <= 1e-4


def test_bad_model_keys_are_named():
    with pytest.raises(ConfigError, match="model.kind"):
        load_config(text="model: {kind: rigid}\n")
    with pytest.raises(ConfigError, match="task_space"):
        load_config(text="model: {kind: welded}\n"
                    "cost: {objective: trajectory}\n")


def test_pinocchio_backend_plans_the_same_circle(circle):
    """The default (compiled) model and Pinocchio with numpy: one plan."""
    config, result = circle
    assert config.model.derivatives == "compiled"
    other = plan(load_config(text="task: {path: circle}\n"
                             "solver: {horizon: 50}\nmodel: {kind: welded, "
                             "derivatives: pinocchio}\n"))
    assert other.status == "converged", other.message
    assert np.max(np.abs(other.x_trj - result.x_trj)) < 1e-6
    with pytest.raises(ConfigError, match="model.kind: welded"):
        load_config(text="model: {kind: paper, derivatives: pinocchio}\n")
    # Left unset, each model's own default is filled in.
    assert load_config().model.derivatives == "compiled"
    assert load_config(text="model: {kind: paper}\n").model.derivatives \
        == "drake_autodiff"


SMALL = ("task: {path: line, duration: 0.32, size: 0.005}\n"
         "solver: {horizon: 4}\nmodel: {kind: welded}\n")


def test_window_derivatives_of_the_transcription():
    """The welded problem through the MathematicalProgram transcription:
    every row's gradient (the wrench rows on the interval's start and
    input included) against central differences, and inside the
    declared sparsity."""
    from drake_softcto.solvers.mathematical_program import (
        Transcription,
        TranscriptionOptions,
    )

    problem = make_problem(load_config(text=SMALL))
    x, u = problem.initial_guess()
    window = Transcription(problem, TranscriptionOptions(
        knots_per_binding=2)).windows[1]
    rng = np.random.default_rng(0)
    z = np.concatenate([x[2:5].reshape(-1), u[2:4].reshape(-1)])
    z = z + 1e-3 * rng.standard_normal(z.size) * (np.abs(z) + 0.1)
    check_window(problem, window, z)


#: N = 6: at N = 4 (``SMALL``) the line has two local minima 20 % apart
#: (costs 0.256 and 0.206, both passing the KKT judge), and from the
#: ADMM's plan IPOPT's path went to either with perturbations of 1e-8 in
#: the guess (1 in 4 converged near it); at N = 6, 4 in 4 did.
CERTIFIED = SMALL.replace("horizon: 4", "horizon: 6")


def test_ipopt_certifies_the_welded_admm_plan():
    config = load_config(text=CERTIFIED)
    admm = plan(config)
    assert admm.status == "converged", admm.message
    ipopt = plan(config, "ipopt", warm_start=(admm.model_x, admm.model_u))
    assert ipopt.status == "converged", ipopt.message
    assert ipopt.cost >= admm.cost * (1 - 1e-3)
    assert ipopt.x_trj.shape == admm.x_trj.shape  # the paper's layout



def test_a_trial_that_loses_contact_is_not_admissible():
    """``admissible``: refused when a knot in contact before is out of
    contact in the trial, accepted otherwise (also where both are out)."""
    from drake_softcto.welded.problem import WeldedSoftContactProblem

    p = WeldedSoftContactProblem(load_config(
        text="task: {path: line, duration: 0.32, size: 0.005}\n"
             "solver: {horizon: 4}\n"))
    x_bar = np.tile(p.x0, (5, 1))
    assert x_bar[:, W.F][:, 2].min() > 0.0
    x = x_bar.copy()
    x[:, W.F] *= 0.5
    assert p.admissible(x_bar, x)
    x[2, W.F] = 0.0
    assert not p.admissible(x_bar, x)
    x_bar[2, W.F] = 0.0  # out of contact before too
    assert p.admissible(x_bar, x)


def test_chatter_measures_the_knot_rate_alternation_of_speed_and_roll():
    """``chatter``: 0 on the reference's own speed, the alternation's
    size over the peak speed when every other knot is slowed, the
    rolling channel from the tool's tangential angular rate; the message
    only above the ratio."""
    from drake_softcto.welded.problem import (
        CHATTER_RATIO,
        WeldedSoftContactProblem,
    )

    p = WeldedSoftContactProblem(load_config(
        text="task: {path: line}\nsolver: {horizon: 20}\n"))
    x = p.initial_guess()[0]
    ref = p.reference.v_WE
    kin = p.dynamics.kinematics(x)
    kin.v_WE = ref.copy()
    kin.w_WT = np.zeros_like(kin.w_WT)
    assert p.chatter(x, kin) == pytest.approx((0.0, 0.0), abs=1e-12)
    peak = np.max(np.linalg.norm(ref[:, :2], axis=1))
    slow = ref.copy()
    slow[1::2, :2] *= 0.0  # every other knot stopped
    kin.v_WE = slow
    speed, rolling = p.chatter(x, kin)
    s = np.linalg.norm(slow[:, :2], axis=1) - np.linalg.norm(ref[:, :2],
                                                            axis=1)
    assert speed == pytest.approx(
        np.sqrt(np.mean(np.diff(s, 2) ** 2)) / peak, rel=1e-12)
    assert speed > CHATTER_RATIO and rolling == 0.0
    kin.v_WE = ref.copy()
    kin.w_WT[1::2, 0] = peak / p.contact.radius  # rolls at the peak speed
    speed, rolling = p.chatter(x, kin)
    assert speed == pytest.approx(0.0, abs=1e-12) and rolling > 1.0
    assert p.chatter_message(*p.chatter(p.initial_guess()[0])) is None
    assert "tip-speed alternation 0.90" in p.chatter_message(0.9, 0.1)
