"""The pad's online estimator: on synthetic samples of a known law, in
the planner's model, and in the station's loop."""

import math

import numpy as np
import pytest

from drake_softcto.contact.force_model import ContactParameters
from drake_softcto.contact.normal_models import (
    HertzModel,
    HuntCrossleyModel,
    KelvinVoigtModel,
)
from drake_softcto.control.estimation import (
    PadEstimator,
    power_law,
    scaled_contact,
)
from drake_softcto.problem.config import ConfigError, load_config

H_B = 0.10  # the belief's surface height [m]


def _contact(law=None):
    return ContactParameters(law or HertzModel(60e3, 0.04), 0.45, 10.0,
                             0.49, 0.04, 0.3)


def _estimator(mode="stiffness_height", contact=None, **kw):
    options = dict(period=0.02, time_constant=1.0, force_noise=0.05,
                   prior_stiffness=0.3, prior_height=0.003, min_force=0.5)
    options.update(kw)
    return PadEstimator(contact or _contact(), H_B, mode, **options)


def _world_force(est, s, dh, z):
    """The force of the law ``s K d^n`` with the surface ``dh`` higher."""
    d = H_B + dh - z
    return s * est.K * d**est.n if d > 0 else 0.0


@pytest.mark.parametrize("law", [HertzModel(60e3, 0.04),
                                 KelvinVoigtModel(2000.0, 5.0),
                                 HuntCrossleyModel(1.2e6, 2.06, 0.0)])
def test_scaled_law_scales_the_force_at_every_depth(law):
    contact = _contact(law)
    K, n = power_law(contact)
    scaled = scaled_contact(contact, 0.7)
    for d in (1e-3, 3e-3):
        assert law.force(d) == pytest.approx(K * d**n, rel=1e-12)
        assert scaled.normal_model.force(d) == pytest.approx(
            0.7 * law.force(d), rel=1e-12)
    # Everything but the stiffness is kept (the dampers too).
    assert scaled.friction_coefficient == contact.friction_coefficient


def test_a_varying_force_identifies_stiffness_and_height():
    est = _estimator()
    s, dh = 0.7, 0.0015
    for k in range(100):  # 2 s of a depth oscillating by +-0.6 mm
        z = H_B + dh - 3e-3 - 0.6e-3 * math.sin(2 * math.pi * k / 50)
        assert est.update(z, _world_force(est, s, dh, z))
    e = est.estimate()
    assert e.stiffness_ratio == pytest.approx(s, rel=0.01)
    assert e.surface_offset_m == pytest.approx(dh, abs=2e-5)
    assert e.stiffness_ratio_std < 0.05 and e.surface_offset_std_m < 1e-4
    assert e.samples == 100


def test_a_constant_force_identifies_the_depth_at_that_force_only():
    """One point of the law: the estimate predicts the force there, and
    its stiffness stays uncertain (near the prior's 0.3)."""
    est = _estimator()
    s, dh, z = 0.7, 0.0015, H_B + 0.0015 - 3e-3
    F = _world_force(est, s, dh, z)
    for _ in range(100):
        est.update(z, F)
    e = est.estimate()
    predicted = e.stiffness_ratio * est.K * (H_B + e.surface_offset_m
                                             - z) ** est.n
    assert predicted == pytest.approx(F, rel=0.01)
    assert e.stiffness_ratio_std > 0.2


def test_stiffness_mode_keeps_the_surface_and_fits_the_stiffness():
    est = _estimator("stiffness")
    for k in range(60):
        z = H_B - 3e-3 - 0.3e-3 * math.sin(k / 5)
        est.update(z, _world_force(est, 1.3, 0.0, z))
    e = est.estimate()
    assert e.surface_offset_m == 0.0 and e.surface_offset_std_m == 0.0
    assert e.stiffness_ratio == pytest.approx(1.3, rel=1e-3)


def test_samples_out_of_contact_or_too_fast_are_not_used():
    est = _estimator()
    assert not est.update(H_B + 1e-3, 0.0)  # off the pad
    assert not est.update(H_B - 3e-3, 0.2)  # below min_force
    assert not est.update(H_B - 3e-3, 5.0, depth_rate=0.02)  # falling in
    assert not est.update(float("nan"), 5.0)
    assert est.samples == 0 and est.estimate().stiffness_ratio == 1.0


def test_the_estimate_follows_a_change_and_forgets_the_old_pad():
    est = _estimator(time_constant=0.5)
    for s in (1.0, 0.6):
        for k in range(150):
            z = H_B - 3e-3 - 0.6e-3 * math.sin(2 * math.pi * k / 50)
            est.update(z, _world_force(est, s, 0.0, z))
        assert est.estimate().stiffness_ratio == pytest.approx(s, rel=0.02)


def test_without_excitation_the_covariance_returns_to_the_prior():
    """No windup: forgetting a constant-force record leaves the
    unexcited direction at the prior's spread, not beyond."""
    est = _estimator(time_constant=0.2)
    z = H_B - 3e-3
    for _ in range(500):
        est.update(z, _world_force(est, 1.0, 0.0, z))
    P = est.P
    assert np.all(np.linalg.eigvalsh(P) <= np.diag(est.P0).max() * 1.0001)


def test_config_reads_estimate_off_unquoted_and_names_bad_values():
    assert load_config(text="mpc: {estimate: off}").mpc.estimate == "off"
    with pytest.raises(ConfigError, match="mpc.estimate must be one of off"):
        load_config(text="mpc: {estimate: height}")
    with pytest.raises(ConfigError, match="mpc.estimate_time_constant"):
        load_config(text="mpc: {estimate_time_constant: 0}")


def test_planner_belief_scales_the_law_and_moves_the_reference():
    """A window with the belief (0.7, +1.5 mm) steps as a problem built
    with the modulus times 0.7 and tracks the tip height of that law on
    a surface 1.5 mm higher."""
    from drake_softcto.welded.problem import WeldedSoftContactProblem

    config = load_config(text="task: {path: line, duration: 1.0}\n")
    full = WeldedSoftContactProblem(config)
    w = full.window(5)
    x0 = full.x0.copy()
    w.retarget(x0, 0.2)
    z0 = w.cost.ref.p_WE[:, 2].copy()
    w.set_pad_belief(0.7, 0.0015)
    w.retarget(x0, 0.2)
    h = config.pad.surface_height
    np.testing.assert_allclose(w.cost.ref.p_WE[:, 2],
                               h + 0.0015 - (h - z0) * 0.7 ** (-1 / 1.5),
                               rtol=0, atol=1e-12)
    E = config.material.youngs_modulus
    soft = WeldedSoftContactProblem(load_config(text=(
        "task: {path: line, duration: 1.0}\n"
        f"material: {{youngs_modulus: {0.7 * E!r}}}\n"))).window(5)
    u = w.dynamics.quasi_static_input(x0)
    np.testing.assert_allclose(w.dynamics.step(x0, u, 0),
                               soft.dynamics.step(x0, u, 0), rtol=1e-12,
                               atol=1e-12)
    w.set_pad_belief(1.0, 0.0)
    w.retarget(x0, 0.2)
    np.testing.assert_array_equal(w.cost.ref.p_WE[:, 2], z0)


def test_the_loop_finds_a_surface_two_millimetres_lower():
    """In the station, the pad 2 mm below the belief (the circle, 2 s):
    with the estimate the plan moves to the surface found (within 1 mm:
    the default Hertz law, d^1.5, fitted to the station's hydroelastic
    d^2 is a local fit) and the force stays tracked. Without it the MPC
    now copes too (0.064 N against 0.083 N with it, 2026-12-24: since
    the cost prices the arm's self-motion; before, 0.74 N without and
    0.10-0.21 N with, so this test asked the estimate to halve it)."""
    from drake_softcto.control.evaluation import run_mpc, world_config

    rmse = {}
    for mode in ("off", "stiffness_height"):
        config = load_config(text=(
            "task: {path: circle, duration: 2.0}\n"
            f"mpc: {{estimate: {mode}}}\n"))
        world = world_config(config, "pad: {surface_height: 0.098}\n")
        rollout, controller = run_mpc(config, world)
        m = rollout.during_plan()
        rmse[mode] = float(np.sqrt(np.mean((rollout.F_W[m, 2] - 5.0) ** 2)))
        if mode != "off":
            e = controller.estimates[-1][1]
            assert e.surface_offset_m == pytest.approx(-0.002, abs=1e-3)
            assert e.samples > 20
        else:
            assert controller.estimator is None
    assert rmse["stiffness_height"] < 0.2
    assert rmse["off"] < 0.2


def test_a_probe_adds_whole_periods_of_a_sine_to_the_profile():
    """``ForceProfile`` with a probe: the sine during whole periods of
    the probe's duration, its rate the sine's derivative (central
    differences), nothing after, and the force bounds still applied."""
    from drake_softcto.problem.references import ForceProfile

    probe = ForceProfile("constant", 5.0, probe_amplitude=0.5,
                         probe_period=0.4, probe_duration=1.0)
    t = np.linspace(0.0, 2.0, 2001)
    F, rate = probe(t, 2.0)
    on = t < 0.8 - 1e-12  # two whole periods of 0.4 s in 1.0 s
    np.testing.assert_allclose(
        F[on], 5.0 + 0.5 * np.sin(2 * math.pi * t[on] / 0.4), atol=1e-12)
    np.testing.assert_array_equal(F[~on], 5.0)
    np.testing.assert_array_equal(rate[~on], 0.0)
    h = 1e-6
    inside = t[(t > 0.01) & (t < 0.79)]
    fd = (probe(inside + h, 2.0)[0] - probe(inside - h, 2.0)[0]) / (2 * h)
    np.testing.assert_allclose(probe(inside, 2.0)[1], fd, rtol=0,
                               atol=1e-5)
    capped = ForceProfile("constant", 5.0, upper=5.2, probe_amplitude=0.5,
                          probe_period=0.4, probe_duration=1.0)
    assert capped(t, 2.0)[0].max() == 5.2
    assert np.ptp(ForceProfile("constant", 5.0)(t, 2.0)[0]) == 0.0


def test_the_probe_is_the_mpc_s_only_and_its_keys_are_checked():
    """The MPC's reference has the probe, the offline problem's not; bad
    probe keys name the key and the valid range."""
    from drake_softcto.control.mpc import RecedingHorizonPlanner
    from drake_softcto.welded.problem import WeldedSoftContactProblem

    text = ("task: {path: line, duration: 1.0}\n"
            "model: {kind: welded}\n"
            "mpc: {probe_amplitude: 0.5, probe_period: 0.25}\n")
    config = load_config(text=text)
    offline = WeldedSoftContactProblem(config).reference
    planner = RecedingHorizonPlanner(config).full.reference
    t = offline.times
    expected = np.where(t < 1.0 - 1e-9,
                        0.5 * np.sin(2 * math.pi * t / 0.25), 0.0)
    np.testing.assert_allclose(
        planner.normal_force - offline.normal_force, expected, atol=1e-9)
    assert np.ptp(offline.normal_force) == 0.0
    for bad, key in (("probe_amplitude: -1", "mpc.probe_amplitude"),
                     ("probe_amplitude: 5.0", "mpc.probe_amplitude"),
                     ("{probe_amplitude: 0.5, probe_duration: 0.2}",
                      "mpc.probe_duration"),
                     ("probe_period: 0", "mpc.probe_period")):
        body = bad if bad.startswith("{") else "{" + bad + "}"
        with pytest.raises(ConfigError, match=key):
            load_config(text=f"mpc: {body}\n")


def test_world_law_fit_recovers_the_law_with_the_surface_known():
    """``mpc.json``'s ``world_law``: the belief's law fitted to the
    samples with the world's surface known gives the world's stiffness
    ratio, over the samples the estimator used (the fast and the
    out-of-contact ones left out), up to a time if asked."""
    from types import SimpleNamespace

    from drake_softcto.control.estimation import PadEstimate
    from drake_softcto.control.evaluation import world_law_fit

    est = _estimator(max_rate=0.005)
    s, dh = 0.634, 0.0015
    rows = []
    for i, z in enumerate(H_B + dh - np.linspace(2e-3, 3.5e-3, 40)):
        rate = 0.02 if i % 7 == 3 else 0.001  # too fast: not used
        F = _world_force(est, s, dh, z)
        if i % 7 == 3:
            F *= 1.5  # a dynamic sample, off the law
        rows.append((0.02 * i, PadEstimate(), z, F, rate, 1.0))
    rows.append((0.8, PadEstimate(), H_B + 0.01, 0.0, 0.0, 1.0))  # off
    controller = SimpleNamespace(estimator=est, estimates=rows)
    fit = world_law_fit(controller, dh)
    assert fit["stiffness_ratio"] == pytest.approx(s, rel=1e-9)
    assert fit["samples"] == 40 - 6
    assert fit["rms_residual_m"] < 1e-12
    # Measured from the belief's surface instead, the ratio is not s.
    assert abs(world_law_fit(controller, 0.0)["stiffness_ratio"] - s) > 0.1
    assert world_law_fit(controller, dh, until=0.1)["samples"] == 5
