"""`fismc web`: the classroom in a browser, a static folder with the model in WebAssembly.

`build_site` writes ``index.html``, its scripts (``app.js``, the page; ``draw.js``, its
plots and SVG) and style, ``site.js`` (what the page knows of each scenario: its
parameters' value references, its outputs, the paper's Table 3 row; the arm's D-H table
for the 3-D view), on the paper's arm
``reproduction.html`` (Table 3 of the five cases, `simulate`'s beside the paper's, and
why they differ), and one ``models/<key>.js`` per scenario: the WebAssembly module,
base64 in a script so that the page also runs from ``file://``, where browsers refuse
to fetch. Every asset is in the folder: no CDN, no server, no network.

Each module is the FMU's own C (``model.c`` of `fismc.fmu._sources` and our core, with the
reference's loop, ``fismc_reference.h``) and the page's driver ``c/web.c``, compiled
by `fismc.web.compiler` at the step of `simulate` (``SolverOptions().dt``), so the page's
run of a case is `simulate`'s run of it.
"""

import base64
import json
import os
import shutil
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from .. import __version__
from ..analysis.metrics import TABLE3_PERIOD, table3_metrics
from ..blocks.parameters import range_text
from ..fmu._sources import fmu_model, write_sources
from ..manipulator import Manipulator, paper_arm
from ..native.build import building_folder
from ..reproduction.paper import PAPER_TABLE3
from ..systems import case, simulate
from ..systems.cases import arm_case
from ..systems.options import SolverOptions
from .compiler import INSTALL_HINT, WEB_SOURCES, compile_wasm, zig
from .questions import question_of
from .scenarios import SCENARIOS, SLIDERS, Scenario, Slider

__all__ = ["Scenario", "Slider", "SCENARIOS", "SLIDERS", "ASSETS", "build_site"]

#: The page's own files: its HTML, script and style.
ASSETS = Path(__file__).parent / "assets"


#: The most samples a run of the page keeps, bytes (the page refuses a longer horizon
#: before it runs: a wasm32 module has 4 GiB, and the samples are copied once).
MAX_PAGE_BYTES = 512 * 2**20


def _manifest(scenario, module, model, on_paper_arm=True):
    """What the page knows of one scenario (``site.js``): its module's key and
    `FmuModel`'s value references and outputs, the paper's row (on the paper's arm)."""
    by_name = {}
    for vr, v in enumerate(model.variables):
        if v.kind == "param":  # "C1[0]" sets one entry; the slider "C1" sets all
            for name in dict.fromkeys((v.name, v.name.partition("[")[0])):
                by_name.setdefault(name, []).append((vr, v.start, v.bounds))
    params = {}
    for slider in SLIDERS:
        found = [by_name[p] for p in slider.params if p in by_name]
        if found:
            entries = [e for group in found for e in group]
            low, high, low_open, high_open = entries[0][2]  # the law's range (BlockModel.bounds)
            params[slider.name] = {
                "vrs": [vr for vr, _, _ in entries], "value": entries[0][1],
                "bounds": [None if np.isinf(low) else low, None if np.isinf(high) else high,
                           bool(low_open), bool(high_open)],
                "allowed": range_text(low, high, low_open, high_open),
            }  # fmt: skip
    outputs = {v.name: v.index for v in model.variables if v.kind == "output"}
    paper = scenario.paper if on_paper_arm else None
    return {"key": scenario.key, "module": module, "label": scenario.label,
            "group": scenario.group,
            "title": scenario.spec.title.replace(f"Case {scenario.spec.number}: ", ""),
            "observer": scenario.spec.observer, "params": params, "outputs": outputs,
            "ny": model.ny, "paper": None if paper is None else paper.as_dict()}  # fmt: skip


def _arm(arm):
    """The arm's chain, joint names and tubes for the page's 3-D view (`arm_segments`' data):
    each joint's fixed transform as the chain's 12 numbers (`fismc.model.kinematics.CHAIN`)."""
    p = arm.params
    tubes = [{"link": s.link, "start": list(map(float, s.start)), "axis": list(map(float, s.axis)),
              "length": float(s.length)} for s in p.segments()]  # fmt: skip
    return {"m": arm.m, "joints": list(arm.joint_names), "origins": p.chain.rows[:-1].tolist(),
            "tubes": tubes}  # fmt: skip


def _first(keys, spec):
    """The first of ``keys`` whose scenario is the loop ``spec``: the one module of that
    loop (the controllers' entries share the cases')."""
    return next(k for k in keys if SCENARIOS[k].spec == spec)


def _module(scenario, arm, folder):
    """Write the C of ``scenario``'s module into ``folder``; returns its `FmuModel`."""
    c = arm_case(scenario.spec, arm)
    model = fmu_model(c.system, c.x0, f"fismc_web_{scenario.key}", scenario.label,
                      SolverOptions().dt)  # fmt: skip
    write_sources(model, f"fismc-web-{scenario.key}", folder)
    shutil.copyfile(WEB_SOURCES / "web.c", folder / "web.c")
    return model


def _reproduction():
    """The page ``reproduction.html``: Table 3 of the paper's five cases, this model's
    (`simulate`, 300 s) beside the paper's, and why they differ."""
    rows = []
    for n in sorted(PAPER_TABLE3):
        for name, row in (("this model", table3_metrics(simulate(case(n)))),
                          ("the paper", PAPER_TABLE3[n])):  # fmt: skip
            cells = "".join(
                f'<td data-key="{k}" data-value="{"" if v is None else repr(v)}">'
                f"{'—' if v is None else f'{v:.4f}'}</td>"
                for k, v in row.as_dict().items()
            )
            head = f'<th rowspan="2">{n}</th>' if name == "this model" else ""
            rows.append(f'<tr data-case="{n}" data-row="{name}">{head}<th>{name}</th>{cells}</tr>')
    return (ASSETS / "reproduction.html").read_text().replace("<!-- rows -->", "\n".join(rows))


def build_site(out, scenarios=None, progress=None, arm=None):
    """Write the classroom page into the folder ``out``.

    Parameters
    ----------
    out : str or Path
        The folder (made if missing; the page's files in it are replaced).
    scenarios : list of str, optional
        Keys of `SCENARIOS` to include (all by default).
    progress : callable, optional
        ``progress(done, total)`` as the modules compile.
    arm : Manipulator, optional
        The paper's by default; another arm (a URDF's) runs each case with its
        controller, gains, observer and delta (`fismc.systems.arm_case`), on its own
        default path, without the paper's Table 3 beside it.

    Returns
    -------
    Path
        ``out / "index.html"``.

    Raises
    ------
    RuntimeError
        Without the WebAssembly compiler (the message says what to install).
    ValueError
        For an unknown scenario.
    """
    keys = list(SCENARIOS) if scenarios is None else list(scenarios)
    unknown = [k for k in keys if k not in SCENARIOS]
    if unknown or not keys:
        raise ValueError(f"scenarios must be among {list(SCENARIOS)}, got {keys}")
    if zig() is None:
        raise RuntimeError(INSTALL_HINT)
    out = Path(out)
    (out / "models").mkdir(parents=True, exist_ok=True)
    paper = arm is None
    arm = Manipulator(paper_arm()) if paper else arm
    modules = {key: _first(keys, SCENARIOS[key].spec) for key in keys}
    if progress is not None:
        progress(0, len(set(modules.values())))
    with building_folder(prefix="fismc_web_") as tmp:  # removed on SIGTERM too
        folders = {key: Path(tmp, key) for key in dict.fromkeys(modules.values())}
        models = {}
        for key, folder in folders.items():
            folder.mkdir()
            models[key] = _module(SCENARIOS[key], arm, folder)
        done = [0]

        def compiled(key):
            wasm = compile_wasm(folders[key], ["model.c", "fismc_core.c", "web.c"],
                                folders[key] / f"{key}.wasm")  # fmt: skip
            text = base64.b64encode(wasm.read_bytes()).decode("ascii")
            (out / "models" / f"{key}.js").write_text(
                f'(window.FISMC_WASM = window.FISMC_WASM || {{}})["{key}"] = "{text}";\n'
            )
            done[0] += 1
            if progress is not None:
                progress(done[0], len(folders))

        with ThreadPoolExecutor(min(len(folders), os.cpu_count() or 1)) as pool:
            list(pool.map(compiled, folders))
    site = {"version": __version__, "period": TABLE3_PERIOD, "horizon": 300.0,
            "max_bytes": MAX_PAGE_BYTES,
            "scenarios": [_manifest(SCENARIOS[k], modules[k], models[modules[k]], paper)
                          for k in keys],
            "sliders": [{"name": s.name, "label": s.label, "unit": s.unit, "low": s.low,
                         "high": s.high, "step": s.step, "question": question_of(s),
                         "positions": s.positions.tolist() if s.scale == "log" else None}
                        for s in SLIDERS],
            "arm": _arm(arm)}  # fmt: skip
    (out / "site.js").write_text(f"window.FISMC_SITE = {json.dumps(site, indent=1)};\n")
    for name in ("app.js", "draw.js", "style.css"):
        shutil.copyfile(ASSETS / name, out / name)
    scripts = "\n".join(f'<script src="models/{k}.js"></script>' for k in folders)
    page = (ASSETS / "index.html").read_text().replace("<!-- models -->", scripts)
    if paper:
        (out / "reproduction.html").write_text(_reproduction())
    else:  # no paper's row to explain
        head, _, rest = page.partition("<!-- why -->")
        page = head + rest.partition("<!-- /why -->")[2]
    (out / "index.html").write_text(page)
    return out / "index.html"
