"""The peers of the DDP-ADMM on the welded soft-contact problem: the
per-knot protocol against the batch, Crocoddyl's action models against
finite differences, and each peer finding a plan the KKT judge
certifies."""

import numpy as np
import pytest

from drake_softcto.planning import make_problem, plan
from drake_softcto.problem.config import load_config
from drake_softcto.welded.problem import PATH_SCALE


@pytest.fixture(scope="module")
def circle():
    config = load_config(text="task: {path: circle, duration: 1.0, "
                              "size: 0.02}\nsolver: {horizon: 10}\n")
    problem = make_problem(config)
    rng = np.random.default_rng(3)
    x, u = problem.initial_guess()
    u = u + rng.normal(0.0, 0.5, u.shape)
    x = problem.dynamics.rollout(problem.x0, u)
    x[1:] += rng.normal(0.0, 1e-4, x[1:].shape)  # gaps (multiple shooting)
    return config, problem, x, u


def test_knot_terms_are_the_batch_at_each_knot(circle):
    """Per knot: the step, the cost term (summing to the total) and the
    path rows in calc_diff's layout; the values-only evaluation is
    evaluate_block's."""
    _, problem, x, u = circle
    n = problem.horizon
    block = problem.evaluate_block(x, u, 0)
    _, c, _ = problem.calc_diff(x, u)
    total = 0.0
    for k in range(n):
        t = problem.knot_terms(x[k], u[k], k)
        assert np.max(np.abs(t["x_next"] - block["x_next"][k])) < 1e-12
        assert np.max(np.abs(t["g"] - c[k] * PATH_SCALE)) < 1e-9
        total += t["cost"]
    t = problem.knot_terms(x[n], None, n)
    assert np.max(np.abs(t["g"][:2] - c[n, :2])) < 1e-9
    total += t["cost"]
    assert abs(total - block["cost"]) <= 1e-9 * abs(block["cost"])
    values = problem.evaluate_values(x, u)
    for key in ("x_next", "g"):
        assert np.max(np.abs(values[key] - block[key])) < 1e-9
    assert abs(values["cost"] - block["cost"]) < 1e-9 * abs(block["cost"])


def _fd(f, z, h=1e-6):
    return np.column_stack([(f(z + h * e) - f(z - h * e)) / (2 * h)
                            for e in np.eye(z.size)])


def test_crocoddyl_action_models_against_finite_differences(circle):
    """F_x, F_u, L_x, L_u, G_x, G_u of a running and the terminal model
    (their batch derivatives) against central differences of calc."""
    pytest.importorskip("crocoddyl")
    from drake_softcto.solvers.crocoddyl_solvers import shooting_problem

    _, problem, x, u = circle
    shooting, _ = shooting_problem(problem, constraints=True,
                                   control_limits=False)
    shooting.calc(list(x), list(u))
    shooting.calcDiff(list(x), list(u))
    k = 4
    model = shooting.runningModels[k]
    data = shooting.runningDatas[k]
    Fx, Fu = np.array(data.Fx), np.array(data.Fu)
    Lx, Lu = np.array(data.Lx), np.array(data.Lu)
    Gx, Gu = np.array(data.Gx), np.array(data.Gu)
    assert Gx.shape[0] == model.ng > 0
    probe = model.createData()

    def at(xk, uk):
        model.calc(probe, xk, uk)
        return (np.array(probe.xnext), float(probe.cost),
                np.array(probe.g))

    def rel(A, B):
        return np.max(np.abs(A - B)) / (1.0 + np.max(np.abs(B)))

    assert rel(Fx, _fd(lambda z: at(z, u[k])[0], x[k])) < 1e-5
    assert rel(Fu, _fd(lambda z: at(x[k], z)[0], u[k])) < 1e-5
    assert rel(Lx, _fd(lambda z: np.array([at(z, u[k])[1]]), x[k])[0]) < 1e-5
    assert rel(Lu, _fd(lambda z: np.array([at(x[k], z)[1]]), u[k])[0]) < 1e-5
    assert rel(Gx, _fd(lambda z: at(z, u[k])[2], x[k])) < 1e-5
    assert rel(Gu, _fd(lambda z: at(x[k], z)[2], u[k])) < 1e-5
    # The terminal model: the state boxes and the contact rows at x_N.
    terminal, t_data = shooting.terminalModel, shooting.terminalData
    t_probe = terminal.createData()

    def at_end(z):
        terminal.calc(t_probe, z)
        return np.concatenate([[t_probe.cost], np.array(t_probe.g)])

    J = _fd(at_end, x[-1])
    assert rel(np.array(t_data.Lx), J[0]) < 1e-5
    assert rel(np.array(t_data.Gx), J[1:]) < 1e-5


def test_crocoddyl_rows_are_the_judges_rows(circle):
    """The per-knot rows hold evaluate_block's path rows at the knot of
    the state they read (contact rows of x[k+1] at knot k+1, wrench rows
    of step k at knot k), with the same bounds."""
    pytest.importorskip("crocoddyl")
    from drake_softcto.solvers.crocoddyl_solvers import shooting_problem

    _, problem, x, u = circle
    shooting, _ = shooting_problem(problem, constraints=True,
                                   control_limits=False)
    shooting.calc(list(x), list(u))
    block = problem.evaluate_block(x, u, 0)
    lower, upper = problem.path_constraint_bounds()
    for k in (1, 5):
        model, data = shooting.runningModels[k], shooting.runningDatas[k]
        rows = model.rows
        g = np.array(data.g)
        n_box = rows.x_sel.size + rows.u_sel.size
        contact = g[n_box:n_box + rows.p_state.size]
        wrench = g[n_box + rows.p_state.size:]
        assert np.allclose(contact, block["g"][k - 1][rows.p_state])
        assert np.allclose(wrench, block["g"][k][rows.p_step])
        assert np.array_equal(np.array(model.g_lb)[n_box:], np.concatenate(
            [lower[rows.p_state], lower[rows.p_step]]))
        assert np.array_equal(np.array(model.g_ub)[n_box:], np.concatenate(
            [upper[rows.p_state], upper[rows.p_step]]))
    # Knot 0's state is fixed: no state rows there.
    assert shooting.runningModels[0].rows.x_sel.size == 0
    assert shooting.runningModels[0].rows.p_state.size == 0


def test_boxfddp_finds_a_certified_plan(circle):
    """From the held start (the motion to be found), BoxFDDP converges by
    its own test, the KKT judge certifies its plan, and its cost is the
    DDP-ADMM's to a few percent (another local minimum may differ)."""
    pytest.importorskip("crocoddyl")
    config, problem, _, _ = circle
    result = plan(config, "boxfddp", problem=problem)
    admm = plan(config, "admm", problem=problem)
    x0, u0 = problem.initial_guess()
    assert result.status == "converged", result.message
    assert result.kkt is not None and result.kkt.passed
    assert admm.kkt.passed
    assert result.cost < 0.1 * problem.calc(x0, u0)[0]
    assert abs(result.cost - admm.cost) <= 0.05 * admm.cost


@pytest.mark.parametrize("solver", ["sqp", "sqp_osqp"])
def test_sqp_finds_a_certified_plan(solver):
    """The SQP (Drake's QP solvers) from the held start: certified by the
    judge. (On the binding cases it does not converge: the benchmark's
    table says so.)"""
    config = load_config(text="task: {path: line, duration: 1.0, size: "
                              "0.02}\nsolver: {horizon: 20}\n")
    problem = make_problem(config)
    result = plan(config, solver, problem=problem)
    x0, u0 = problem.initial_guess()
    assert result.status == "converged", result.message
    assert result.kkt.passed
    assert result.cost < 0.1 * problem.calc(x0, u0)[0]


def test_peers_stop_at_their_time_cap(circle):
    """A cap reached is said, not called converged."""
    pytest.importorskip("crocoddyl")
    from drake_softcto.solvers.crocoddyl_solvers import (
        PeerOptions,
        solve_with_crocoddyl,
    )
    from drake_softcto.solvers.sqp import SQPOptions, solve_sqp

    _, problem, _, _ = circle
    x0, u0 = problem.initial_guess()
    result = solve_with_crocoddyl(problem, "boxfddp", x0, u0,
                                  PeerOptions(time_limit=0.0))
    assert result.status == "time_limit", result.message
    assert result.iterations <= 2
    result = solve_sqp(problem, x0, u0, SQPOptions(time_limit=0.0))
    assert result.status == "time_limit", result.message


def test_benchmark_judges_every_solver(tmp_path):
    """The solver benchmark's rows carry the judge's verdict, the time to
    KKT accuracy, the distance to the certified best and per-iteration
    time; the ratios and the table name the peers."""
    pytest.importorskip("crocoddyl")
    from drake_softcto.benchmarks.solvers import markdown, run

    section = run(suite="constrained", horizons=(20,), cases=[
        "max_normal_force"], solvers=("admm", "boxfddp"),
        reaching_horizons=(), time_limit=60.0, log=lambda _: None)
    rows = {r["solver"]: r for r in section["cases"]}
    assert set(rows) == {"admm", "boxfddp"}
    admm = rows["admm"]
    assert admm["kkt_passed"] and admm["own_test_passed"]
    assert 0.0 < admm["time_to_kkt_accuracy_s"] <= admm["solve_time_s"]
    assert admm["time_per_iteration_s"] > 0.0
    for r in rows.values():
        assert r["input_distance_to_best"] is not None
        assert r["trace"]["kkt_passed"][0] in (False, None)
    best = min((r for r in rows.values() if r["kkt_passed"]),
               key=lambda r: r["cost"])
    assert best["input_distance_to_best"] == 0.0
    assert best["cost_gap_to_certified_best_pct"] == 0.0
    ratio = section["ratios"][0]
    assert "boxfddp_over_admm_kkt" in ratio
    text = markdown(section)
    assert "## The KKT judge" in text and "boxfddp / ADMM" in text


def test_sqp_second_order_correction_moves_the_rows_to_the_trial(circle):
    """The corrected QP holds the step to the constraints' values at the
    trial point: at the first step ``p``, its defect rows leave
    ``-h(z + p)`` and its path rows the trial point's slack to their
    bounds (Nocedal and Wright, Sec. 18.3)."""
    from drake_softcto.solvers import sqp

    _, problem, x, u = circle
    layout = sqp._Layout(problem)
    block = problem.evaluate_block(x, u, 0)
    model = problem.calc_diff(x, u)[0]
    parts = sqp._qp(layout, x, u, block, model, 1e-8)
    z, _, why = sqp._solve_qp(layout, parts, sqp.SQPOptions())
    assert z is not None, why
    dx, du = layout.split(z)
    x_t, u_t = x + dx, u + du
    trial = problem.evaluate_values(x_t, u_t)
    _, _, A_eq, b_eq, A_in, lo_in, hi_in, _, _ = parts
    assert np.max(np.abs(A_eq @ z - b_eq)) < 1e-6  # the QP's own rows
    c = sqp._corrected(layout, parts, z, x_t, trial)
    h_t = ((trial["x_next"] - x_t[1:]) / layout.x_unit).reshape(-1)
    assert np.allclose(A_eq @ z - c[3], -h_t, atol=1e-6)
    p = layout.p_rows
    g_t = (trial["g"][:, p] / layout.p_unit[p]).reshape(-1)
    lower = np.tile(layout.p_lower[p] / layout.p_unit[p], problem.horizon)
    upper = np.tile(layout.p_upper[p] / layout.p_unit[p], problem.horizon)
    finite = np.isfinite(lower)
    assert np.allclose((A_in @ z - c[5])[finite], (g_t - lower)[finite],
                       atol=1e-9)
    finite = np.isfinite(upper)
    assert np.allclose((c[6] - A_in @ z)[finite], (upper - g_t)[finite],
                       atol=1e-9)
