"""Planning on a curved surface (``surface.kind: sphere | cylinder``):
config, reference, plans judged by the KKT test, the station's body."""

import numpy as np
import pytest

from drake_softcto.cli.main import main
from drake_softcto.planning import make_problem, plan
from drake_softcto.problem.config import (
    contact_parameters,
    hertz_radius,
    load_config,
    pad_parameters,
    surface_of,
)
from drake_softcto.robot.models import pad_sdf

SURFACES = {
    "sphere": "surface: {kind: sphere, radius: 0.3}\n",
    "cylinder": "surface: {kind: cylinder, radius: 0.12}\n",
}


def _config(kind, path="line", size=0.05):
    return load_config(text=SURFACES[kind] + f"task: {{path: {path}, "
                       f"duration: 1.5, size: {size}}}\n"
                       "solver: {dt: 0.01}\n")


@pytest.mark.parametrize("text, phrases", [
    ("surface: {kind: cone}", ("surface.kind", "plane, sphere, cylinder")),
    ("surface: {kind: sphere, radius: 0.001}", ("surface.radius",
                                                "[0.02, 10]")),
    ("surface: {kind: cylinder, axis: [0, 0, 1]}", ("surface.axis",
                                                    "not along z")),
    ("surface: {kind: sphere, center: [1, 2]}", ("surface.center",
                                                 "3 numbers")),
    ("surface: {kind: sphere}\nmodel: {kind: paper}", (
        "surface.kind: sphere needs model.kind: welded",)),
    ("surface: {kind: sphere, radius: 0.03}\ntask: {path: line}", (
        "task.size = 0.12 m", "tilts the sphere's normal", "<= 0.104 m")),
    ("surface: {kind: cylinder, radius: 0.04}\ntask: {path: circle}", (
        "task.size = 0.05 m", "tilts the cylinder's normal")),
])
def test_bad_surface_keys_are_one_line(tmp_path, capsys, text, phrases):
    config = tmp_path / "c.yaml"
    config.write_text(text + "\n")
    out = tmp_path / "p"
    assert main(["plan", "--config", str(config), "--out", str(out),
                 "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    for phrase in phrases:
        assert phrase in err, err
    assert not out.exists()


def test_the_surface_sets_the_contact_and_the_station():
    """The Hertz law's radius is the relative one; the default centre puts
    the top where the pad's is; the station's body is a compliant sphere
    or cylinder along the axis, its modulus scaled to the slab's
    pressure gradient."""
    plane = load_config()
    assert hertz_radius(plane) == plane.tool.radius
    assert pad_parameters(plane).surface is None
    sphere = load_config(text=SURFACES["sphere"])
    assert np.allclose(surface_of(sphere).top, [0.55, 0.0, 0.10])
    assert contact_parameters(sphere).normal_model.radius == pytest.approx(
        0.04 * 0.3 / 0.34)
    sdf = pad_sdf(pad_parameters(sphere))
    assert "<sphere><radius>0.3</radius></sphere>" in sdf
    assert "<drake:hydroelastic_modulus>2e+06<" in sdf  # 2e5 x 0.3 / 0.03
    cylinder = load_config(text=SURFACES["cylinder"])
    sdf = pad_sdf(pad_parameters(cylinder))
    assert "<cylinder><radius>0.12</radius><length>0.3</length>" in sdf
    # z onto the axis x: a quarter turn about y.
    assert "0.55 0 -0.02 0 1.57079633 0" in sdf


def test_reference_on_the_cylinder():
    """The path on the surface, the tip ``d(F_d)`` deep along the normal,
    its analytic velocity against differences of the positions, the
    local frames with the normal as third column, the force reference's
    normal component ``F_d``, and the line across the axis as a geodesic
    (geodesic curvature 0)."""
    problem = make_problem(_config("cylinder"))
    ref, surface = problem.reference, problem.surface
    phi, N, _ = surface.frame(ref.p_surface)
    assert np.max(np.abs(phi)) < 1e-12
    assert np.allclose(N, ref.normal)
    depth = -surface.frame(ref.p_WE)[0]
    d = problem.contact.normal_model.depth_from_force(ref.normal_force[0])
    assert np.allclose(depth, d, rtol=1e-9)
    dt = ref.times[1] - ref.times[0]
    v_fd = (ref.p_WE[2:] - ref.p_WE[:-2]) / (2 * dt)
    assert np.max(np.abs(v_fd - ref.v_WE[1:-1])) < 5e-4 * np.max(
        np.abs(ref.v_WE))
    assert np.allclose(ref.R_WS[:, :, 2], ref.normal)
    assert np.allclose(np.sum(ref.force * ref.normal, axis=1),
                       ref.normal_force)
    assert np.max(np.abs(ref.kappa)) < 1e-9
    tilt = np.degrees(np.arccos(ref.normal[:, 2]))
    assert tilt.max() > 10.0  # the line does cross the axis


@pytest.mark.parametrize("kind, path", [("sphere", "circle"),
                                        ("cylinder", "line")])
def test_plans_on_curved_surfaces_are_kkt_points_on_the_surface(kind, path):
    """The plan converges by the KKT judge, stays on the path along the
    surface within 1 mm with the tool's axis within 1 degree of the
    normal, and its force-implied depth is the geometric one (the depth
    loss of the curved step; without it a sphere's circle drifts by
    millimetres)."""
    config = _config(kind, path, 0.03)
    result = plan(config)
    assert result.status == "converged", result.message
    assert result.kkt.passed
    surface = result.summary()["surface"]
    assert surface["path_max_error_on_surface_m"] < 1e-3
    assert surface["tool_axis_max_angle_deg"] < 1.0
    assert surface["max_depth_error_m"] < 1e-4
    assert result.metrics["normal_force_rmse_N"] < 0.05


def test_executed_on_the_compliant_cylinder():
    """The plan of a short line across the cylinder's axis, executed in
    the station's compliant-hydroelastic cylinder: the wrench
    feedforward beats position control alone more than 3x, and the
    planner's normal force is within 10 % of F_d of the simulated one
    (the components along the path's normal)."""
    from drake_softcto.simulation.validation import validate

    config = _config("cylinder", "line", 0.05)
    result = plan(config)
    ref = result.reference
    trajectory = {"times": result.times, "states": result.x_trj,
                  "inputs": result.u_trj, "reference_force": ref.force,
                  "reference_tip_position": ref.p_WE,
                  "reference_normal": ref.normal}
    summary = validate(config, trajectory, "line", sweep=False).summary
    wrench = summary["modes"]["position_wrench"]
    assert summary["normal_force_rmse_ratio"] > 3.0
    assert (wrench["prediction_rmse_N"]["normal"]
            < 0.1 * summary["desired_normal_force_N"])
    assert wrench["path_rmse_m"] < 2e-3


def test_validation_reads_the_plane_as_before():
    """Plans without ``reference_normal`` (the plane's) are measured along
    ``z`` exactly as before."""
    from drake_softcto.results import along, reference_normals

    N = reference_normals({"times": np.array([0.0, 1.0])},
                          np.linspace(0.0, 1.0, 5))
    F = np.random.default_rng(0).normal(size=(5, 3))
    assert np.array_equal(along(F, N), F[:, 2])


def test_mpc_window_on_the_cylinder():
    """A receding-horizon window carries the path's normals, frames and
    frame rates at its own knots, and a pad belief ``(s, dh)`` moves its
    tip targets along the normal: to ``p_S + (dh N_z - s^(-1/n) d) N``."""
    problem = make_problem(_config("cylinder"))
    window = problem.window(10)
    t0 = 0.4
    window.retarget(problem.x0, t0)
    ref = problem.reference
    times = t0 + window.dt * np.arange(11)
    N = np.stack([np.interp(times, ref.times, ref.normal[:, j])
                  for j in range(3)], axis=1)
    N /= np.linalg.norm(N, axis=1)[:, None]
    assert np.allclose(window.sets.normal, N)
    assert np.allclose(window.cost.ref.R_WS[:, :, 2], N)
    assert window.cost.ref.w_WS.shape == (11, 3)
    p_before = window.cost.ref.p_WE.copy()
    window.set_pad_belief(2.0, -0.002)
    window.retarget(problem.x0, t0)
    p_S = np.stack([np.interp(times, ref.times, ref.p_surface[:, j])
                    for j in range(3)], axis=1)
    depth = np.sum((p_S - p_before) * N, axis=1)
    scale = 2.0 ** (-1.0 / 1.5)  # Hertz: n = 3/2
    expected = p_S + (-0.002 * N[:, 2] - scale * depth)[:, None] * N
    assert np.allclose(window.cost.ref.p_WE, expected, atol=1e-12)
    assert np.allclose(window.normal_at(problem.x0[:7]),
                       problem.surface.normal(
                           problem.dynamics.kinematics(
                               problem.x0[None]).p_WE)[0])


def test_sliding_experiment_follows_the_surface():
    """Identification on a curved pad: one sliding pass along the sphere
    (carried onto it, the tool along the normal) measures the normal
    force along the normal within 10 % of the commanded 4 N (the plane's
    pass: 4.33 N, its position feedback adds to the feedforward), a
    friction ratio near the station's mu = 0.45 and a positive depth."""
    from drake_softcto.simulation.experiments import (
        SlidingProtocol,
        sliding_experiment,
    )

    config = load_config(text=SURFACES["sphere"])
    data = sliding_experiment(config, SlidingProtocol(speeds=(0.02,),
                                                      normal_forces=(4.0,)))
    assert data["speed"].size > 10
    assert np.allclose(data["speed"], 0.02, rtol=0.1)
    assert np.allclose(data["normal_force"], 4.0, rtol=0.1)
    assert np.allclose(data["friction_force"] / data["normal_force"], 0.45,
                       atol=0.03)
    assert np.all(data["depth"] > 0.0)


def test_export_carries_the_normal(tmp_path):
    """``softcto export`` of a curved plan: the path's normal as the last
    three CSV columns (the plane's export is unchanged)."""
    from drake_softcto.export import column_names, sample_plan, write_export

    problem = make_problem(_config("sphere", "line", 0.03))
    ref = problem.reference
    n1 = ref.times.size
    plan = {"times": ref.times, "states": ref.x,
            "inputs": np.zeros((n1 - 1, 13)), "reference_normal": ref.normal}
    samples = sample_plan(plan, rate=200.0)
    path = write_export(samples, tmp_path / "plan.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header == column_names(normal=True)
    assert header[-3:] == ["n_x", "n_y", "n_z"]
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    assert np.allclose(table[0, -3:], ref.normal[0])
    assert column_names() == column_names(normal=True)[:-3]


def test_wrench_rows_are_in_the_local_frame():
    """On a curved surface the wrench box reads the flange wrench in the
    path's local frame: the path rows are ``R_WS' W`` per knot, in every
    evaluation (``calc``, the transcription's block, the per-knot
    terms), and their input Jacobian matches differences."""
    problem = make_problem(_config("cylinder", "line", 0.05))
    x, u = problem.initial_guess("ik")
    u = u + np.random.default_rng(1).normal(0.0, 0.3, u.shape)
    _, c = problem.calc(x, u)
    kin, W = problem.dynamics.kinematics_and_wrench(x, u)
    R = problem.reference.R_WS[:-1]
    local = np.concatenate([np.einsum("kji,kj->ki", R, W[:, :3]),
                            np.einsum("kji,kj->ki", R, W[:, 3:])], axis=1)
    from drake_softcto.welded.problem import PATH_SCALE

    assert np.allclose(c[:-1, 2:] * PATH_SCALE[2:], local)
    assert not np.allclose(local, W, atol=1e-3)  # the frames do turn
    block = problem.evaluate_block(x, u, 0)
    assert np.allclose(block["g"][:, 2:], local)
    k = 7
    terms = problem.knot_terms(x[k], u[k], k)
    assert np.allclose(terms["g"][2:], local[k])
    _, _, (c_x, c_u) = problem.calc_diff(x, u)
    h = 1e-6
    for j in range(7):
        up, um = u.copy(), u.copy()
        up[k, j] += h
        um[k, j] -= h
        fd = (problem.calc(x, up)[1][k] - problem.calc(x, um)[1][k]) / (2 * h)
        assert np.allclose(fd[2:], c_u[k, 2:, j], atol=1e-6)


def test_waypoints_on_the_sphere(tmp_path):
    """A waypoint file on a curved surface: each row is carried onto it
    and checked for reach with the tool along the normal; the path
    passes through the rows on the surface and the plan converges."""
    csv = tmp_path / "square.csv"
    csv.write_text("x,y\n-0.02,-0.02\n0.02,-0.02\n0.02,0.02\n-0.02,0.02\n")
    config = load_config(text=SURFACES["sphere"] + "task: {path: waypoints, "
                         f"waypoints_file: {csv}}}\nsolver: {{horizon: 60}}\n")
    result = plan(config)
    assert result.status == "converged", result.message
    assert result.kkt.passed
    surface = surface_of(config)
    rows = np.array([[-0.02, -0.02], [0.02, -0.02], [0.02, 0.02],
                     [-0.02, 0.02]])
    zero = np.zeros_like(rows)
    on, _, _, _ = surface.embed(rows, zero, zero)
    p_S = result.reference.p_surface
    assert max(np.min(np.linalg.norm(p_S - p, axis=1)) for p in on) < 2e-3
    assert result.summary()["surface"]["tool_axis_max_angle_deg"] < 1.0
