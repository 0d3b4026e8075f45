"""The page's scenarios (the paper's five cases, and each controller on case 5's plant and
disturbance, the FISMC without its observer among them) and its sliders."""

from dataclasses import dataclass

import numpy as np

from ..reproduction.paper import PAPER_TABLE3
from ..systems.cases import CASES, CONTROLLERS, CaseSpec

__all__ = ["Scenario", "SCENARIOS", "Slider", "SLIDERS"]


@dataclass(frozen=True)
class Scenario:
    """One choice of the page's menu: a closed loop of `fismc.systems.case`.

    Attributes
    ----------
    key : str
        Its name in the page and in ``models/<key>.js``.
    label : str
    group : str
        The menu's group: ``"case"`` (the paper's five) or ``"controller"`` (one
        controller on case 5's plant and disturbance).
    spec : CaseSpec
    """

    key: str
    label: str
    group: str
    spec: CaseSpec

    @property
    def paper(self):
        """The paper's Table 3 row of this scenario, or None."""
        same = [n for n, s in CASES.items() if s == self.spec]
        return PAPER_TABLE3[same[0]] if same else None


def _scenarios():
    cases = {str(n): Scenario(str(n), spec.title, "case", spec) for n, spec in CASES.items()}
    by_controller = [(name, CASES[number]) for name, number in (("fismc", 5), ("pd", 3),
                                                                ("pid_smc", 4))]  # fmt: skip
    controllers = {name: Scenario(name, f"{spec.controller.title} (= case {spec.number})",
                                  "controller", spec) for name, spec in by_controller}  # fmt: skip
    no_do = CaseSpec(5, CONTROLLERS["fismc"], "B", 0.1, observer=False)
    controllers["no_do"] = Scenario("no_do", "FISMC without DO", "controller", no_do)
    return {**cases, **controllers}


#: The page's scenarios, by key: the paper's cases 1-5, then each controller on case 5's
#: plant (delta = 0.1) and disturbance (set B), the FISMC without DO among them.
SCENARIOS = _scenarios()


@dataclass(frozen=True)
class Slider:
    """A slider of the page: it sets every entry of the parameters ``params``.

    Attributes
    ----------
    name, label, unit : str
    params : tuple of str
        The FMU variables it sets (``C1`` sets ``C1[0]`` ... ``C1[5]``).
    low, high, step : float
        Its range, inside the parameters' allowed ranges, and its step; on a log scale,
        ``step`` is the positions per decade, counted down from ``high``.
    scale : {"linear", "log"}
        A log scale for a parameter whose effect lives in its small values (ε: the
        boundary layer acts only where ``|s| < ε``, and ``|s|`` stays below 0.22 rad/s after
        the start, so every ε above gives case 5's run to the bit).
    """

    name: str
    label: str
    unit: str
    params: tuple
    low: float
    high: float
    step: float
    scale: str = "linear"

    @property
    def positions(self):
        """Every value the slider offers, low to high."""
        if self.scale == "log":
            k = np.arange(int(np.floor(self.step * np.log10(self.high / self.low) + 1e-9)) + 1)
            return np.sort(self.high * 10.0 ** (-k / self.step))
        count = int(round((self.high - self.low) / self.step)) + 1
        return np.round(self.low + self.step * np.arange(count), 12)

    def settings(self, value, params):
        """The run-time ``params`` of `simulate` that set this slider to ``value`` in a
        loop whose parameters are ``params``: a whole parameter (``C1``) takes ``value``,
        one entry (``current_velocity[0]``) is set in a copy of the loop's vector."""
        out = {}
        for param in self.params:
            name, _, index = param.partition("[")
            if index:
                vector = np.array(np.ravel(params[name]), dtype=float)
                vector[int(index.rstrip("]"))] = value
                out[name] = vector
            else:
                out[name] = value
        return out


#: The sliders, shown for the scenarios that have their parameters; each one's question
#: is the lesson's (`fismc.web.questions.question_of`).
SLIDERS = (
    Slider("C1", "C1, stiffness of the errors' dynamics", "1/s²", ("C1",), 0.5, 16.0, 0.5),
    Slider("C2", "C2, damping of the errors' dynamics", "1/s", ("C2",), 0.5, 16.0, 0.5),
    Slider("Kp", "Kp, FISMC gain on [s^(2/3)]", "rad^(1/3)/s^(4/3)", ("Kp",), 1.0, 20.0, 1.0),
    Slider("Kw", "Kw, FISMC gain on [s^(1/3)]", "rad^(2/3)/s^(8/3)", ("Kw",), 0.01, 0.5, 0.01),
    Slider("eps", "ε, boundary layer of sat", "rad/s", ("eps",), 0.01, 0.3, 6, "log"),
    Slider("sigma", "σ, switching gain of DO-PID-SMC", "rad/s²", ("sigma",), 0.05, 2.0, 0.05),
    Slider("delta", "δ, model uncertainty of the plant", "1", ("delta",), -0.5, 0.5, 0.05),
    Slider("current", "current's speed along x", "m/s", ("current_velocity[0]",), 0.0, 0.5,
           0.01),
    Slider("L", "L, the observer's bound on |d''|", "rad/s⁴", ("L",), 0.01, 2.0, 0.01),
)  # fmt: skip
