"""The reproduction report: our Table 3 beside the paper's, the claims, figures, settings.

`write_tables` writes Table 3 as Markdown, CSV and JSON; `write_report` writes
``report.md`` and a self-contained ``report.html`` from one `Document`.
"""

import csv
import json
import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from ..blocks import observer_block
from ..manipulator import CURRENT_ACCELERATION, CURRENT_VELOCITY, THETA0_PAPER, paper_arm
from ..systems import CASES
from ._document import Document
from .claims import claims
from .paper import PAPER_TABLE3
from .runs import gap_hypotheses

__all__ = ["table3_rows", "write_tables", "write_report", "markdown_table3"]

KEYS = ("E_x", "E_y", "E_z", "E_t", "E_d")
PACKAGES = ("fismc", "control", "numpy", "scipy", "casadi", "matplotlib", "fmpy")


def _fmt(value, digits=4):
    return "—" if value is None else f"{value:.{digits}f}"


def table3_rows(runs):
    """Rows ``case, ours..., paper...`` of Table 3 (eq. 19) for every run.

    Parameters
    ----------
    runs : dict
        case number -> `fismc.reproduction.runs.CaseRun`.

    Returns
    -------
    list of dict
        ``case``, our ``E_x ... E_d`` and the paper's ``paper_E_x ...`` (None
        where the paper has no such case or value).

    Examples
    --------
    >>> from fismc.reproduction.runs import run_case
    >>> row = table3_rows({5: run_case(5, T=1.0)})[0]
    >>> row['case'], row['paper_E_t']
    (5, 0.027)
    """
    rows = []
    for n, run in runs.items():
        ours = run.table3.as_dict()
        paper = PAPER_TABLE3[n].as_dict() if n in PAPER_TABLE3 else dict.fromkeys(KEYS)
        rows.append(
            {"case": n, **{k: ours[k] for k in KEYS}, **{f"paper_{k}": paper[k] for k in KEYS}}
        )
    return rows


def markdown_table3(runs):
    """Our Table 3 next to the paper's, as a Markdown table.

    Parameters
    ----------
    runs : dict
        case number -> `fismc.reproduction.runs.CaseRun`.

    Returns
    -------
    str

    Examples
    --------
    >>> from fismc.reproduction.runs import run_case
    >>> markdown_table3({5: run_case(5, T=1.0)}).splitlines()[0].split(' | ')[:3]
    ['| case', 'E_x ours', 'E_y ours']
    """
    header = ["case"] + [f"{k} ours" for k in KEYS] + [f"{k} paper" for k in KEYS]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in table3_rows(runs):
        cells = [str(row["case"])] + [_fmt(row[k]) for k in KEYS]
        cells += [_fmt(row[f"paper_{k}"]) for k in KEYS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_tables(runs, out_dir):
    """Write ``table3.md``, ``table3.csv`` and ``table3.json``; return their paths.

    Parameters
    ----------
    runs : dict
        case number -> `fismc.reproduction.runs.CaseRun`.
    out_dir : str or Path

    Returns
    -------
    list of Path

    Examples
    --------
    >>> import tempfile
    >>> from fismc.reproduction.runs import run_case
    >>> sorted(p.name for p in write_tables({5: run_case(5, T=1.0)}, tempfile.mkdtemp()))
    ['table3.csv', 'table3.json', 'table3.md']
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = table3_rows(runs)
    md = out_dir / "table3.md"
    md.write_text("Table 3 (eq. 19): m, E_d in rad/s²\n\n" + markdown_table3(runs) + "\n")
    path_csv = out_dir / "table3.csv"
    with path_csv.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows({k: ("" if v is None else v) for k, v in r.items()} for r in rows)
    path_json = out_dir / "table3.json"
    path_json.write_text(json.dumps(rows, indent=2) + "\n")
    return [md, path_csv, path_json]


def _versions():
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def _vector(values):
    """``(0.1, 0, 0)``: a vector as a reader writes it, not as numpy prints its scalars."""
    return f"({', '.join(f'{float(v):g}' for v in values)})"


def _assumptions(options):
    arm = paper_arm()
    obs = observer_block(arm.m).params
    return [
        f"Solver: {options.method}, step dt = {options.dt} s, outputs every {options.t_out} s "
        "(eq. 19 uses the 3000 samples t = 0, 0.1, ..., 299.9 s).",
        "Kinematics: modified D-H of Table 1; end effector = origin of frame 6.",
        f"Links: sealed hollow tubes, outer radius {arm.radius} m, wall {arm.wall} m, density "
        f"{arm.density:g} kg/m³; link i owns a_i and d_(i+1) (PUMA convention); tool tube "
        f"{arm.tool_length} m along +z6. Centre of buoyancy = centre of gravity.",
        f"Fluid: rho_w = {arm.rho_w} kg/m³, C_D = {arm.C_D}, C_M = {arm.C_M} (added-mass "
        f"coefficient), strip theory with {arm.n_gauss} Gauss points per segment; current "
        f"u_f = {_vector(CURRENT_VELOCITY)} m/s, a_f = {_vector(CURRENT_ACCELERATION)} m/s² "
        "(constant, as printed).",
        "Uncertainty of cases 3-5: (1 + delta)(M0 ddtheta + H0) = tau + M0 d_tau, delta = "
        f"{', '.join(sorted({f'{CASES[n].delta:g}' for n in (3, 4, 5)}))}.",
        "Reference: IK on the elbow branch through theta0 = "
        f"({', '.join(f'{v:.2f}' for v in np.rad2deg(THETA0_PAPER))}) deg; theta(0) = "
        "theta_d(0), dtheta(0) = 0 (the paper is silent on the velocity).",
        f"Observer: lambda = ({obs['lambda0']:g}, {obs['lambda1']:g}, {obs['lambda2']:g}), "
        f"L = {obs['L']:g}, z(0) = 0. FISMC: Table 2; sat of eq. (15) as printed "
        "(discontinuous at |s| = eps); alpha1 = alpha2 / (2 - alpha2) = 7/9, "
        "varpi1 = varpi2 / (2 - varpi2) = 9/7.",
        "E_d = sqrt(sum_k ||z1(k) - d(k)||² / N) over all joints, d the disturbance the plant "
        "feels (fismc's docs/conventions.md §2).",
    ]


def _claims_section(doc, runs):
    doc.heading("The paper's claims, checked on our runs")
    doc.paragraph(
        "Each claim of Sec. 4 is quoted, measured as defined in the code "
        "(`fismc.reproduction.claims`, thresholds fixed there before any run) and judged twice: "
        "its direction (which case is lower, rougher, inside the band) and its size (the "
        "amount the paper states in numbers or in words; 'not stated' where it gives none). "
        "A verdict that differs between the runs and the same cases from starts moved by "
        "1e-14 (`fismc reproduce --roundoff`) is a 'tie': round-off, not the model, "
        "decides it. The last row is a stricter band of our own, not the paper's."
    )
    doc.table(
        ["the paper says", "where", "measure", "paper", "ours", "direction", "size"],
        [
            [f"“{c.quote}”" if c.key != "ours_band" else c.quote, c.section, c.measure,
             c.paper, c.ours, f"**{c.direction}**", f"**{c.size}**"]
            for c in claims(runs)
        ],
    )  # fmt: skip


def _lyapunov_section(doc, runs):
    doc.heading("Lyapunov functions")
    doc.paragraph(
        "V1 = Σ ½ w_i² + Σ ¾ k_wi |s_i|^(4/3) (eq. 11 with the ½ that eq. 13 differentiates) "
        "for the FISMC, V2 = ½ sᵀs (eq. A2) for the DO-PID-SMC; dV/dt is taken numerically "
        "on the 0.1 s samples. T1 is the first time after which ||d_hat − d|| stays below "
        "the threshold. Eq. (13) promises dV1/dt ≤ −Σ k_wi k_pi |s_i| ≤ 0 after T1, but only "
        "where |s_i| ≥ eps: inside the boundary layer sat(s) = tanh(s) replaces sign(s), the "
        "cancellation of eq. (13) is no longer exact, and V may rise for a while. What does "
        "hold is shown below: the peak of V after T1 against V(T1), its decay, and the share "
        "of samples with dV/dt ≤ 0."
    )
    rows = []
    for n, run in runs.items():
        s = run.summary
        if s is None:
            rows.append([n, "— (PD: no sliding variable)", "", "", "", "", "", ""])
            continue
        rows.append(
            [
                n,
                s.name,
                f"{s.threshold:g}",
                _fmt(s.T1, 1),
                f"{s.V_T1:.3e}",
                f"{s.V_peak_after_T1:.3e}",
                f"{s.decay:.1f}",
                "—" if np.isnan(s.share_nonincreasing) else f"{s.share_nonincreasing:.0%}",
            ]
        )
    doc.table(
        [
            "case",
            "V",
            "threshold (rad/s²)",
            "T1 (s)",
            "V(T1)",
            "max V after T1",
            "V(T1)/V(end)",
            "dV/dt ≤ 0",
        ],
        rows,
    )


def _span(values, digits=4):
    lo, hi = min(values), max(values)
    return (
        f"{lo:.{digits}f}"
        if round(lo, digits) == round(hi, digits)
        else (f"{lo:.{digits}f}–{hi:.{digits}f}")
    )


def _gap_section(doc, runs):
    """The paper's near-constant errors, and two explanations tested on our runs."""
    paper = [PAPER_TABLE3[n] for n in runs]
    rows = gap_hypotheses(runs)
    lagged = [r for r in rows if r[0].startswith("target lagged")]
    as_run = {r[1]: r for r in rows if r[0] == "as run"}
    z_unchanged = all(abs(r[4] - as_run[r[1]][4]) < 1e-9 for r in lagged)
    doc.heading("Why our position errors differ from the paper's")
    doc.paragraph(
        f"The paper's E_x ({_span([p.E_x for p in paper])} m) and E_z "
        f"({_span([p.E_z for p in paper])} m) are nearly the same across these controllers, "
        "which differ a lot: that points at a controller-independent term in its setup, whose "
        "link bodies, initial velocity and solver are unpublished. Ours are set by the "
        "controllers. The rows below test two explanations on our own runs: the start-up "
        "transient (errors from t = 20 s only), and a one-sample (0.1 s) lag between the end "
        "effector and the moving target, as a Simulink diagram with a unit delay or a "
        "zero-order hold in the error path would produce. The lag alone gives "
        f"E_x = {_span([r[2] for r in lagged])} m and E_y = {_span([r[3] for r in lagged])} m "
        "for every controller"
        + (
            "; it leaves E_z unchanged, so it does not explain the paper's E_z, which stays "
            "open (a sag of the arm under gravity and buoyancy that the paper's model does not "
            "compensate would act on z)."
            if z_unchanged
            else "."
        )
    )
    doc.table(
        ["hypothesis", "case", "E_x", "E_y", "E_z", "E_t"],
        [[h, n, *(f"{v:.5f}" for v in vals)] for h, n, *vals in rows],
    )


def write_report(runs, out_dir, options, figures, wall_total=None, studies=()):
    """Write ``report.md`` and ``report.html`` into ``out_dir``; return both paths.

    Parameters
    ----------
    runs : dict
        case number -> `fismc.reproduction.runs.CaseRun`.
    out_dir : str or Path
    options : SolverOptions
        The settings the runs used (the report lists them).
    figures : list of Path
        The figures to embed (PNG ones are shown).
    wall_total : float, optional
        Wall time of the whole reproduction, s.
    studies : sequence of fismc.studies.runner.StudySection
        Sections of the robustness studies (``fismc reproduce --studies``).

    Returns
    -------
    list of Path

    Examples
    --------
    >>> import tempfile
    >>> from fismc.reproduction.runs import run_case
    >>> from fismc.systems import SolverOptions
    >>> paths = write_report({5: run_case(5, T=1.0)}, tempfile.mkdtemp(), SolverOptions(), [])
    >>> sorted(p.name for p in paths)
    ['report.html', 'report.md']
    """
    out_dir = Path(out_dir)
    doc = Document("fismc: reproduction of Han et al., FISMC with a disturbance observer")
    doc.paragraph(
        "Trajectory tracking of the paper's 6-DOF underwater manipulator with the FISMC of "
        "Theorem 1 and the finite-time disturbance observer of eq. (8), against the paper's "
        "comparators, for the five cases of Sec. 4. Every number below was computed by this "
        "run; the paper's own numbers stand beside them."
    )
    doc.heading("Table 3: averaged tracking errors (eq. 19)")
    header = (
        ["case"] + [f"{k} ours" for k in KEYS] + [f"{k} paper" for k in KEYS] + ["E_t ours/paper"]
    )
    rows = []
    for row in table3_rows(runs):
        ratio = None if row["paper_E_t"] is None else row["E_t"] / row["paper_E_t"]
        rows.append(
            [row["case"]]
            + [_fmt(row[k]) for k in KEYS]
            + [_fmt(row[f"paper_{k}"]) for k in KEYS]
            + [_fmt(ratio, 2)]
        )
    doc.table(header, rows)
    doc.paragraph("Units: m; E_d in rad/s² (the paper prints 'N'; fismc's docs/conventions.md §2).")

    _claims_section(doc, runs)

    _gap_section(doc, runs)

    doc.heading("Engineering metrics")
    doc.table(
        [
            "case",
            "peak |e| (mm)",
            "at t (s)",
            "settled to 1 cm at (s)",
            "max RMS torque (N·m)",
            "max peak torque (N·m)",
            "max chattering (N·m/s)",
            "wall time (s)",
        ],
        [
            [
                n,
                f"{1000 * r.control.peak_error:.2f}",
                f"{r.control.peak_error_time:.1f}",
                _fmt(r.control.settling_time, 1),
                f"{r.control.torque_rms.max():.0f}",
                f"{r.control.torque_peak.max():.0f}",
                f"{r.control.chattering.max():.1f}",
                f"{r.wall:.1f}",
            ]
            for n, r in runs.items()
        ],
    )
    _lyapunov_section(doc, runs)

    doc.heading("Figures")
    for path in figures:
        if path.suffix == ".png":
            doc.image(path, path.stem.replace("_", " "))

    if studies:
        doc.heading("Robustness studies beyond the paper")
        for section in studies:
            doc.heading(section.title, level=3)
            doc.paragraph(section.text)
            doc.image(section.figure, section.title)
            doc.paragraph(f"Details: {section.summary.relative_to(out_dir).as_posix()}.")

    doc.heading("Settings and modelling assumptions")
    doc.paragraph(
        "These follow fismc's modelling conventions (docs/conventions.md in its repository: "
        "the link bodies, frames, the paper's errata as fismc reads them, and every assumption "
        "the paper leaves open)."
    )
    doc.bullets(_assumptions(options))
    if wall_total is not None:
        doc.paragraph(f"Wall time of the whole reproduction: {wall_total:.1f} s.")
    doc.heading("Package versions")
    doc.table(["package", "version"], [[k, v] for k, v in _versions().items()])

    md, page = out_dir / "report.md", out_dir / "report.html"
    md.write_text(doc.markdown(relative_to=out_dir))
    page.write_text(doc.html())
    return [md, page]
