"""The 3-D animation: its frames, its tubes at the model's kinematics, its writers."""

import numpy as np
import pytest
from matplotlib import animation as mpl_animation

from fismc.analysis.animation import animate, arm_segments, save_animation
from fismc.cli import main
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


def test_html_is_one_self_contained_page(paper, short_run, tmp_path):
    path = save_animation(animate(short_run, paper, frames=3), tmp_path / "arm.html")
    text = path.read_text()  # matplotlib's HTMLWriter: a player fragment, frames inside
    assert "<script" in text and text.count("data:image/png;base64") == 3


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
