"""The discrete path: a discrete-time system stepped exactly at its own ``dt``."""

from ..response import SimulationError, _Recorder


def _simulate_discrete(sys, ev, grid, x0, params, u_of, options):
    """A discrete-time system: ``x[k+1] = f(t_k, x[k], u(t_k))`` at its own period."""
    Ts = grid[1] - grid[0] if sys.dt is True else float(sys.dt)
    rec = _Recorder(sys, params, options.bound)
    x, k, t0 = x0.copy(), 0, grid[0]
    try:
        for t in grid:
            while t0 + (k + 1) * Ts <= t + 1e-9 * Ts:
                tk = t0 + k * Ts
                x = ev.evaluate(tk, x, u_of(tk))[0]
                k += 1
                rec.check(t0 + k * Ts, x)
            tk = t0 + k * Ts
            u = u_of(tk)
            rec.add(t, ev.outputs(tk, x, u), x, u)
    except SimulationError:
        raise
    except Exception as exc:
        raise rec.fail(t0 + k * Ts, exc) from exc
    return rec.response()
