"""A 3-D animation of the arm following its target: for classrooms and for checking a run.

`animate` draws the links as tubes (the segments the model owns, conventions §3, placed
by the forward kinematics of each frame's ``theta``), the target path, the
end-effector trace, the time and the current's direction; `save_animation`
writes it with matplotlib's standard writer for the file's format: Pillow for
``.gif``, FFmpeg for ``.mp4`` (it needs the ``ffmpeg`` program), HTML with the
frames embedded for ``.html``.
"""

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import animation  # noqa: E402

from ..analysis.metrics import signal  # noqa: E402

__all__ = ["animate", "arm_segments", "save_animation", "check_writer", "offline_player",
           "WRITERS"]  # fmt: skip

#: file suffix -> matplotlib writer name
WRITERS = {".gif": "pillow", ".mp4": "ffmpeg", ".html": "html"}
#: Resolution of the frames an HTML page embeds, dots per inch (600 x 520 pixels).
HTML_DPI = 80


def arm_segments(arm, theta):
    """World end points of the arm's tubes at ``theta``: the base column, then every link's
    (a D-H arm's tubes, or the lines between a URDF arm's joints, `Manipulator.segments`).

    Parameters
    ----------
    arm : Manipulator
    theta : array_like, shape (m,)
        Joint angles, rad.

    Returns
    -------
    ndarray, shape (n, 2, 3)
        ``[k, 0]`` is where tube ``k`` starts, ``[k, 1]`` where it ends, m.

    Examples
    --------
    >>> from fismc.manipulator import Manipulator, paper_arm, THETA0_PAPER
    >>> arm = Manipulator(paper_arm())
    >>> ends = arm_segments(arm, THETA0_PAPER)
    >>> len(ends), np.shape(ends[0])
    (7, (2, 3))
    """
    R, o = arm.frames(theta)
    tubes = [(np.zeros(3), o[0])]  # the fixed base column, up to frame 1
    for seg in arm.params.segments():
        start = o[seg.link] + R[seg.link] @ seg.start
        tubes.append((start, start + seg.length * (R[seg.link] @ seg.axis)))
    return np.array(tubes)


def animate(response, arm, frames=120, title=None):
    """Animate a closed-loop response of ``arm``.

    Parameters
    ----------
    response : control.TimeResponseData
        With outputs ``theta``, ``p``, ``p_d`` and, for the arrow, ``u_f``.
    arm : Manipulator
    frames : int
        Number of frames, spread evenly over the response (at most one per sample).
    title : str, optional

    Returns
    -------
    matplotlib.animation.FuncAnimation
        Its ``fig`` is the figure, ``frame_indices`` the response samples drawn,
        ``tubes`` the tube artists (for inspection), ``moving`` every artist a
        frame moves and ``draw(k)`` what draws response sample ``k``.

    Examples
    --------
    >>> from fismc.systems import case, simulate
    >>> from fismc.manipulator import Manipulator, paper_arm
    >>> anim = animate(simulate(case(5, T=2.0)), Manipulator(paper_arm()), frames=5)
    >>> anim.frame_indices.tolist()
    [0, 5, 10, 15, 20]
    """
    if not (isinstance(frames, int | np.integer) and frames >= 1):
        raise ValueError(f"frames must be a whole number >= 1, got {frames!r}")
    theta, p, p_d = (signal(response, name) for name in ("theta", "p", "p_d"))
    time = response.time
    indices = np.unique(np.linspace(0, time.size - 1, min(frames, time.size)).round().astype(int))
    fig = plt.figure(figsize=(7.5, 6.5))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*p_d, "k--", lw=1.0, label="target path $p_d$")
    (trace,) = ax.plot([], [], [], color="tab:red", lw=1.5, label="end effector $p$")
    first = arm_segments(arm, theta[:, 0])
    tubes = [ax.plot(*seg.T, color="tab:blue" if k else "0.4", lw=7, solid_capstyle="round")[0]
             for k, seg in enumerate(first)]  # fmt: skip
    everything = np.concatenate([p_d.T, *(arm_segments(arm, theta[:, k]).reshape(-1, 3)
                                          for k in indices)])  # fmt: skip
    low, high = everything.min(axis=0), everything.max(axis=0)
    centre, half = (low + high) / 2, (high - low).max() / 2 + 0.5
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        setter(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.set_zlabel("Z (m)")
    try:
        u_f = signal(response, "u_f")[:, 0]
    except ValueError:
        u_f = None
    if u_f is not None and np.linalg.norm(u_f) > 0:
        corner = centre + half * np.array([-0.9, 0.9, -0.9])
        direction = 0.35 * half * u_f / np.linalg.norm(u_f)
        ax.quiver(*corner, *direction, color="tab:cyan", lw=2.5)
        # under the clock, clear of the axis labels at the bottom
        ax.text2D(0.02, 0.90, f"arrow: current, {np.linalg.norm(u_f):g} m/s",
                  transform=ax.transAxes, color="tab:cyan")  # fmt: skip
    clock = ax.text2D(0.02, 0.95, "", transform=ax.transAxes)
    ax.legend(loc="upper right")
    ax.set_title(title or "underwater manipulator tracking its target")

    def draw(k):
        for tube, seg in zip(tubes, arm_segments(arm, theta[:, k]), strict=True):
            tube.set_data_3d(*seg.T)
        trace.set_data_3d(*p[:, : k + 1])
        clock.set_text(f"t = {time[k]:6.1f} s")
        return [*tubes, trace, clock]

    anim = animation.FuncAnimation(fig, draw, frames=indices, interval=80, blit=False)
    anim.fig, anim.frame_indices, anim.tubes = fig, indices, tubes
    anim.moving, anim.draw = [*tubes, trace, clock], draw
    fig.canvas.draw()  # the first frame, drawn now: an animation that is only looked at is fine
    return anim


def _write_gif(anim, path, fps, progress):
    """The frames as a GIF, every frame in the palette of the last (where every colour of
    the drawing shows: the whole trace): quantizing each frame on its own is most of what
    matplotlib's Pillow writer spends."""
    from PIL import Image

    fig, frames, images = anim.fig, anim.frame_indices, []
    for n, k in enumerate(frames, 1):
        anim.draw(k)
        fig.canvas.draw()
        images.append(Image.frombuffer("RGBA", fig.canvas.get_width_height(),
                                       bytes(fig.canvas.buffer_rgba())).convert("RGB"))  # fmt: skip
        if progress is not None:
            progress(n, len(frames))
    palette = images[-1].quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    gif = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    gif[0].save(path, save_all=True, append_images=gif[1:], duration=round(1000 / fps), loop=0)


def _bake_background(anim, dpi):
    """Draw what no frame moves once, at ``dpi``, into an image behind the figure, and hide
    it from then on: a frame then draws the tubes, the trace and the clock only (the
    axes' ticks and labels are most of a full draw's time: 57 ms a frame against 250 ms
    here). The view never turns, so the image is what each frame would draw again."""
    fig = anim.fig
    ax = fig.axes[0]
    for artist in anim.moving:
        artist.set_visible(False)
    fig.set_dpi(dpi)
    fig.canvas.draw()
    background = np.asarray(fig.canvas.buffer_rgba()).copy()
    for artist in anim.moving:
        artist.set_visible(True)
    still = [a for a in (*ax.lines, *ax.texts, *ax.collections, ax.get_legend(), ax.title)
             if a is not None and not any(a is m for m in anim.moving)]  # fmt: skip
    for artist in still:
        artist.set_visible(False)
    ax.set_axis_off()
    ax.patch.set_visible(False)
    fig.patch.set_visible(False)
    fig.figimage(background, 0, 0, zorder=-1)


#: Font Awesome classes of matplotlib's player -> the SVG path drawn instead, on a 16 x 16
#: box: shapes need no font (U+23EE, U+23F8 and U+23ED are blank in stock Linux fonts).
_ICONS = {
    "fa-minus": "M2 7h12v2H2z",
    "fa-fast-backward": "M15 2 9 8l6 6zM9 2 3 8l6 6zM1 2h2v12H1z",
    "fa-step-backward": "M14 2 6 8l8 6zM2 2h3v12H2z",
    "fa-play fa-flip-horizontal": "M12 2 2 8l10 6z",
    "fa-pause": "M3 2h4v12H3zM9 2h4v12H9z",
    "fa-play": "M4 2l10 6-10 6z",
    "fa-step-forward": "M2 2l8 6-8 6zM11 2h3v12h-3z",
    "fa-fast-forward": "M1 2l6 6-6 6zM7 2l6 6-6 6zM13 2h2v12h-2z",
    "fa-plus": "M2 7h12v2H2zM7 2h2v12H7z",
}


def offline_player(html):
    """matplotlib's HTML player with its icons drawn as inline SVG, not fetched.

    The player's buttons show Font Awesome icons from a CDN, blank where there is no
    network; each becomes a small SVG shape in the button's text colour (no font needed),
    and the stylesheet link goes.

    Parameters
    ----------
    html : str
        A page written by matplotlib's ``HTMLWriter``.

    Returns
    -------
    str

    Examples
    --------
    >>> page = '<link rel="stylesheet" href="https://cdn/fa.css"><i class="fa fa-play"></i>'
    >>> offline_player(page)  # doctest: +NORMALIZE_WHITESPACE
    '<svg aria-hidden="true" width="1em" height="1em" viewBox="0 0 16 16"><path
    fill="currentColor" d="M4 2l10 6-10 6z"/></svg>'
    """
    html = re.sub(r'<link rel="stylesheet"\s+href="https?://[^"]*"\s*/?>\s*', "", html)

    def icon(match):
        path = _ICONS.get(match.group(1).strip(), "")
        return (f'<svg aria-hidden="true" width="1em" height="1em" viewBox="0 0 16 16"><path '
                f'fill="currentColor" d="{path}"/></svg>')  # fmt: skip

    return re.sub(r'<i class="fa ([^"]*)"></i>', icon, html)


def check_writer(path):
    """The matplotlib writer for ``path``'s format, or a `ValueError` that says why not.

    Parameters
    ----------
    path : str or Path
        Ends in ``.gif``, ``.mp4`` or ``.html``.

    Returns
    -------
    str
        The writer's name (`WRITERS`).

    Examples
    --------
    >>> check_writer('arm.gif')
    'pillow'
    """
    path = Path(path)
    if path.suffix not in WRITERS:
        raise ValueError(f"the animation must end in {', '.join(WRITERS)}, got {path}")
    writer = WRITERS[path.suffix]
    if writer != "html" and not animation.writers.is_available(writer):
        raise ValueError(
            f"{path.suffix} needs the {writer} program, which is not installed "
            "(e.g. apt-get install ffmpeg); .gif and .html need nothing more"
        )
    return writer


def save_animation(anim, path, fps=12, progress=None):
    """Write ``anim`` to ``path`` (.gif, .mp4 or .html) with matplotlib's writer for it.

    `check_writer` tells before the work whether the path's format can be written.

    Parameters
    ----------
    anim : matplotlib.animation.FuncAnimation
        From `animate`.
    path : str or Path
    fps : int
        Frames per second.
    progress : callable, optional
        ``progress(done, total)`` after each frame drawn.

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        For another suffix, or ``.mp4`` without the ``ffmpeg`` program.

    Examples
    --------
    >>> import tempfile
    >>> from fismc.systems import case, simulate
    >>> from fismc.manipulator import Manipulator, paper_arm
    >>> run = simulate(case(5, T=0.5))
    >>> anim = animate(run, Manipulator(paper_arm()), frames=3)
    >>> path = save_animation(anim, tempfile.mkdtemp() + '/arm.html')
    >>> path.suffix
    '.html'
    """
    path = Path(path)
    writer = check_writer(path)
    dpi = HTML_DPI if writer == "html" else anim.fig.dpi
    _bake_background(anim, dpi)
    if writer == "pillow":
        _write_gif(anim, path, fps, progress)
        plt.close(anim.fig)
        return path
    if writer == "html":
        movie = animation.HTMLWriter(fps=fps, embed_frames=True)
        movie.frame_format = "jpeg"  # 120 frames at 80 dpi: about 4 MB (PNG at 100: 14 MB)
    else:
        movie = animation.writers[writer](fps=fps)
    # matplotlib's writer, fed frame by frame: FuncAnimation.save would draw each frame
    # twice (once for the screen it has not got)
    frames = anim.frame_indices
    with movie.saving(anim.fig, str(path), dpi):
        for n, k in enumerate(frames, 1):
            anim.draw(k)
            movie.grab_frame()
            if progress is not None:
                progress(n, len(frames))
    if writer == "html":
        path.write_text(offline_player(path.read_text()))
    plt.close(anim.fig)
    return path
