"""Small dense linear algebra for the hot loops (numba, no LAPACK call overhead)."""

import numpy as np

from .vec3 import jit

__all__ = ["spd_solve"]


@jit
def spd_solve(M, b):
    """Solve ``M x = b`` for a symmetric positive definite ``M`` by Cholesky.

    Raises
    ------
    ValueError
        If ``M`` is not positive definite.

    Examples
    --------
    >>> import numpy as np
    >>> spd_solve(np.array([[4.0, 2.0], [2.0, 3.0]]), np.array([2.0, 1.0]))
    array([0.5, 0. ])
    """
    n = M.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        acc = M[j, j]
        for k in range(j):
            acc -= L[j, k] * L[j, k]
        if not acc > 0.0:
            raise ValueError("matrix is not positive definite")
        L[j, j] = np.sqrt(acc)
        for i in range(j + 1, n):
            acc = M[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / L[j, j]
    y = np.empty(n)
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= L[i, k] * y[k]
        y[i] = acc / L[i, i]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]
    return x
