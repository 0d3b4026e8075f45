"""The classroom in a browser: `build_site` writes a static page that runs the model,
compiled to WebAssembly, with no install, no server and no network (``fismc web``)."""

from .compiler import INSTALL_HINT, compile_wasm, zig
from .questions import QUESTIONS, Question, answer_key, answers
from .scenarios import SCENARIOS, SLIDERS, Scenario, Slider
from .site import build_site

__all__ = ["build_site", "SCENARIOS", "SLIDERS", "Scenario", "Slider", "QUESTIONS", "Question",
           "answers", "answer_key", "compile_wasm", "zig", "INSTALL_HINT"]  # fmt: skip
