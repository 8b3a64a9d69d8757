"""Identification: robust fits on synthetic data with known parameters."""

import numpy as np
import pytest

from drake_softcto.contact.hertz import (
    friction_factor,
    indentation_depth,
    normal_force_from_depth,
    reduced_modulus,
)
from drake_softcto.identification.data import IndentationData, SlidingData
from drake_softcto.identification.fits import (
    fit_friction,
    fit_indentation,
    select_normal_model,
)

R, NU, E = 0.04, 0.49, 80.0e3
E_STAR = float(reduced_modulus(E, NU))
MU, K_D = 0.4512, 13.1315


def _outliers(rng, y, fraction=0.1):
    """One-sided gross outliers: +30..80 % on a random tenth."""
    y = y.copy()
    idx = rng.choice(y.size, int(fraction * y.size), replace=False)
    y[idx] *= 1.0 + rng.uniform(0.3, 0.8, idx.size)
    return y


def _indentation(seed, n=300):
    rng = np.random.default_rng(seed)
    d = np.sort(rng.uniform(2e-4, 6e-3, n))  # a loading branch
    F = normal_force_from_depth(d, E_STAR, R)
    F = F * (1.0 + 0.01 * rng.standard_normal(n))
    return IndentationData(d, _outliers(rng, F))


def _sliding(seed, n=300):
    """Speeds and forces drawn independently over 0.005-0.1 m/s and
    1-8 N: k_d v (up to 1.3 N) is then not collinear with mu F_z, which
    is what makes the weakly identified k_d identifiable."""
    rng = np.random.default_rng(seed)
    v = rng.uniform(0.005, 0.1, n)
    F_z = rng.uniform(1.0, 8.0, n)
    d = indentation_depth(F_z, E_STAR, R)
    f = MU * F_z * friction_factor(d, R, NU) + K_D * v
    f = f * (1.0 + 0.01 * rng.standard_normal(n))
    return SlidingData(v, F_z, _outliers(rng, f), d)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_robust_indentation_fit_recovers_E_and_plain_is_biased(seed):
    data = _indentation(seed)
    robust = fit_indentation(data, R, NU, "cauchy")["hertz"]
    plain = fit_indentation(data, R, NU, "linear")["hertz"]
    e_robust = abs(robust.extra["youngs_modulus_Pa"] / E - 1.0)
    e_plain = abs(plain.extra["youngs_modulus_Pa"] / E - 1.0)
    assert e_robust < 0.02, e_robust
    assert e_plain > 0.02 and e_plain > 3.0 * e_robust, (e_plain, e_robust)
    std = robust.extra["youngs_modulus_Pa_std"]
    assert 0.0 < std < 0.02 * E


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_robust_friction_fit_recovers_mu_and_kd(seed):
    data = _sliding(seed)
    robust = fit_friction(data, R, NU, E_STAR, "cauchy")
    plain = fit_friction(data, R, NU, E_STAR, "linear")
    for name, true in (("friction_coefficient", MU),
                       ("damping_Ns_per_m", K_D)):
        e_robust = abs(robust.params[name] / true - 1.0)
        e_plain = abs(plain.params[name] / true - 1.0)
        assert e_robust < 0.02, (name, e_robust)
        assert e_plain > 2.0 * e_robust, (name, e_plain, e_robust)
    assert plain.params["friction_coefficient"] > MU  # outliers: biased up
    assert robust.std["damping_Ns_per_m"] > 0.0
    assert robust.r_squared > 0.7  # over all samples, outliers included


def test_friction_fit_computes_depth_from_eq_1_when_absent():
    data = _sliding(7)
    no_depth = SlidingData(data.speed, data.normal_force,
                           data.friction_force)
    a = fit_friction(data, R, NU, E_STAR).params
    b = fit_friction(no_depth, R, NU, E_STAR).params
    assert a == pytest.approx(b, rel=1e-6)


def test_model_selection_prefers_the_law_that_made_the_data():
    rng = np.random.default_rng(5)
    d = np.sort(rng.uniform(5e-4, 6e-3, 300))
    quadratic = 1.2e6 * d**2 * (1 + 0.01 * rng.standard_normal(d.size))
    fits = fit_indentation(IndentationData(d, quadratic), R, NU, "linear")
    assert select_normal_model(fits) == "power_law"
    assert fits["power_law"].params["normal_exponent"] == pytest.approx(
        2.0, abs=0.02)
    assert fits["power_law"].r_squared > fits["hertz"].r_squared
    hertz = normal_force_from_depth(d, E_STAR, R) * (
        1 + 0.01 * rng.standard_normal(d.size))
    fits = fit_indentation(IndentationData(d, hertz), R, NU, "linear")
    assert select_normal_model(fits) == "hertz"
    assert fits["power_law"].params["normal_exponent"] == pytest.approx(
        1.5, abs=0.02)


def test_cyclic_data_is_fitted_on_its_loading_branch():
    """Unloading with hysteresis (a lower force) would bias E down."""
    d_up = np.linspace(1e-4, 5e-3, 100)
    d = np.concatenate([d_up, d_up[::-1]])
    F = normal_force_from_depth(d, E_STAR, R)
    F[100:] *= 0.6
    fit = fit_indentation(IndentationData(d, F), R, NU, "linear")["hertz"]
    assert fit.params["reduced_modulus_Pa"] == pytest.approx(E_STAR,
                                                             rel=1e-3)


def test_hunt_crossley_damping_is_fitted_from_a_time_column():
    t = np.linspace(0.0, 4.0, 400)
    d = 3e-3 * (1 - np.cos(np.pi * t)) / 2 + 1e-4
    rate = np.gradient(d, t)
    F = d**1.8 * (9e5 + 4e4 * rate)
    fits = fit_indentation(IndentationData(d, F, t), R, NU, "linear")
    p = fits["hunt_crossley"].params
    assert p["normal_exponent"] == pytest.approx(1.8, rel=1e-3)
    assert p["normal_damping"] == pytest.approx(4e4, rel=1e-2)
