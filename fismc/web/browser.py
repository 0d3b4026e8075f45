"""Headless Chromium for the page's tests and benchmark: the system's browser (Debian's
``chromium``), driven through playwright (whose own browser is a download that a closed
network refuses), with the flags that keep it from calling home."""

import shutil

__all__ = ["FLAGS", "NO_CHROMIUM", "chromium", "launch"]

#: Headless, and none of Chromium's own connections (updates, sync, field trials).
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update",
         "--disable-sync")  # fmt: skip
#: What to do without one.
NO_CHROMIUM = "no Chromium on PATH (Debian: apt-get install chromium, as .ci/run does)"


def chromium():
    """The path of the system's Chromium, or None."""
    return next(filter(None, map(shutil.which, ("chromium", "chromium-browser",
                                                "google-chrome"))), None)  # fmt: skip


def launch(playwright):
    """A headless Chromium of ``playwright`` (``sync_playwright()``'s), the system's own.

    Raises
    ------
    RuntimeError
        Where there is none (`NO_CHROMIUM`).
    """
    path = chromium()
    if path is None:
        raise RuntimeError(NO_CHROMIUM)
    return playwright.chromium.launch(executable_path=path, args=list(FLAGS))
