"""The solver's options of a run (`SolverOptions`): the method, its step, the output
period, the divergence bound, ``solve_ivp``'s settings, and whether to fuse the loop."""

from dataclasses import dataclass

__all__ = ["SolverOptions", "METHODS"]

METHODS = ("rk4", "euler", "ivp")


@dataclass(frozen=True)
class SolverOptions:
    """How to integrate.

    Attributes
    ----------
    method : {"rk4", "euler", "ivp"}
        Fixed-step RK4, fixed-step explicit Euler, or python-control's
        ``input_output_response`` (``scipy.integrate.solve_ivp``).
    dt : float
        Step of the fixed-step methods, s: steps of ``dt`` from the start, cut short
        where an output time (or the final time) falls between two. With ``"ivp"``
        it is the largest step ``solve_ivp`` may take. Where `simulate` is not given
        a ``dt``, a loop with discrete blocks (a sampled-data loop) runs at the
        largest step up to 0.05 s that divides their sample period and ``t_out``
        (`default_step`); the response's ``options`` says which.
    t_out : float
        Output sampling period, s (0.1 s, as the paper's metrics).
    bound : float
        A state whose magnitude exceeds this counts as diverged.
    ivp_method : str
        ``solve_ivp`` method for ``"ivp"``; "BDF" or "Radau" for a stiff model. A loop
        with FMU events takes one of `fismc.systems.hybrid.IVP_SOLVERS`, which finds
        their events on every accepted step.
    ivp_rtol, ivp_atol : float
        ``solve_ivp`` tolerances for ``"ivp"`` (scipy's own defaults, 1e-3 and
        1e-6, leave errors of order 1e-3).
    fused : bool or None
        Run a loop of fismc blocks compiled whole (`fismc.systems.fused`):
        None where it can (``"rk4"``, ``"euler"``), True to insist (an error
        says why a loop cannot be), False for the generic path. Both give the
        same numbers.

    Examples
    --------
    >>> opts = SolverOptions(method='euler', dt=0.01)
    >>> opts.t_out, opts.fused
    (0.1, None)
    """

    method: str = "rk4"
    dt: float = 0.05
    t_out: float = 0.1
    bound: float = 1e6
    ivp_method: str = "RK45"
    ivp_rtol: float = 1e-6
    ivp_atol: float = 1e-9
    fused: bool | None = None

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if not self.dt > 0:
            raise ValueError(f"dt must be > 0, got {self.dt}")
        if not self.t_out > 0:
            raise ValueError(f"t_out must be > 0, got {self.t_out}")
        if not self.bound > 0:
            raise ValueError(f"bound must be > 0, got {self.bound}")
        for name in ("ivp_rtol", "ivp_atol"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.fused not in (None, True, False):
            raise ValueError(f"fused must be None, True or False, got {self.fused!r}")
        if self.fused and self.method == "ivp":
            raise ValueError('fused=True needs method "rk4" or "euler", not "ivp"')
