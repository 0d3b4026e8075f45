"""Wall time and size of ``fismc animate``'s work: 120 frames of a 30-s run of case 5.

Prints, measured in this process: the time to write the HTML page and the GIF (issue 26
target: <= 10 s for 120 frames on 2 cores; the page <= 5 MB for 30 s), and as the
baseline what the same 120 frames cost drawn whole, as matplotlib's own
``FuncAnimation.save`` draws them (twice a frame, every tick label each time).

Run: ``python benchmarks/animation.py``.
"""

import io
import os
import tempfile
import time
from pathlib import Path

from fismc.manipulator import Manipulator, paper_arm
from fismc.reproduction.animation import HTML_DPI, animate, save_animation
from fismc.systems import case, simulate


def main():
    arm = Manipulator(paper_arm())
    run = simulate(case(5, arm=arm, T=30.0))
    anim = animate(run, arm, frames=120)
    start = time.perf_counter()
    for k in anim.frame_indices:  # the baseline: each frame drawn whole, twice
        anim.draw(k)
        anim.fig.canvas.draw()
        anim.fig.savefig(io.BytesIO(), format="jpeg", dpi=HTML_DPI)
    whole = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as tmp:
        for suffix in (".html", ".gif"):
            path = Path(tmp, f"arm{suffix}")
            start = time.perf_counter()
            save_animation(animate(run, arm, frames=120), path)
            wall = time.perf_counter() - start
            print(f"{suffix[1:]:4s}: 120 frames in {wall:5.1f} s (target <= 10 s), "
                  f"{os.path.getsize(path) / 1e6:.2f} MB")  # fmt: skip
            if suffix == ".html":
                print(f"      {whole / wall:.1f}x faster than drawing each frame whole "
                      f"({whole:.1f} s)")  # fmt: skip


if __name__ == "__main__":
    main()
