"""``M^-1 b`` for the symmetric positive definite ``M`` of eq. (1), as CasADi expressions."""

import casadi as cs

__all__ = ["spd_solve"]


def spd_solve(A, b):
    """``A^-1 b`` by Cholesky ``A = L L^T`` and two triangular solves (A symmetric > 0).

    Written out entry by entry, so the generated C is the same few hundred
    operations in every function that solves with ``M``.
    """
    n = A.shape[0]
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        acc = A[j, j]
        for k in range(j):
            acc = acc - L[j][k] * L[j][k]
        L[j][j] = cs.sqrt(acc)
        for i in range(j + 1, n):
            acc = A[i, j]
            for k in range(j):
                acc = acc - L[i][k] * L[j][k]
            L[i][j] = acc / L[j][j]
    y = [None] * n
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc = acc - L[i][k] * y[k]
        y[i] = acc / L[i][i]
    x = [None] * n
    for i in range(n - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, n):
            acc = acc - L[k][i] * x[k]
        x[i] = acc / L[i][i]
    return cs.vertcat(*x)
