"""The MathematicalProgram transcription against the DDP-ADMM solver."""

import numpy as np
import pytest

from drake_softcto.paper import layout as L
from drake_softcto.paper.problem import SoftContactProblem
from drake_softcto.planning import admm_options
from drake_softcto.problem.config import load_config
from drake_softcto.solvers.admm import ADMMSolver
from drake_softcto.solvers.evaluation import evaluate_solution
from drake_softcto.solvers.mathematical_program import (
    Transcription,
    TranscriptionOptions,
    solve_with_mathematical_program,
)
from tests.solvers.window_checks import check_window

# A short line (N = 4): small enough for the general NLP solvers.
SMALL = ("task: {path: line, duration: 0.32, size: 0.005}\n"
         "solver: {horizon: 4, workers: 1, initial_guess: hold}\n")


@pytest.fixture(scope="module")
def small():
    config = load_config(text=SMALL)
    problem = SoftContactProblem(config)
    x, u = problem.initial_guess()
    admm = ADMMSolver(problem, admm_options(config)).solve(
        u, x, initial_is_rollout=False)
    yield problem, x, u, admm
    problem.close()


@pytest.mark.parametrize("scaled", [False, True])
def test_window_derivatives_match_finite_differences_and_sparsity(scaled):
    config = load_config(text="task: {path: circle, duration: 0.4, "
                              "size: 0.01}\nsolver: {horizon: 5, "
                              "workers: 1}\n")
    problem = SoftContactProblem(config)
    try:
        x, u = problem.initial_guess("hold")
        transcription = Transcription(problem, TranscriptionOptions(
            knots_per_binding=3, variable_scaling=scaled))
        assert len(transcription.windows) == 2
        window = transcription.windows[1]
        rng = np.random.default_rng(0)
        z = np.concatenate([x[3:6].reshape(-1), u[3:5].reshape(-1)])
        z = z / window.scale  # the program's variables
        assert np.any(window.scale != 1.0) == scaled
        z = z + 1e-3 * rng.standard_normal(z.size) * (np.abs(z) + 0.1)
        declared = check_window(problem, window, z)
        assert declared.mean() < 0.6  # the structural zeros are declared
    finally:
        problem.close()


@pytest.mark.parametrize("scaled", [False, True])
def test_snopt_and_admm_reach_the_same_optimum_from_the_same_guess(small,
                                                                    scaled):
    problem, x, u, admm = small
    assert admm.status == "converged"
    snopt = solve_with_mathematical_program(
        problem, "snopt", x, u, options=TranscriptionOptions(
            optimality_tolerance=1e-5, feasibility_tolerance=1e-7,
            time_limit=120.0, variable_scaling=scaled))
    assert snopt.status == "converged", snopt.message
    # The task-space optimum is not known in advance (cost ~0.056 against
    # ~23 at the guess); both get there, and to the same states.
    initial = problem.calc(x, u)[0]
    assert admm.cost < 1e-2 * initial
    # Same optimum to SNOPT's tolerance (the ADMM's is the lower one).
    assert admm.cost == pytest.approx(snopt.cost, rel=1e-3)
    assert admm.cost <= snopt.cost * (1 + 1e-6)
    for result in (admm, snopt):
        quality = evaluate_solution(problem, result.x_trj, result.u_trj)
        assert quality.max_constraint_violation < 1e-6
        # SNOPT's feasibility tolerance (relative to the variables'
        # size, larger in the scaled units); the ADMM returns rollouts.
        assert quality.violations["dynamics"] < (1e-6 if scaled else 1e-7)
    assert evaluate_solution(problem, admm.x_trj,
                             admm.u_trj).violations["dynamics"] < 1e-9
    dx = np.abs(snopt.x_trj - admm.x_trj)
    assert dx[:, L.P_E].max() < 1e-6  # m
    assert dx[:, L.F].max() < 1e-3  # N
    # The arm's self-motion is held only by the weak posture term (0.1):
    # a flat direction, determined to SNOPT's tolerance (4e-3 rad seen).
    assert dx[:, L.Q].max() < 1e-2  # rad


def test_admm_optimum_is_a_kkt_point_of_the_nlp_for_ipopt(small):
    """IPOPT started at the ADMM solution stays there: the two
    formulations (costs, constraints, derivatives) agree.

    IPOPT as a warm start at a solution is run: a monotone barrier from
    a small ``mu_init``. With the adaptive barrier (the transcription's
    default, for far guesses) it leaves the optimum and its
    limited-memory Hessian brings it back slowly: from an ADMM answer
    and five copies perturbed by 1e-10 in the inputs, 2 of 6 ended
    "Error in step computation" (after up to 152 iterations; also with
    a small ``mu_init``), the others took 48-63; with this setup all 6
    converged in 3 iterations, 5e-10 (relative) from the ADMM's cost."""
    problem, _, _, admm = small
    ipopt = solve_with_mathematical_program(
        problem, "ipopt", admm.x_trj, admm.u_trj,
        options=TranscriptionOptions(
            optimality_tolerance=1e-6, feasibility_tolerance=1e-7,
            time_limit=120.0,
            ipopt_options={"mu_strategy": "monotone", "mu_init": 1e-6}))
    assert ipopt.status == "converged", ipopt.message
    # Neither lower (a certificate) nor far above.
    assert ipopt.cost == pytest.approx(admm.cost, rel=1e-7)
    assert ipopt.iterations <= 10
    dx = np.abs(ipopt.x_trj - admm.x_trj)
    assert dx[:, L.P_E].max() < 1e-6
    assert dx[:, L.F].max() < 1e-3
    assert set(ipopt.trace) >= {"cost", "primal_residual", "dual_residual"}
    assert len(ipopt.trace["cost"]) == ipopt.iterations + 1


def test_a_time_cap_gives_status_time_limit_and_the_last_iterate(small):
    problem, x, u, _ = small
    for solver in ("ipopt", "snopt"):
        result = solve_with_mathematical_program(
            problem, solver, x, u, options=TranscriptionOptions(
                optimality_tolerance=1e-12, time_limit=0.5))
        assert result.status == "time_limit", (solver, result.message)
        assert result.solve_time < 10.0
        assert np.all(np.isfinite(result.x_trj))
        assert np.isfinite(result.cost)


def test_undefined_model_points_become_nan_not_a_crash(small):
    """An evaluation where the contact step fails returns NaN values (a
    trial point of the solver), and the window recovers afterwards."""
    problem, x, u, _ = small
    transcription = Transcription(problem)
    window = transcription.windows[0]
    z = np.concatenate([x.reshape(-1), u.reshape(-1)])
    calls = []
    original = problem.evaluate_block

    def failing(*args):
        calls.append(1)
        if len(calls) == 1:
            raise problem.evaluation_errors[0]("no solution here")
        return original(*args)

    problem.evaluate_block = failing
    try:
        assert np.all(np.isnan(window.constraints(z)))
        assert np.isnan(window.cost(z))
        assert window.failed_evaluations == 1
        assert np.all(np.isfinite(window.constraints(z + 1e-9)))
    finally:
        del problem.evaluate_block
