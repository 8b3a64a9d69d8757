"""The vectorized interpolation against ``np.interp``."""

import numpy as np
import pytest

from drake_softcto.interpolation import RowInterpolant, linear_rows


def test_linear_rows_is_np_interp_of_every_column():
    rng = np.random.default_rng(0)
    times = np.cumsum(rng.uniform(0.01, 0.05, 12))
    values = rng.standard_normal((12, 3, 4))
    new = np.concatenate([[times[0] - 1.0, times[-1] + 1.0], times,
                          rng.uniform(times[0] - 0.1, times[-1] + 0.1, 40)])
    out = linear_rows(new, times, values)
    assert out.shape == (new.size, 3, 4)
    flat = values.reshape(12, -1)
    expected = np.stack([np.interp(new, times, flat[:, j])
                         for j in range(flat.shape[1])], axis=1)
    np.testing.assert_allclose(out.reshape(new.size, -1), expected,
                               rtol=0, atol=1e-14)
    np.testing.assert_array_equal(linear_rows(new, times[:1], values[:1]),
                                  np.repeat(values[:1], new.size, axis=0))
    with pytest.raises(ValueError, match="11 rows for 12 times"):
        linear_rows(new, times, values[:11])


def test_one_interpolant_serves_every_array_of_its_knots():
    rng = np.random.default_rng(1)
    times = np.cumsum(rng.uniform(0.01, 0.05, 9))
    new = times[0] + 0.013 + 0.02 * np.arange(9)  # shifted, past the end
    at = RowInterpolant(new, times)
    for shape in ((9, 17), (9, 2, 3), (9,)):
        values = rng.standard_normal(shape)
        flat = values.reshape(9, -1)
        expected = np.stack([np.interp(new, times, flat[:, j])
                             for j in range(flat.shape[1])], axis=1)
        np.testing.assert_allclose(at(values).reshape(9, -1), expected,
                                   rtol=0, atol=1e-14)
