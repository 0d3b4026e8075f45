"""The WebAssembly compiler of the web page: ``zig cc`` for ``wasm32-wasi``, built once per
source and cached.

``zig`` comes with the ``[web]`` extra (the ``ziglang`` package of the package index,
which bundles clang and a libc for wasm32), or from ``PATH``. A module is kept in the
cache folder of the native libraries (`fismc.native.build.cache_folder`) under the
SHA-256 of its sources, the compiler's version and the flags, so a page rebuilt with an
unchanged model compiles nothing.
"""

import functools
import hashlib
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from ..native.build import cache_folder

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
    command = _command()
    sources = Path(sources)
    digest = hashlib.sha256(" ".join((zig_version(), *FLAGS)).encode())
    for name in sorted(p.name for p in sources.iterdir()):
        digest.update(name.encode() + b"\0" + (sources / name).read_bytes())
    cached = cache_folder() / "web" / f"{Path(target).stem}-{digest.hexdigest()[:20]}.wasm"
    if not cached.exists():
        cached.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=cached.parent, prefix=".build-") as tmp:
            out = Path(tmp, cached.name)
            run = [*command, "cc", *FLAGS, "-I", str(sources), "-o", str(out),
                   *(str(sources / f) for f in files), "-lm"]  # fmt: skip
            done = subprocess.run(run, capture_output=True, text=True)
            if done.returncode != 0:
                tail = "\n".join(done.stderr.strip().splitlines()[-12:])
                raise RuntimeError(f"{' '.join(run)} failed ({done.returncode}):\n{tail}")
            os.replace(out, cached)
    shutil.copyfile(cached, target)
    return Path(target)
