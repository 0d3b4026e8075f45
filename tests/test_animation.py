"""The 3-D animation: its frames, its tubes at the model's kinematics, its writers."""

import re

import numpy as np
import pytest
from matplotlib import animation as mpl_animation

from fismc.cli import main
from fismc.reproduction.animation import animate, arm_segments, save_animation
from fismc.systems import case, simulate


@pytest.fixture(scope="module")
def short_run():
    return simulate(case(5, T=3.0))


def test_frame_count_and_the_tubes_of_frame_0_at_the_forward_kinematics(paper, short_run):
    anim = animate(short_run, paper, frames=7)
    assert len(anim.frame_indices) == 7 and anim.frame_indices[0] == 0
    assert anim.frame_indices[-1] == short_run.time.size - 1
    theta0 = short_run.outputs[[short_run.output_labels.index(f"theta[{i}]") for i in range(6)], 0]
    R, o = paper.frames(theta0)
    drawn = np.array([np.array(tube.get_data_3d()).T for tube in anim.tubes])  # (n, 2, 3)
    ends = drawn.reshape(-1, 3)
    # every frame origin o_1 ... o_6 is an end of a drawn tube (conventions §3 ownership)
    for i in range(6):
        assert np.min(np.linalg.norm(ends - o[i], axis=1)) < 1e-12, i
    # and the tool tube ends 0.3 m along z_6 from o_6
    np.testing.assert_allclose(drawn[-1, 1], o[5] + 0.3 * R[5][:, 2], atol=1e-12)
    np.testing.assert_allclose(drawn, arm_segments(paper, theta0), atol=0)


def test_a_gif_has_its_frames_and_the_usual_permissions(paper, short_run, tmp_path):
    from PIL import Image, ImageSequence

    path = save_animation(animate(short_run, paper, frames=4), tmp_path / "arm.gif")
    assert len(list(ImageSequence.Iterator(Image.open(path)))) == 4


def test_html_is_one_self_contained_page_that_needs_no_network(paper, short_run, tmp_path):
    path = save_animation(animate(short_run, paper, frames=3), tmp_path / "arm.html")
    text = path.read_text()  # matplotlib's HTMLWriter: a player fragment, frames inside
    assert "<script" in text and text.count("data:image/jpeg;base64") == 3
    assert re.findall(r"https?://", text) == []  # the player's icons are not fetched
    # the nine buttons' icons are SVG shapes, drawn with no font (the glyphs U+23EE,
    # U+23F8, U+23ED are blank in stock Linux fonts), every one with a shape
    icons = re.findall(r'<svg aria-hidden="true"[^>]*><path fill="currentColor" d="([^"]+)"/>',
                       text)  # fmt: skip
    assert '<i class="fa' not in text and len(icons) == 9 and all(icons)
    assert "M3 2h4v12H3zM9 2h4v12H9z" in icons and "M4 2l10 6-10 6z" in icons  # pause, play
    assert not re.search("[\u23e9-\u23fa]", text)


@pytest.mark.slow
def test_a_30_s_page_of_the_default_120_frames_stays_under_5_mb(paper, tmp_path):
    run = simulate(case(5, T=30.0))
    path = save_animation(animate(run, paper), tmp_path / "arm.html")
    assert path.read_text().count("data:image/jpeg;base64") == 120
    assert path.stat().st_size < 5e6


def test_a_frame_over_the_baked_background_is_the_full_drawing(paper, short_run):
    """What no frame moves is drawn once into an image behind the figure. A frame over it
    differs from a full drawing only where a moving artist meets a still one (which of
    the two is in front may differ); everywhere else, pixel for pixel."""
    from fismc.reproduction.animation import _bake_background

    anim = animate(short_run, paper, frames=4)
    fig, k = anim.fig, anim.frame_indices[2]

    def pixels():
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba()).astype(int)

    fig.set_dpi(80)
    anim.draw(k)
    full = pixels()
    for artist in anim.moving:
        artist.set_visible(False)
    still = pixels()
    for artist in anim.moving:
        artist.set_visible(True)
    _bake_background(anim, 80)
    anim.draw(k)
    baked = pixels()
    # a moving artist shows there in one drawing or the other (in front or not)
    moved = np.any(full != still, axis=2) | np.any(baked != still, axis=2)
    blank = np.all(still == still[0, 0], axis=2)  # nothing still is drawn there
    differ = np.any(baked != full, axis=2)
    assert differ.sum() < 0.01 * differ.size and not differ[~moved | blank].any()


def test_the_current_s_label_sits_clear_of_the_axis_labels(paper, short_run):
    anim = animate(short_run, paper, frames=2)
    fig = anim.fig
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    label = next(t for t in ax.texts if t.get_text().startswith("arrow: current"))
    box = label.get_window_extent(renderer)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        assert not box.overlaps(axis.label.get_window_extent(renderer)), axis.label.get_text()


def test_mp4_without_ffmpeg_says_so_before_the_run(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(mpl_animation.writers, "is_available", lambda name: False)
    with pytest.raises(SystemExit) as info:
        main(["animate", "--case", "5", "--out", str(tmp_path / "arm.mp4")])
    assert info.value.code == 2
    assert "needs the ffmpeg program" in capsys.readouterr().err


def test_cli_writes_a_gif_readable_by_others(tmp_path):
    import os
    import stat

    out = tmp_path / "case1.gif"
    argv = ["animate", "--case", "1", "--horizon", "2", "--frames", "3", "--out", str(out)]
    assert main(argv) == 0
    assert out.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~umask  # not mkstemp's 0600
