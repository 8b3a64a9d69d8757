"""A check both models' transcription tests share."""

import numpy as np
from pydrake.autodiffutils import (
    ExtractGradient,
    ExtractValue,
    InitializeAutoDiff,
)


def check_window(problem, window, z: np.ndarray, h: float = 1e-6
                 ) -> np.ndarray:
    """One transcription window at ``z``: AutoDiff values equal the float
    ones, the cost gradient and the constraint Jacobian match central
    differences (relative 1e-6), and every nonzero lies in the declared
    sparsity. Returns the declared mask."""
    g = window.constraints(InitializeAutoDiff(z).reshape(-1))
    J, g0 = ExtractGradient(g), ExtractValue(g).reshape(-1)
    np.testing.assert_allclose(g0, window.constraints(z), rtol=0,
                               atol=1e-14)
    grad = ExtractGradient(np.array([window.cost(
        InitializeAutoDiff(z).reshape(-1))]))[0]
    J_fd, grad_fd = np.zeros_like(J), np.zeros(z.size)
    for i in range(z.size):
        e = np.zeros(z.size)
        e[i] = h
        J_fd[:, i] = (window.constraints(z + e)
                      - window.constraints(z - e)) / (2 * h)
        grad_fd[i] = (window.cost(z + e) - window.cost(z - e)) / (2 * h)
    assert np.linalg.norm(J - J_fd) / np.linalg.norm(J_fd) < 1e-6
    assert np.linalg.norm(grad - grad_fd) / np.linalg.norm(grad_fd) < 1e-6
    declared = np.zeros(J.shape, dtype=bool)
    rows, cols = zip(*window.sparsity(*problem.jacobian_structure()),
                     strict=True)
    declared[list(rows), list(cols)] = True
    assert np.all(J[~declared] == 0.0)
    return declared
