"""Allocation-free 3-vector helpers for the numba kernels (vectors are tuples)."""

from ..compiled import jit

__all__ = ["jit", "row", "add", "sub", "scale", "dot", "cross", "rot", "rot_t", "axis_z"]


@jit
def row(arr, i):
    return (arr[i, 0], arr[i, 1], arr[i, 2])


@jit
def add(u, v):
    return (u[0] + v[0], u[1] + v[1], u[2] + v[2])


@jit
def sub(u, v):
    return (u[0] - v[0], u[1] - v[1], u[2] - v[2])


@jit
def scale(s, u):
    return (s * u[0], s * u[1], s * u[2])


@jit
def dot(u, v):
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


@jit
def cross(u, v):
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


@jit
def rot(R, i, v):
    """``R[i] @ v``."""
    return (
        R[i, 0, 0] * v[0] + R[i, 0, 1] * v[1] + R[i, 0, 2] * v[2],
        R[i, 1, 0] * v[0] + R[i, 1, 1] * v[1] + R[i, 1, 2] * v[2],
        R[i, 2, 0] * v[0] + R[i, 2, 1] * v[1] + R[i, 2, 2] * v[2],
    )


@jit
def rot_t(R, i, v):
    """``R[i].T @ v``."""
    return (
        R[i, 0, 0] * v[0] + R[i, 1, 0] * v[1] + R[i, 2, 0] * v[2],
        R[i, 0, 1] * v[0] + R[i, 1, 1] * v[1] + R[i, 2, 1] * v[2],
        R[i, 0, 2] * v[0] + R[i, 1, 2] * v[1] + R[i, 2, 2] * v[2],
    )


@jit
def axis_z(R, i):
    """Joint axis ``z_i``: the third column of ``R[i]``."""
    return (R[i, 0, 2], R[i, 1, 2], R[i, 2, 2])
