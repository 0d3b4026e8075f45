"""Output folders and files written whole or not at all, never over a user's own (private:
the commands and the exports write through it).

`OutputFolder` writes a run's files into a temporary sibling folder and
renames it into place only when everything, a ``manifest.json`` last, is
written: a run that fails or is killed at any point leaves the folder as it
was. The manifest records the fismc version, the settings, the start and end
times and every file with its size; `is_complete` checks a folder against it.
An existing folder is replaced only if its manifest says fismc wrote it; a
non-empty folder of anyone else's is refused unless ``force``, and the folder you
are in (or one holding it) always. A run killed between the two renames that
publish it leaves the old results as ``.D.replaced-PID``: the next run on ``D``
puts them back where ``D`` is missing and removes them where it is not, and removes
the ``.D.partial-PID-*`` folders of runs that were killed.
`check_output_file` and `write_file` do the same for a single file; `write_rows` writes
the studies' ``results.csv`` (a header, then a row per run, floats to 6 digits). A full disk, a
quota or a read-only file system (`DISK_ERRORS`) is reported with the path and the
room left, and leaves no temporary file or folder behind.
"""

import csv
import errno
import json
import os
import shutil
import tempfile
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from .native.build import abandon_builds

__all__ = ["OutputFolder", "is_complete", "check_output_file", "write_file", "write_rows",
           "MANIFEST", "remove_unfinished", "DISK_ERRORS", "named_disk_error"]  # fmt: skip

#: The ``errno`` of a write that failed for the disk, not for the data.
DISK_ERRORS = (errno.ENOSPC, errno.EDQUOT, errno.EROFS)


def named_disk_error(exc, path):
    """``exc`` as an `OSError` that names ``path`` and the room left, where it is one of
    `DISK_ERRORS`.

    Parameters
    ----------
    exc : BaseException
        What a write raised.
    path : str or Path
        What was being written.

    Returns
    -------
    OSError or None
        None where ``exc`` is not a disk error (it is raised as it is).

    Examples
    --------
    >>> err = named_disk_error(OSError(errno.ENOSPC, "No space left on device"), "/tmp/x.ssp")
    >>> str(err).startswith("[Errno 28] cannot write /tmp/x.ssp: No space left on device (")
    True
    """
    if not isinstance(exc, OSError) or exc.errno not in DISK_ERRORS:
        return None
    folder = Path(path).parent
    try:
        room = f"{shutil.disk_usage(folder).free / 2**20:.1f} MiB free in {folder}"
    except OSError:
        room = f"{folder} not readable"
    return OSError(exc.errno, f"cannot write {path}: {os.strerror(exc.errno)} ({room})")


MANIFEST = "manifest.json"

#: The temporary folders and files of this process's outputs being written.
_UNFINISHED = set()


def remove_unfinished():
    """Remove the temporary folders and files of the outputs this process is writing (for
    a process about to end at once, e.g. on SIGTERM).

    Examples
    --------
    >>> remove_unfinished()  # nothing being written: nothing to do
    """
    abandon_builds()  # the compilers and their folders
    for path in list(_UNFINISHED):
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
    _UNFINISHED.clear()


def _fismc_version():
    try:
        return version("fismc")
    except PackageNotFoundError:
        return "unknown"


#: The room an output needs before any work starts, bytes: a full disk is refused before
#: a long run, not after it.
MIN_FREE = 2**20


def _writable_parent(path):
    """`ValueError` unless the folder that would hold ``path`` can be written, and an
    `OSError` naming it where its disk has less than `MIN_FREE` left."""
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    try:  # a real file, since permission bits say nothing to root
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        named = named_disk_error(exc, path)
        if named is not None:
            raise named from None
        raise ValueError(f"cannot write into {parent}/: {exc.strerror or exc}") from None
    if shutil.disk_usage(parent).free < MIN_FREE:
        raise named_disk_error(OSError(errno.ENOSPC, "no space"), path)


def _manifest(folder):
    try:
        data = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("writer") == "fismc" else None


def is_complete(folder):
    """Whether ``folder`` holds a fismc manifest and every file it lists, at its size.

    Parameters
    ----------
    folder : str or Path

    Returns
    -------
    bool

    Examples
    --------
    >>> import tempfile
    >>> is_complete(tempfile.mkdtemp())  # an empty folder has no manifest
    False
    """
    folder = Path(folder)
    data = _manifest(folder)
    if data is None or not isinstance(data.get("files"), dict):
        return False
    for name, size in data["files"].items():
        path = folder / name
        if not path.is_file() or path.stat().st_size != size:
            return False
    return True


class OutputFolder:
    """Write into a temporary sibling of ``target``, then rename it into place.

    Parameters
    ----------
    target : str or Path
        The folder the run's files go to.
    command : str
        What wrote it, for the manifest (e.g. ``"reproduce"``).
    settings : dict
        The run's settings (JSON-able), for the manifest.
    force : bool
        Replace a non-empty folder that fismc did not write.

    Raises
    ------
    ValueError
        At construction, before any work: ``target`` is a file, a non-empty
        folder without a fismc manifest (and not ``force``), or in a folder
        that cannot be written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "out"
    >>> with OutputFolder(target, "example", {"T": 1.0}) as folder:
    ...     _ = (folder / "table.csv").write_text("a,b\\n1,2\\n")
    >>> sorted(p.name for p in target.iterdir()), is_complete(target)
    (['manifest.json', 'table.csv'], True)
    """

    def __init__(self, target, command, settings, force=False):
        self.target = Path(target)
        self.command, self.settings = command, dict(settings)
        here = Path.cwd().resolve()
        if self.target.resolve() in (here, *here.parents):
            raise ValueError(f"{target} is the folder you are in (or holds it): choose a "
                             "folder of its own, e.g. --out results")  # fmt: skip
        self.target = self.target.resolve().parent / self.target.name
        _recover(self.target)
        if self.target.exists() and not self.target.is_dir():
            raise ValueError(f"{self.target} exists and is not a folder")
        if self.target.is_dir() and any(self.target.iterdir()):
            if _manifest(self.target) is None and not force:
                raise ValueError(
                    f"{self.target}/ is not empty and was not written by fismc (no "
                    f"{MANIFEST}); choose another folder or pass --force to replace it"
                )
        _writable_parent(self.target)
        self.temporary = None

    def __enter__(self):
        self.target.parent.mkdir(parents=True, exist_ok=True)
        self.started = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        self.temporary = Path(
            tempfile.mkdtemp(
                prefix=f".{self.target.name}.partial-{os.getpid()}-", dir=self.target.parent
            )
        )
        os.chmod(self.temporary, 0o777 & ~_umask())  # as mkdir would make it, not mkdtemp's 0700
        _UNFINISHED.add(self.temporary)
        return self.temporary

    def __exit__(self, kind, exc, tb):
        _UNFINISHED.discard(self.temporary)
        if kind is not None:
            shutil.rmtree(self.temporary, ignore_errors=True)
            named = named_disk_error(exc, self.target)
            if named is not None:
                raise named from exc
            return False
        try:
            self._publish()
        except OSError as failed:
            shutil.rmtree(self.temporary, ignore_errors=True)
            named = named_disk_error(failed, self.target)
            if named is None:
                raise
            raise named from failed
        return False

    def _publish(self):
        """The manifest written last, then the folder renamed into place."""
        files = {
            p.relative_to(self.temporary).as_posix(): p.stat().st_size
            for p in sorted(self.temporary.rglob("*"))
            if p.is_file()
        }
        manifest = {
            "writer": "fismc",
            "version": _fismc_version(),
            "command": self.command,
            "settings": self.settings,
            "started": self.started,
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "files": files,
        }
        (self.temporary / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
        old = None
        if self.target.exists():
            old = self.target.with_name(f".{self.target.name}.replaced-{os.getpid()}")
            os.replace(self.target, old)
        os.replace(self.temporary, self.target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def _recover(target):
    """Put back, or remove, what a run killed while publishing ``target`` left beside it."""
    if not target.parent.is_dir():
        return
    for leftover in sorted(target.parent.glob(f".{target.name}.*-*")):
        kind, _, rest = leftover.name[len(target.name) + 2 :].partition("-")
        pid = rest.partition("-")[0]
        if kind not in ("replaced", "partial") or not pid.isdigit() or _alive(int(pid)):
            continue
        if kind == "replaced" and not target.exists():
            os.replace(leftover, target)  # the old results, complete: killed between renames
        else:
            shutil.rmtree(leftover, ignore_errors=True)


def check_output_file(path, suffixes, force=False):
    """`ValueError`, before any work, unless ``path`` may be written.

    It must end in one of ``suffixes``, not be a folder, not exist unless
    ``force``, and lie in a folder that can be written.

    Parameters
    ----------
    path : str or Path
    suffixes : tuple of str
        E.g. ``(".csv", ".npz")``.
    force : bool
        Allow replacing an existing file.

    Returns
    -------
    Path

    Examples
    --------
    >>> import tempfile
    >>> check_output_file(tempfile.mkdtemp() + '/run.csv', ('.csv', '.npz')).suffix
    '.csv'
    """
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{path} is a folder; give a file name")
    if path.suffix not in suffixes:
        raise ValueError(f"the output must end in {' or '.join(suffixes)}, got {path}")
    if path.exists() and not force:
        raise ValueError(f"{path} exists; pass --force to replace it")
    _writable_parent(path)
    return path


def write_file(path, write):
    """Call ``write(temporary_path)``, then rename the result to ``path`` (atomic).

    Parameters
    ----------
    path : str or Path
        The file to write; its folder is made if needed.
    write : callable
        ``write(temporary_path)`` writes the content.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> target = Path(tempfile.mkdtemp()) / 'note.txt'
    >>> written = write_file(target, lambda tmp: Path(tmp).write_text('done'))
    >>> target.read_text()
    'done'
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix,
                                        dir=path.parent)  # fmt: skip
    except OSError as exc:
        named = named_disk_error(exc, path)
        if named is None:
            raise
        raise named from exc
    os.close(handle)
    _UNFINISHED.add(Path(name))
    try:
        write(Path(name))
        os.chmod(name, 0o666 & ~_umask())  # as open() would make it, not mkstemp's 0600
        os.replace(name, path)
    except BaseException as exc:
        Path(name).unlink(missing_ok=True)
        named = named_disk_error(exc, path)
        if named is None:
            raise
        raise named from exc
    finally:
        _UNFINISHED.discard(Path(name))


def _umask():
    """The process's umask (read by setting it, then put back)."""
    umask = os.umask(0)
    os.umask(umask)
    return umask


def write_rows(path, columns, rows):
    """Write ``rows`` (dicts with every name of ``columns``) as CSV to ``path``.

    Parameters
    ----------
    path : str or Path
    columns : sequence of str
        The header, and the order of each row's values.
    rows : iterable of dict
        Floats are written to 6 significant digits.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "r.csv"
    >>> write_rows(path, ["run", "E_t"], [{"run": 0, "E_t": 0.0123456789}])
    >>> path.read_text()
    'run,E_t\\n0,0.0123457\\n'
    """
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(columns)
        for row in rows:
            w.writerow([f"{v:.6g}" if isinstance(v, float) else v for v in
                        (row[c] for c in columns)])  # fmt: skip
