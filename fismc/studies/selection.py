"""Model selection for the identification (`fismc.studies.identification`): a candidate
fit and its statistics on Table 3's 15 independent cells (`Fit`: RSS, RMS, AICc), the
nested-model F-test (`f_test`), and forward selection of the smallest model the data
support (`_select`).
"""

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy import stats

__all__ = ["PARAMETERS", "ALPHA", "Fit", "FTest", "f_test"]


#: The cells of a row that are fitted: E_x, E_y, E_z (E_t is their norm).
FITTED = 3


#: The numbers each setting fits (a grid choice counts as one).
PARAMETERS = {"velocity": 1, "offset": 3, "lag": 1, "sampled": 1}


#: The level of the F-tests and of the confidence intervals.
ALPHA = 0.05


@dataclass(frozen=True)
class Fit:
    """One candidate's best fit.

    Attributes
    ----------
    settings : tuple of str
        Of `CANDIDATES` (empty: the model as specified).
    values : dict
        The fitted values: ``velocity`` rad/s, ``offset`` m (3), ``lag`` s, ``sampled``.
    table : ndarray, shape (5, 4)
        E_x ... E_t of cases 1-5 with those values, m.
    residual : ndarray, shape (5, 4)
        ``log(ours / paper's)`` per cell.
    intervals : dict
        Profile confidence intervals at 1 - `ALPHA` of the continuous values, by name
        (``offset[0]`` ..., ``lag``): ``(low, high)``, a bound of the search where the
        data do not close it. Empty but for the chosen fit (`Identification.chosen`).
    """

    settings: tuple
    values: dict
    table: np.ndarray
    residual: np.ndarray
    intervals: dict = dataclasses.field(default_factory=dict)

    @property
    def rss(self):
        """The sum of the squared log residuals of the fitted cells (E_x, E_y, E_z)."""
        return float(np.sum(self.residual[:, :FITTED] ** 2))

    @property
    def cells(self):
        """How many cells were fitted (15)."""
        return self.residual[:, :FITTED].size

    @property
    def parameters(self):
        """How many numbers were fitted (`PARAMETERS`)."""
        return sum(PARAMETERS[name] for name in self.settings)

    @property
    def rms(self):
        """The root mean square of the fitted cells' log residuals (0.1: about 10 %)."""
        return float(np.sqrt(self.rss / self.cells))

    @property
    def aicc(self):
        """Akaike's information criterion with the small-sample correction,
        ``n log(RSS / n) + 2 k + 2 k (k + 1) / (n - k - 1)``: lower is better."""
        n, k = self.cells, self.parameters
        return float(n * np.log(max(self.rss, 1e-300) / n) + 2 * k + 2 * k * (k + 1) / (n - k - 1))

    @property
    def name(self):
        return " + ".join(self.settings) or "as specified"


@dataclass(frozen=True)
class FTest:
    """The nested-model F-test of ``big`` against ``small`` (`f_test`).

    Attributes
    ----------
    small, big : str
        The fits' names.
    F, p : float
        The statistic and its p-value.
    df1, df2 : int
        The numbers ``big`` adds, and the cells left over it.
    """

    small: str
    big: str
    F: float
    df1: int
    df2: int
    p: float

    @property
    def supported(self):
        """Whether the data support what ``big`` adds (p below `ALPHA`)."""
        return self.p < ALPHA

    def __str__(self):
        return f"F({self.df1}, {self.df2}) = {self.F:.3g}, p = {self.p:.3g} against {self.small}"


def f_test(small, big):
    """The F-test of fit ``big`` against the fit ``small`` it extends.

    ``F = ((RSS_small - RSS_big) / df1) / (RSS_big / df2)``, ``df1`` the numbers ``big``
    adds, ``df2`` its cells less its numbers; a ``big`` that fits no better than
    ``small`` has F = 0 (p = 1).

    Parameters
    ----------
    small, big : Fit

    Returns
    -------
    FTest

    Examples
    --------
    The offset's 3 numbers reduce the RSS of 15 cells from 0.9 to 0.09:
    F(3, 12) = (0.81 / 3) / (0.09 / 12) = 36.

    >>> def fit(settings, rss):
    ...     residual = np.zeros((5, 4))
    ...     residual[:, :3] = np.sqrt(rss / 15)
    ...     return Fit(settings, {}, residual, residual)
    >>> t = f_test(fit((), 0.9), fit(("offset",), 0.09))
    >>> round(t.F, 6), t.df1, t.df2, t.supported
    (36.0, 3, 12, True)
    """
    df1, df2 = big.parameters - small.parameters, big.cells - big.parameters
    if not set(small.settings) < set(big.settings) or df2 <= 0:
        raise ValueError(f"{big.name} does not extend {small.name} with cells to spare")
    gain = max(small.rss - big.rss, 0.0)
    F = np.inf if big.rss == 0.0 and gain > 0 else (gain / df1) / (big.rss / df2) if gain else 0.0
    return FTest(small.name, big.name, float(F), df1, df2, float(stats.f.sf(F, df1, df2)))


def _select(fits):
    """The smallest fit the data support and the steps to it: from the model as
    specified, the extension by one setting with the smallest p-value, while below
    `ALPHA`."""
    by_settings = {frozenset(f.settings): f for f in fits}
    current, steps = by_settings[frozenset()], []
    while True:
        have = frozenset(current.settings)
        options = [f_test(current, f) for key, f in by_settings.items()
                   if key > have and len(key) == len(have) + 1]  # fmt: skip
        if not options:
            return current, tuple(steps)
        step = min(options, key=lambda t: (t.p, -t.F))
        steps.append(step)
        if not step.supported:
            return current, tuple(steps)
        current = next(f for f in fits if f.name == step.big)
