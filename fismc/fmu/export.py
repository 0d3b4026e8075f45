"""Export a fismc block or case as an FMU that carries its own compiled model (no Python).

The FMU holds ``modelDescription.xml``, ``sources/`` (the model generated from
CasADi, our FMI wrapper ``fmu/c`` and the FMI headers of the installed fmpy),
``binaries/linux64/<identifier>.so`` compiled from those sources (it links only
libc and libm) and ``documentation/index.html``. It is FMI 2.0 (or 3.0), Model
Exchange and Co-Simulation in one file by default; co-simulation integrates with fixed
RK4 substeps of the parameter ``step``.
"""

import hashlib
import html
import inspect
import re
import shutil
import tempfile
import uuid
import zipfile
from pathlib import Path

import numpy as np

from .._files import write_file
from ..native.build import compile_folder, compiler
from ._description import build_description, model_description, source_files
from ._sources import C_SOURCES, fmu_model, write_sources
from .blocks import EXPORTABLE, build_block

__all__ = ["export_fmu", "KINDS", "compile_sources"]

#: ``--kind`` -> the FMI kinds in the FMU.
KINDS = {"both": ("me", "cs"), "me": ("me",), "cs": ("cs",)}
#: The FMI headers each version's sources need (from the installed fmpy).
_HEADERS = {"2": ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
            "3": ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}  # fmt: skip
#: The compiler's flags (`compile_sources`).
_FLAGS = ("-O1", "-shared", "-fPIC")
#: The token written into the sources before the token is known (`_token`).
_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"
#: Where the binary goes, by version.
_PLATFORM = {"2": "linux64", "3": "x86_64-linux"}


def _fmi_headers():
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def compile_sources(sources, target, fmi="2"):
    """Compile the FMU's ``sources/`` into the shared library ``target`` with cc.

    The command is the one the FMI page of the documentation (docs/fmi.md) gives:
    ``cc -O1 -shared -fPIC -I sources -o target sources/model.c sources/fismc_core.c
    sources/fmi2.c -lm`` (``fmi3.c`` for FMI 3.0). The library is kept in the cache
    folder of the native ones (``fmu/``) under the SHA-256 of the sources, the compiler
    and the flags: the same model exported again is not compiled again.
    """
    cc = compiler()
    if cc is None:
        raise RuntimeError("exporting an FMU needs a C compiler (cc, gcc or $CC): none found")
    return compile_folder(sources, source_files(fmi), target, [cc, *_FLAGS],
                          " ".join((cc, *_FLAGS)), "fmu")  # fmt: skip


def _token(sources, settings):
    """The FMU's GUID (instantiation token): a UUID of the SHA-256 of its sources (written
    with `_PLACEHOLDER` in its place) and of the description's ``settings``, so that the
    same model and settings give the same token, and any change another."""
    digest = hashlib.sha256(repr(settings).encode())
    for name in sorted(p.name for p in sources.iterdir()):
        digest.update(name.encode() + b"\0" + (sources / name).read_bytes())
    return "{" + str(uuid.UUID(bytes=digest.digest()[:16])) + "}"


def _documentation(model, doc, kwargs):
    rows = "\n".join(
        f"<tr><td>{html.escape(v.name)}</td><td>{v.causality}</td><td>{v.variability}</td>"
        f"<td>{html.escape(v.unit)}</td><td>{'' if v.start is None else f'{v.start:g}'}</td>"
        f"<td>{html.escape(v.description)}</td></tr>"
        for v in model.variables
    )
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{model.identifier}</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto}}
table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 6px}}</style>
</head><body>
<h1>{model.identifier}</h1>
<p>{html.escape(model.description)}, exported by fismc with the arguments
<code>{html.escape(repr(kwargs or {}))}</code>. The model is compiled C generated from the
same CasADi expressions as the fismc block (no Python inside). Co-simulation integrates
with fixed RK4 substeps of the parameter <code>step</code>; model exchange gives the
derivatives of the states <code>state.*</code>. Parameters are checked at the end of
initialization: a value outside its range is an error whose message names it.</p>
<pre>{html.escape(doc)}</pre>
<h2>Variables</h2>
<table><tr><th>name</th><th>causality</th><th>variability</th><th>unit</th><th>start</th>
<th>description</th></tr>
{rows}
</table></body></html>
"""


def export_fmu(block, path, kwargs=None, step=0.01, stop_time=300.0, fmi="2", kind="both",
               x0=None, arm=None):  # fmt: skip
    """Write a block (or a closed loop) as an FMU that runs without Python.

    Parameters
    ----------
    block : str or control.InputOutputSystem
        One of `fismc.fmu.blocks.EXPORTABLE`: ``"plant"``, ``"observer"``,
        ``"fismc"``, ``"pd"``, ``"pid_smc"`` or ``"case1"`` ... ``"case5"``; or
        any fismc block or loop of fismc blocks (a controller of your own made
        with `fismc.model.controllers.controller_model`, a `case` of your own),
        whose only function of time is a reference on a circle path.
    path : str or Path
        The ``.fmu`` file to write.
    kwargs : dict, optional
        Arguments of the block factory, e.g. ``{"delta": 0.1}`` for the plant
        or ``{"Kp": 10.0}`` for the FISMC (checked as the block checks them);
        only with a block's name.
    step : float
        Default of the FMU's internal RK4 step (parameter ``step``), s.
    stop_time : float
        Stop time of the FMU's default experiment, s.
    fmi : {"2", "3"}
        FMI version.
    kind : {"both", "me", "cs"}
        Model Exchange, Co-Simulation, or both in one FMU.
    x0 : array_like, optional
        Initial state of a system (zeros by default; `initial_state` of a case);
        a named block brings its own.
    arm : Manipulator, optional
        The arm of a named block (the paper's by default; e.g. `fismc.manipulator.from_urdf`).

    Returns
    -------
    Path

    Examples
    --------
    >>> import tempfile, fmpy
    >>> folder = tempfile.mkdtemp()
    >>> fmu = export_fmu("pd", f"{folder}/pd.fmu", {"C1": 3.0}, fmi="3", kind="cs")
    >>> description = fmpy.read_model_description(str(fmu))
    >>> description.fmiVersion, description.modelExchange is None
    ('3.0', True)
    """
    path = Path(path)
    if path.suffix != ".fmu":
        raise ValueError(f"path must end in .fmu, got {path}")
    if not step > 0:
        raise ValueError(f"step must be > 0, got {step}")
    fmi = str(fmi)
    if fmi not in ("2", "3"):
        raise ValueError(f"fmi must be '2' or '3', got {fmi!r}")
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {sorted(KINDS)}, got {kind!r}")
    if isinstance(block, str):
        sys, x0, description = build_block(block, kwargs, arm)  # bad arguments fail here
        identifier = f"fismc_{block}"
        factory = EXPORTABLE[block][0]
        doc = inspect.getdoc(factory) or ""
    else:
        if kwargs or arm is not None:
            raise ValueError("kwargs and arm go with a block's name; a system brings its own")
        sys = block
        x0 = np.zeros(sys.nstates) if x0 is None else np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (sys.nstates,):
            raise ValueError(f"x0 must have {sys.nstates} entries, got shape {x0.shape}")
        identifier = "fismc_" + re.sub(r"\W", "_", sys.name)
        description = f"fismc system {sys.name}"
        doc = ""
    model = fmu_model(sys, x0, identifier, description, step)
    with tempfile.TemporaryDirectory(prefix="fismc_fmu_") as tmp:
        root = Path(tmp)
        sources = root / "sources"
        sources.mkdir()
        write_sources(model, _PLACEHOLDER, sources)
        shutil.copyfile(C_SOURCES / f"fmi{fmi}.c", sources / f"fmi{fmi}.c")
        for name in _HEADERS[fmi]:
            shutil.copyfile(_fmi_headers() / name, sources / name)
        token = _token(sources, (fmi, KINDS[kind], float(stop_time)))
        code = sources / "model.c"
        code.write_text(code.read_text().replace(_PLACEHOLDER, token))
        if fmi == "3":
            (sources / "buildDescription.xml").write_bytes(build_description(model))
        binaries = root / "binaries" / _PLATFORM[fmi]
        binaries.mkdir(parents=True)
        compile_sources(sources, binaries / f"{identifier}.so", fmi)
        (root / "documentation").mkdir()
        (root / "documentation" / "index.html").write_text(_documentation(model, doc, kwargs))
        (root / "modelDescription.xml").write_bytes(
            model_description(model, token, KINDS[kind], stop_time, fmi)
        )

        def write(partial):
            with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as fmu:
                for file in sorted(root.rglob("*")):
                    if file.is_file():
                        fmu.write(file, file.relative_to(root).as_posix())

        write_file(path, write)  # whole or not at all; a full disk names the path
    return path
