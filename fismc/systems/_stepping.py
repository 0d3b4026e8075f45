"""One fixed step of RK4 or explicit Euler, shared by `simulate`, FMUs and the master."""

import math

__all__ = ["rk4_step", "euler_step", "advance"]


def rk4_step(f, t, x, h, k1=None):
    """Classical RK4 step of ``dx/dt = f(t, x)``; ``k1 = f(t, x)`` if already known."""
    k1 = f(t, x) if k1 is None else k1
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2)
    k4 = f(t + h, x + h * k3)
    return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def euler_step(f, t, x, h, k1=None):
    """Explicit Euler step of ``dx/dt = f(t, x)``."""
    return x + h * (f(t, x) if k1 is None else k1)


def advance(evaluator, t, x, u, h, step, method="rk4"):
    """Integrate a system over ``[t, t + h]`` with its input ``u`` held (zero-order hold).

    The interval is cut into ``ceil(h / step)`` equal substeps.
    """
    n = max(1, math.ceil(h / step - 1e-9))
    sub = h / n
    one = rk4_step if method == "rk4" else euler_step

    def f(s, y):
        return evaluator.evaluate(s, y, u)[0]

    for k in range(n):
        x = one(f, t + k * sub, x, sub)
    return x
