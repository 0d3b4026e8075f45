"""The paper's Figs. 3-19 and a figure of the Lyapunov traces, from case responses.

Each function draws one figure and returns it; `paper_figures` writes them all
as PNG (and SVG on request) with file names that say what they show.
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..analysis.measures import steady_mask  # noqa: E402
from ..analysis.metrics import signal  # noqa: E402
from ._colours import COLOURS  # noqa: E402

__all__ = [
    "trajectory_figure",
    "error_figure",
    "disturbance_figure",
    "torque_figure",
    "lyapunov_figure",
    "paper_figures",
    "FigureWriter",
    "FIGURES",
]

AXES = "XYZ"
ERROR_FLOOR = 1e-6  # rad/s², the lowest observer error the Lyapunov figure draws
STYLE = {1: "-", 2: "--", 3: ":", 4: "-.", 5: "-"}
LABELS = {
    1: "case 1 (FISMC + DO)",
    2: "case 2 (FISMC, no DO)",
    3: "case 3 (DO-PD)",
    4: "case 4 (DO-PID-SMC)",
    5: "case 5 (FISMC + DO)",
}


def trajectory_figure(response, number=1):
    """Fig. 3: desired and actual end-effector paths in 3-D."""
    fig = plt.figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(projection="3d")
    p, p_d = signal(response, "p"), signal(response, "p_d")
    ax.plot(*p_d, "k--", lw=1.5, label="desired $p_d$")
    ax.plot(*p, color=COLOURS[number], lw=1.2, label="end effector $p$")
    ax.scatter(*p[:, 0], color="k", s=15, label="start")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.set_zlabel("Z (m)")
    ax.set_zlim(p_d[2].min() - 0.5, p_d[2].max() + 0.5)
    ax.legend(loc="upper left")
    ax.set_title(f"Fig. 3: trajectories (case {number})")
    fig.tight_layout()
    return fig


def error_figure(responses, axis, fig_number, steady=None):
    """Figs. 4-6 and 11-13: position error along one axis; below, the steady state.

    ``steady(number, time)`` marks the samples that count as steady state; the
    lower panel's vertical range is set by them, so that the small steady
    errors are visible next to the transients.
    """
    k = AXES.index(axis)
    fig, (full, zoom) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    bound = 0.0
    for number, r in responses.items():
        e = 1000 * (signal(r, "p")[k] - signal(r, "p_d")[k])
        for ax in (full, zoom):
            ax.plot(r.time, e, STYLE[number], color=COLOURS[number], lw=1.0, label=LABELS[number])
        keep = steady(number, r.time) if steady else r.time >= 0.1 * r.time[-1]
        if not keep.any():  # a run that ends before its steady state: zoom on its last tenth
            keep = r.time >= 0.9 * r.time[-1]
        bound = max(bound, np.abs(e[keep]).max())
    for ax in (full, zoom):
        ax.set_ylabel(f"$e_{axis.lower()}$ (mm)")
        ax.grid(True, alpha=0.3)
    zoom.set_ylim(-1.3 * bound - 1e-6, 1.3 * bound + 1e-6)
    zoom.set_xlabel("time (s)")
    zoom.set_title("steady state (transients clipped)", fontsize="medium")
    full.legend(loc="upper right")
    numbers = list(responses)
    cases = f"case {numbers[0]}" if len(numbers) == 1 else "cases " + "-".join(map(str, numbers))
    full.set_title(f"Fig. {fig_number}: {axis} direction position error ({cases})")
    fig.tight_layout()
    return fig


def disturbance_figure(response, number, joints, fig_number):
    """Figs. 7-8, 14-19: the lumped disturbance d and its estimate d_hat, per joint."""
    d, d_hat = signal(response, "d"), signal(response, "d_hat")
    fig, axes = plt.subplots(len(joints), 1, figsize=(8, 2.2 * len(joints)), sharex=True)
    for ax, j in zip(axes, joints, strict=True):
        ax.plot(response.time, d[j], "k-", lw=1.4, label=f"$d_{j + 1}$")
        ax.plot(
            response.time, d_hat[j], "--", color=COLOURS[number], lw=1.1, label=f"$\\hat d_{j + 1}$"
        )
        ax.set_ylabel(f"$d_{j + 1}$ (rad/s²)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", ncol=2)
    axes[-1].set_xlabel("time (s)")
    first, last = joints[0] + 1, joints[-1] + 1
    axes[0].set_title(f"Fig. {fig_number}: d{first}-d{last} and their estimates (case {number})")
    fig.tight_layout()
    return fig


def torque_figure(response, joints, fig_number, number=1):
    """Figs. 9-10: joint input torques."""
    tau = signal(response, "tau")
    fig, axes = plt.subplots(len(joints), 1, figsize=(8, 2.2 * len(joints)), sharex=True)
    for ax, j in zip(axes, joints, strict=True):
        ax.plot(response.time, tau[j] / 1000, color=COLOURS[number], lw=1.0)
        ax.set_ylabel(f"$\\tau_{j + 1}$ (kN·m)")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    first, last = joints[0] + 1, joints[-1] + 1
    axes[0].set_title(f"Fig. {fig_number}: joint {first}-{last} input torques (case {number})")
    fig.tight_layout()
    return fig


def lyapunov_figure(traces, summaries):
    """V (log scale) and the observer error of each traced case, with ``T_1`` marked."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for number, tr in traces.items():
        top.semilogy(
            tr.time,
            np.maximum(tr.V, 1e-16),
            color=COLOURS[number],
            lw=1.1,
            label=f"{tr.name}, {LABELS[number]}",
        )
        bottom.semilogy(
            tr.time,
            np.maximum(tr.estimation_error, 1e-16),
            color=COLOURS[number],
            lw=1.0,
            label=LABELS[number],
        )
        T1 = summaries[number].T1
        if np.isfinite(T1):
            for ax in (top, bottom):
                ax.axvline(T1, color=COLOURS[number], ls=":", lw=1.0)
    top.set_ylabel("V")
    top.legend(loc="upper right")
    top.set_title("Lyapunov functions (eq. 11, A2); dotted: observer converged ($T_1$)")
    top.grid(True, which="both", alpha=0.3)
    bottom.set_ylabel(r"$\|\hat d - d\|$ (rad/s²)")
    bottom.set_ylim(bottom=ERROR_FLOOR / 2)
    bottom.set_title(f"observer error (drawn at {ERROR_FLOOR:g} where smaller)", fontsize="medium")
    bottom.set_xlabel("time (s)")
    bottom.legend(loc="upper right")
    bottom.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return fig


#: file stem -> (function of the responses dict, the cases it needs)
FIGURES = {
    "fig03_trajectory_case1": (lambda r: trajectory_figure(r[1], 1), (1,)),
    "fig04_x_error_cases1-2": (lambda r: error_figure(_pick(r, 1, 2), "X", 4, steady_mask), (1, 2)),
    "fig05_y_error_cases1-2": (lambda r: error_figure(_pick(r, 1, 2), "Y", 5, steady_mask), (1, 2)),
    "fig06_z_error_cases1-2": (lambda r: error_figure(_pick(r, 1, 2), "Z", 6, steady_mask), (1, 2)),
    "fig07_d1-d3_case1": (lambda r: disturbance_figure(r[1], 1, (0, 1, 2), 7), (1,)),
    "fig08_d4-d6_case1": (lambda r: disturbance_figure(r[1], 1, (3, 4, 5), 8), (1,)),
    "fig09_torques1-3_case1": (lambda r: torque_figure(r[1], (0, 1, 2), 9), (1,)),
    "fig10_torques4-6_case1": (lambda r: torque_figure(r[1], (3, 4, 5), 10), (1,)),
    "fig11_x_error_cases3-5": (
        lambda r: error_figure(_pick(r, 3, 4, 5), "X", 11, steady_mask),
        (3, 4, 5),
    ),
    "fig12_y_error_cases3-5": (
        lambda r: error_figure(_pick(r, 3, 4, 5), "Y", 12, steady_mask),
        (3, 4, 5),
    ),
    "fig13_z_error_cases3-5": (
        lambda r: error_figure(_pick(r, 3, 4, 5), "Z", 13, steady_mask),
        (3, 4, 5),
    ),
    "fig14_d1-d3_case3": (lambda r: disturbance_figure(r[3], 3, (0, 1, 2), 14), (3,)),
    "fig15_d4-d6_case3": (lambda r: disturbance_figure(r[3], 3, (3, 4, 5), 15), (3,)),
    "fig16_d1-d3_case4": (lambda r: disturbance_figure(r[4], 4, (0, 1, 2), 16), (4,)),
    "fig17_d4-d6_case4": (lambda r: disturbance_figure(r[4], 4, (3, 4, 5), 17), (4,)),
    "fig18_d1-d3_case5": (lambda r: disturbance_figure(r[5], 5, (0, 1, 2), 18), (5,)),
    "fig19_d4-d6_case5": (lambda r: disturbance_figure(r[5], 5, (3, 4, 5), 19), (5,)),
}


def _pick(responses, *numbers):
    return {n: responses[n] for n in numbers if n in responses}


def _save(fig, out_dir, stem, svg):
    paths = []
    for ext in ("png", "svg") if svg else ("png",):
        path = Path(out_dir) / f"{stem}.{ext}"
        # zlib level 3: the same pixels, files ~10 % larger, written ~20 % faster than at 6
        fig.savefig(
            path, dpi=130, **({"pil_kwargs": {"compress_level": 3}} if ext == "png" else {})
        )
        paths.append(path)
    plt.close(fig)
    return paths


#: The Lyapunov figure's file stem.
LYAPUNOV = "lyapunov_traces"


def _figure(stem, responses, traces=None, summaries=None):
    if stem == LYAPUNOV:
        return lyapunov_figure(traces, summaries)
    return FIGURES[stem][0](responses)


def _draw(stem, out_dir, svg, responses, traces=None, summaries=None):
    return _save(_figure(stem, responses, traces, summaries), out_dir, stem, svg)


class FigureWriter:
    """Draws the paper's figures as their cases come in, in up to ``jobs`` processes.

    A figure is drawn once every one of its cases among ``numbers`` has come in
    (`add`), so that figures of early cases are drawn while later cases run; the
    Lyapunov figure once every case has. A figure of several cases is drawn with
    those of its cases in ``numbers``; one with none of them is skipped.

    Parameters
    ----------
    out_dir : str or Path
    numbers : list of int
        The cases that will come in.
    svg : bool
        Also write SVG.
    jobs : int
        Processes that draw at once (1: each figure is drawn in `add`).

    Examples
    --------
    >>> import tempfile
    >>> from fismc.reproduction.runs import run_case
    >>> run = run_case(3, T=2.0)
    >>> with tempfile.TemporaryDirectory() as tmp, FigureWriter(tmp, [3]) as writer:
    ...     writer.add(3, run.response)
    ...     [path.name for path in writer.finish()][:2]
    ['fig11_x_error_cases3-5.png', 'fig12_y_error_cases3-5.png']
    """

    def __init__(self, out_dir, numbers, svg=False, jobs=1):
        self.out_dir, self.svg = Path(out_dir), svg
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.numbers = set(numbers)
        self.stems = [stem for stem, (_, need) in FIGURES.items() if self.numbers & set(need)]
        self.responses, self.traces, self.summaries = {}, {}, {}
        self._pool = None
        if jobs > 1 and len(self.stems) > 1:
            from ..systems._workers import worker_pool

            self._pool = worker_pool(jobs)
        self._drawn = {}  # stem -> paths, or a future of them

    def add(self, number, response, trace=None, summary=None):
        """Case ``number`` has come in: draw each figure that now has all its cases."""
        if number not in self.numbers:
            raise ValueError(f"number must be one of the cases {sorted(self.numbers)}, "
                             f"got {number}")  # fmt: skip
        if number in self.responses:
            raise ValueError(f"case {number} has already come in")
        self.responses[number] = response
        if trace is not None:
            self.traces[number], self.summaries[number] = trace, summary
        ready = [stem for stem in self.stems if stem not in self._drawn
                 and self.numbers & set(FIGURES[stem][1]) <= set(self.responses)]  # fmt: skip
        if set(self.responses) >= self.numbers and self.traces:
            ready.insert(0, LYAPUNOV)  # the longest to draw goes first
        for stem in ready:
            need = FIGURES[stem][1] if stem != LYAPUNOV else ()
            responses = {n: self.responses[n] for n in need if n in self.responses}
            args = (stem, self.out_dir, self.svg, responses)
            args += (self.traces, self.summaries) if stem == LYAPUNOV else ()
            self._drawn[stem] = self._pool.submit(_draw, *args) if self._pool else _draw(*args)

    def finish(self):
        """Wait for every figure; return the written paths, in the order of `FIGURES`
        and the Lyapunov figure last."""
        try:
            order = self.stems + ([LYAPUNOV] if LYAPUNOV in self._drawn else [])
            drawn = [self._drawn[stem] for stem in order if stem in self._drawn]
            return [path for paths in drawn
                    for path in (paths.result() if self._pool else paths)]  # fmt: skip
        finally:
            self.close()

    def close(self):
        """Stop the drawing processes; figures not yet drawn are dropped."""
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def paper_figures(responses, out_dir, svg=False, traces=None, summaries=None, jobs=1):
    """Write every figure whose cases were run; return the written paths.

    A figure of several cases (e.g. Figs. 11-13) is drawn with those of its
    cases that are present; one whose cases are all missing is skipped.

    Parameters
    ----------
    responses : dict
        Case number -> `control.TimeResponseData`.
    out_dir : str or Path
    svg : bool
        Also write SVG.
    traces, summaries : dict, optional
        Lyapunov traces and their summaries, for the Lyapunov figure.
    jobs : int
        Processes that draw at once (the figures are independent).

    Returns
    -------
    list of Path
    """
    traces, summaries = traces or {}, summaries or {}
    with FigureWriter(out_dir, list(responses), svg, jobs) as writer:
        for number, response in responses.items():
            writer.add(number, response, traces.get(number), summaries.get(number))
        return writer.finish()
