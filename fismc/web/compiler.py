"""The WebAssembly compiler of the web page: ``zig cc`` for ``wasm32-wasi``, built once per
source and cached.

``zig`` comes with the ``[web]`` extra (the ``ziglang`` package of the package index,
which bundles clang and a libc for wasm32), or from ``PATH``. A module is kept in the
cache folder of the native libraries (`fismc.native.build.cache_folder`) under the
SHA-256 of its sources, the compiler's version and the flags, so a page rebuilt with an
unchanged model compiles nothing.
"""

import functools
import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

from ..native.build import compile_folder

__all__ = ["WEB_SOURCES", "FLAGS", "INSTALL_HINT", "zig", "zig_version", "compile_wasm"]

#: The page's C driver (``c/web.c``), compiled with the model and our FMU core.
WEB_SOURCES = Path(__file__).parent / "c"
#: ``zig cc`` flags: a WASI reactor (no ``main``; the page calls its exports), small code
#: (-Os: 370 kB for case 5, and faster in Chromium than -O2 there).
FLAGS = ("-target", "wasm32-wasi", "-Os", "-mexec-model=reactor", "-s")
#: What a user without the compiler is told.
INSTALL_HINT = ("fismc web compiles the model to WebAssembly with zig: install it with "
                "pip install 'fismc[web]' (the ziglang package), or put zig on PATH")  # fmt: skip


@functools.cache
def zig():
    """The command that runs ``zig`` (a list), or None where there is none."""
    if importlib.util.find_spec("ziglang") is not None:
        return [sys.executable, "-m", "ziglang"]
    found = shutil.which("zig")
    return [found] if found else None


@functools.cache
def zig_version():
    """``zig version``'s answer."""
    command = _command()
    return subprocess.run([*command, "version"], capture_output=True, text=True,
                          check=True).stdout.strip()  # fmt: skip


def _command():
    command = zig()
    if command is None:
        raise RuntimeError(INSTALL_HINT)
    return command


def compile_wasm(sources, files, target):
    """Compile ``files`` of the folder ``sources`` into the WebAssembly module ``target``.

    Parameters
    ----------
    sources : Path
        The folder of the C files and their headers.
    files : list of str
        The C files to compile, in ``sources``.
    target : Path
        The ``.wasm`` file to write (a copy of the cached module).

    Raises
    ------
    RuntimeError
        Without zig (the message says what to install), or if it fails (with its last
        lines of errors).
    """
    command = [*_command(), "cc", *FLAGS]
    return compile_folder(sources, files, target, command, " ".join((zig_version(), *FLAGS)),
                          "web")  # fmt: skip
