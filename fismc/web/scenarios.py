"""The page's scenarios: the paper's five cases, and each controller on case 5's plant and
disturbance, the FISMC without its observer among them."""

from dataclasses import dataclass

from ..reproduction.paper import PAPER_TABLE3
from ..systems.cases import CASES, CONTROLLERS, CaseSpec

__all__ = ["Scenario", "SCENARIOS"]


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
