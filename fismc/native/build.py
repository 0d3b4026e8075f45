"""Generated C, compiled once per structure and cached on disk.

`library(name, functions)` generates C for CasADi functions, compiles it into
a shared library and keeps it in the cache folder (``$FISMC_CACHE``, else
``$XDG_CACHE_HOME/fismc``, else ``~/.cache/fismc``) under a name that hashes
the generated code, the fismc and CasADi versions. The library is written to
a temporary file and renamed into place, so two processes building at once
never leave a half-written file; a library that does not load or does not
carry the expected key (corrupt or foreign), or whose bytes differ from the
SHA-256 written beside it when it was built (truncated, bit-flipped, missing), is
rebuilt, never loaded, and so is one where a folder stands in its place or its
checksum's (removed, with a warning). A library is loaded from a private copy, so that
another program rewriting the cached file in place cannot change the code a running
process maps. A read-only cache with everything built is used as it is; one that
cannot be written when something must be built (or a full disk, or a build that fails
with less than `LOW_SPACE` free) leaves the model in CasADi's virtual machine, with one
warning that names the folder, the free space and ``FISMC_CACHE``.
Without a C compiler the CasADi virtual machine runs the same functions, with one
warning; a compiler that fails raises `BuildError` naming the command and the
end of its error output.

Libraries are compiled with ``-O1``, IEEE arithmetic as written: the fused loop
and the blocks it fuses then give the same bits. A library asked for ``fast``
(the public M, H of `fismc.manipulator.Manipulator`, for users' own hot loops)
is compiled for the host's x86-64-v3 level (AVX2, FMA) where the CPU and the
compiler have it, with contracted multiply-adds (round-off differs at the last
bits); its flags are part of its cache key, so a cache shared by machines of
other levels holds one library per level.

`kernel_module()` builds, the same way, the small CPython extension of
``c/kernel.c`` that calls those functions on the caller's buffers
(`fismc.native._binding`), once per Python version.

At over 400 lines it stays whole: code generation, the compiler's call, the cache and
its repair are one path from expressions to a loaded library.
"""

import contextlib
import ctypes
import functools
import hashlib
import importlib.machinery
import importlib.util
import itertools
import os
import platform
import shutil
import signal
import subprocess
import sys
import sysconfig
import tempfile
import warnings
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import casadi as cs

__all__ = ["BuildError", "library", "kernel_module", "cache_folder", "compiler",
           "compile_folder", "recipe", "why_not_compiled", "abandon_builds", "building_folder",
           "run_compiler"]  # fmt: skip


class BuildError(RuntimeError):
    """The C compiler failed on generated code; the message names the command."""


def cache_folder():
    """Where compiled libraries are kept."""
    if os.environ.get("FISMC_CACHE"):
        return Path(os.environ["FISMC_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "fismc"


def compiler():
    """The C compiler to use (``$CC``, else cc or gcc on the PATH), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def _versions():
    try:
        ours = version("fismc")
    except PackageNotFoundError:
        ours = "unknown"
    return f"fismc {ours}, casadi {cs.__version__}"


def _source(name, functions, key, extra):
    """The generated C of ``functions`` and ``extra``, with a ``<name>_key`` function that
    returns ``key``."""
    gen = cs.CodeGenerator(f"{name}.c", {"with_header": False, "casadi_int": "long long int"})
    for fn in functions:
        gen.add(fn)
    with tempfile.TemporaryDirectory() as tmp:
        gen.generate(tmp + os.sep)
        code = Path(tmp, f"{name}.c").read_text()
    return code + extra + f'\nconst char* {name}_key(void) {{ return "{key}"; }}\n'


#: The x86-64-v3 features (/proc/cpuinfo names) a ``fast`` library needs.
_V3 = {"avx", "avx2", "fma", "bmi1", "bmi2", "movbe", "f16c", "xsave"}


@functools.cache
def _flags(fast):
    """The optimisation flags of a library: ``-O1``, or for ``fast`` the host's
    x86-64-v3 build where the CPU has every feature and the compiler takes it."""
    if not fast or platform.machine().lower() not in ("x86_64", "amd64"):
        return ("-O1",)
    try:
        cpu = set(Path("/proc/cpuinfo").read_text().split())
    except OSError:
        return ("-O1",)
    flags = ("-O2", "-march=x86-64-v3")
    if not (_V3 <= cpu and ({"abm", "lzcnt"} & cpu)) or compiler() is None:
        return ("-O1",)
    with tempfile.TemporaryDirectory() as tmp:
        probe = Path(tmp, "probe.c")
        probe.write_text("int probe(void) { return 0; }\n")
        done = subprocess.run([compiler(), *flags, "-c", "-o", str(probe.with_suffix(".o")),
                               str(probe)], capture_output=True)  # fmt: skip
    return flags if done.returncode == 0 else ("-O1",)


#: What this process is building: the compilers it runs and the temporary folders they
#: write in, for `abandon_builds`.
_CHILDREN, _FOLDERS = set(), set()


@contextlib.contextmanager
def building_folder(**kwargs):
    """A temporary folder (``tempfile.mkdtemp``'s ``kwargs``) removed afterwards, and by
    `abandon_builds` if the process must end at once."""
    folder = tempfile.mkdtemp(**kwargs)
    _FOLDERS.add(folder)
    try:
        yield folder
    finally:
        _FOLDERS.discard(folder)
        shutil.rmtree(folder, ignore_errors=True)


def run_compiler(command):
    """``subprocess.run(command, capture_output=True, text=True)``, the compiler in a
    session of its own, so that it and every process it starts (``zig cc`` runs clang)
    end with it: on an exception here (Ctrl-C), and in `abandon_builds`."""
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    _CHILDREN.add(proc)
    try:
        out, err = proc.communicate()
    except BaseException:
        _kill(proc)
        raise
    finally:
        _CHILDREN.discard(proc)
    return subprocess.CompletedProcess(command, proc.returncode, out, err)


def _kill(proc):
    with contextlib.suppress(OSError):
        os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(OSError, subprocess.TimeoutExpired):
        proc.wait(timeout=5)


def abandon_builds():
    """End the compilers this process runs, with their children, and remove the folders
    they wrote in (for a process about to end at once, e.g. on SIGTERM)."""
    for proc in list(_CHILDREN):
        _kill(proc)
    for folder in list(_FOLDERS):
        shutil.rmtree(folder, ignore_errors=True)


def _compile(code, target, flags=("-O1",)):
    """Compile ``code`` into ``target`` through a temporary file renamed into place
    (``flags``: optimisation, include folders, definitions)."""
    cc = compiler()
    target.parent.mkdir(parents=True, exist_ok=True)
    with building_folder(dir=target.parent, prefix=".build-") as tmp:
        source = Path(tmp, target.stem + ".c")
        source.write_text(code)
        out = Path(tmp, target.name)
        command = [cc, *flags, "-shared", "-fPIC", "-o", str(out), str(source), "-lm"]
        if sys.platform == "darwin":
            command.insert(-1, "-undefined dynamic_lookup")
        done = run_compiler(command)
        if done.returncode != 0:
            tail = "\n".join(done.stderr.strip().splitlines()[-12:])
            raise BuildError(f"{' '.join(command)} failed ({done.returncode}):\n{tail}")
        summed = _checksum_path(out)
        summed.write_text(_digest(out))
        os.replace(summed, _checksum_path(target))
        os.replace(out, target)


def _checksum_path(path):
    """Where the SHA-256 of a cached library is kept, written when it was built."""
    return path.with_name(path.name + ".sha256")


def _digest(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _intact(path, original):
    """Whether ``path`` (a link to the cached ``original``) holds the bytes its checksum
    says: a truncated or bit-flipped library is never loaded."""
    try:
        return _checksum_path(original).read_text().strip() == _digest(path)
    except OSError:
        return False


@contextlib.contextmanager
def _own_name(path):
    """A private copy of ``path`` under a name of its own, removed afterwards (the loaded
    library stays mapped).

    ``dlopen`` hands back a library it has already opened by the same name, so a library
    rebuilt in place after a bad one would otherwise never be seen; and a copy, unlike a
    hard link, has pages of its own, so that another program rewriting the cached file in
    place cannot change the code this process runs (with a link it died of SIGBUS). In a
    cache that cannot be written (a read-only mount) the copy is in a temporary folder.
    """
    link = path.with_name(f".{path.name}.{os.getpid()}.{next(_COUNTER)}{path.suffix}")
    private = None
    try:
        shutil.copyfile(path, link)
    except OSError:
        link.unlink(missing_ok=True)
        private = tempfile.mkdtemp(prefix="fismc-")
        link = Path(private, link.name)
        shutil.copyfile(path, link)
    try:
        yield link
    finally:
        link.unlink(missing_ok=True)
        if private is not None:
            shutil.rmtree(private, ignore_errors=True)


def _load(path, name, key):
    """The loaded library at ``path`` if it is intact and carries ``key``, else None."""
    with _own_name(path) as link:
        if not _intact(link, path):
            return None
        try:
            lib = ctypes.CDLL(str(link))
            get = getattr(lib, f"{name}_key")
        except (OSError, AttributeError):
            return None
    get.restype = ctypes.c_char_p
    return lib if get() == key.encode() else None


_WARNED = []
_COUNTER = itertools.count()


def _no_compiled_code(message):
    """Warn, once, that (part of) the model runs in CasADi's virtual machine, and why."""
    if not _WARNED:
        warnings.warn(message, RuntimeWarning, stacklevel=5)
        _WARNED.append(True)
    _REASON[:] = [message]


_REASON = []


def why_not_compiled():
    """Why the last library that was asked for runs in CasADi's virtual machine: no C
    compiler, a cache that cannot be written, a full disk (the warning's text)."""
    return _REASON[0] if _REASON else _NO_COMPILER


def _repair(path):
    """Remove a folder where a cached file belongs (nothing of fismc's makes one there),
    saying so; True if there was one."""
    if not path.is_dir() or path.is_symlink():
        return False
    warnings.warn(f"{path} is a folder where a cached file belongs: removed, to be rebuilt",
                  RuntimeWarning, stacklevel=4)  # fmt: skip
    shutil.rmtree(path, ignore_errors=True)
    return True


#: Free space in the cache folder below which a failed build is taken for a full disk.
LOW_SPACE = 64 * 2**20


_NO_COMPILER = (
    "no C compiler found (cc, gcc or $CC): the model runs in CasADi's virtual machine, "
    "with the same results, more slowly"
)


def library(name, functions, extra="", fast=False, prepare=None):
    """A loaded shared library of ``functions`` (CasADi), built once and cached.

    Parameters
    ----------
    name : str
        The library's base name, e.g. ``"fismc_dynamics_m6_..."``.
    functions : list of casadi.Function
    extra : str
        C code appended to the generated code (it may call the functions).
    fast : bool
        Compile for the host's x86-64-v3 level where it has one (module docstring).
    prepare : callable, optional
        ``casadi.Function -> casadi.Function``, applied to each function before its
        code is generated (e.g. common-subexpression elimination). The cache key is
        that of ``functions``, so a library found in the cache costs no preparation.

    Returns
    -------
    ctypes.CDLL or None
        None where no C compiler exists: call the CasADi functions instead
        (a warning says so, once).
    """
    flags = _flags(fast)
    text = _versions() + " ".join(flags) + "\n".join(f.serialize() for f in functions) + extra
    key = _key(text)
    path = cache_folder() / f"{name}-{key}.so"

    def build():
        _warn_cost(name, functions)
        prepared = functions if prepare is None else [prepare(fn) for fn in functions]
        _compile(_source(name, prepared, key, extra), path, flags)

    lib = _load_or_build(name, path, lambda: _load(path, name, key), build)
    if lib is not None:  # how to load it again, in another process (`recipe`)
        lib.fismc_recipe = (name, list(functions), extra, fast, prepare)
    return lib


def recipe(lib):
    """What `library` was called with to give ``lib``: ``library(*recipe(lib))`` loads it
    in another process (a Dask worker) from the cache, or builds it there; None for None."""
    return None if lib is None else lib.fismc_recipe


#: Straight-line code of more operations than this gets a warning of its cost before
#: it is compiled: an arm's model loops over links above `UNROLLED_JOINTS` joints, but
#: the blocks that solve with ``M`` (Cholesky, m^3 / 6 operations) and a fused loop
#: stay straight-line, so they reach it at about m = 30 joints.
LARGE_CODE = 300_000

#: Operations per second gcc compiles at -O1 on straight-line CasADi code (80,000 of them
#: in 15 s on a 2-core machine); it slows down as the code grows.
_COMPILE_RATE = 5000.0


def _warn_cost(name, functions):
    """Say, before it starts, what compiling ``functions`` will cost when it is large."""
    operations = sum(fn.n_instructions() for fn in functions)
    if operations > LARGE_CODE:
        minutes = operations / _COMPILE_RATE / 60
        warnings.warn(
            f"{name} is {operations:,} operations of straight-line C: compiling it takes "
            f"{minutes:.0f} min or more and gigabytes of memory (fismc.native.build.LARGE_CODE "
            f"= {LARGE_CODE:,})",
            RuntimeWarning,
            stacklevel=4,
        )


def _key(text):
    """The cache key of a file made from ``text``."""
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def _load_or_build(name, path, load, build, missing=lambda: None):
    """``load()`` of the cached file at ``path``, built by ``build()`` first where the cache
    holds none that loads (a corrupt or foreign one is rebuilt, not trusted).

    Returns None, with one warning, where it cannot be built: no C compiler, or what
    ``missing()`` names (a message; None where nothing is missing).
    """
    repaired = any([_repair(path), _repair(_checksum_path(path))])
    found = load() if path.exists() else None
    if found is not None:
        return found
    why = _NO_COMPILER if compiler() is None else missing()
    if why is not None:
        _no_compiled_code(why)
        return None
    damaged = " (the cached copy was damaged)" if repaired or path.exists() else ""
    print(f"fismc: compiling {name} (once, into {cache_folder()}){damaged}", file=sys.stderr)
    try:
        build()
    except (OSError, BuildError) as exc:  # a cache that cannot be written, or a full disk
        free = _free_space(path.parent)
        if isinstance(exc, BuildError) and free >= LOW_SPACE and "No space" not in str(exc):
            raise
        room = "" if free >= LOW_SPACE else f", {free / 2**20:.1f} MiB free"
        _no_compiled_code(
            f"the compiled-code cache {cache_folder()} cannot be written ({exc}{room}): the "
            "model runs in CasADi's virtual machine, with the same results, more slowly; set "
            "FISMC_CACHE to a writable folder with room to compile it"
        )
        return None
    found = load()
    if found is None:
        raise BuildError(f"{path} was built but does not load or carries another key")
    return found


def _free_space(folder):
    """Bytes free where ``folder`` (or its nearest existing parent) lies."""
    folder = Path(folder)
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    try:
        return shutil.disk_usage(folder).free
    except OSError:
        return 0


_KERNEL_SOURCE = Path(__file__).parent / "c" / "kernel.c"


@functools.cache
def kernel_module():
    """The ``fismc_kernel`` extension (``c/kernel.c``), built once per Python and cached.

    Returns
    -------
    module or None
        None where no C compiler or no ``Python.h`` exists (a warning says so, once):
        the functions then run in CasADi's virtual machine.
    """
    code = _KERNEL_SOURCE.read_text()
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    key = _key(_versions() + sys.version + suffix + code)
    path = cache_folder() / f"fismc_kernel-{key}{suffix}"
    include = sysconfig.get_paths()["include"]

    def missing():
        if Path(include, "Python.h").exists():
            return None
        return (f"no Python.h in {include} (install the Python development headers): the "
                "blocks and the arm's methods run in CasADi's virtual machine, with the same "
                "results, more slowly (a fused loop stays compiled)")  # fmt: skip

    flags = ("-O2", f"-I{include}", f'-DFISMC_KERNEL_KEY="{key}"')
    return _load_or_build("fismc_kernel", path, lambda: _import(path, key),
                          lambda: _compile(code, path, flags), missing)  # fmt: skip


def _import(path, key):
    """The extension module at ``path`` if it is intact, imports and carries ``key``, else
    None."""
    with _own_name(path) as link:
        if not _intact(link, path):
            return None
        spec = importlib.util.spec_from_file_location("fismc_kernel", link)
        try:
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
        except ImportError:
            return None
    return module if getattr(module, "key", None) == key else None


def compile_folder(sources, files, target, prefix, salt, kind):
    """``target``, a copy of what ``prefix -I sources -o OUT files -lm`` makes of the C
    ``files`` of the folder ``sources``, built once per content: kept in the cache folder
    (``kind/``) under the SHA-256 of every file of the folder and of ``salt`` (what else
    decides the output: the compiler, its version, its flags).

    Raises
    ------
    RuntimeError
        If the compiler fails, with the command and its last lines of errors.
    """
    sources = Path(sources)
    digest = hashlib.sha256(salt.encode())
    for name in sorted(p.name for p in sources.iterdir()):
        digest.update(name.encode() + b"\0" + (sources / name).read_bytes())
    suffix = Path(target).suffix
    cached = cache_folder() / kind / f"{Path(target).stem}-{digest.hexdigest()[:20]}{suffix}"
    if not cached.exists():
        cached.parent.mkdir(parents=True, exist_ok=True)
        with building_folder(dir=cached.parent, prefix=".build-") as tmp:
            out = Path(tmp, cached.name)
            command = [*prefix, "-I", str(sources), "-o", str(out),
                       *(str(sources / name) for name in files), "-lm"]  # fmt: skip
            done = run_compiler(command)
            if done.returncode != 0:
                tail = "\n".join(done.stderr.strip().splitlines()[-12:])
                raise RuntimeError(f"{' '.join(command)} failed ({done.returncode}):\n{tail}")
            os.replace(out, cached)
    shutil.copyfile(cached, target)
    return Path(target)
