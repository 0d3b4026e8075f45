"""The tutorial notebook and its answer key run from top to bottom, every cell as written,
and are kept without outputs. The key's cells check the answers they state (``assert``), so
a model whose answers changed fails here. Both read the page's questions from the bank
(`fismc.web.questions`): the tutorial shows every question, the key every answer."""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from fismc.web.questions import QUESTIONS

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
NOTEBOOKS = [EXAMPLES / "tutorial.ipynb", EXAMPLES / "tutorial_answers.ipynb"]
#: What each notebook shows of the bank once run: every question, every answer.
SHOWN = {"tutorial": [q.text for q in QUESTIONS], "tutorial_answers": [q.answer for q in QUESTIONS]}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_the_notebook_is_stored_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_the_notebook_runs_every_cell_as_written(path, tmp_path):
    nb = nbformat.read(path, as_version=4)
    # the timeout only stops a hung kernel: speed is benchmarks' business, not a test's
    NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    ).execute()
    images = [out for cell in nb.cells if cell.cell_type == "code" for out in cell.outputs
              if "image/png" in out.get("data", {})]  # fmt: skip
    assert len(images) >= 5  # a figure per step
    errors = [out for cell in nb.cells if cell.cell_type == "code" for out in cell.outputs
              if out.output_type == "error"]  # fmt: skip
    assert errors == []
    outputs = [out for cell in nb.cells if cell.cell_type == "code" for out in cell.outputs]
    shown = "\n".join(o.get("data", {}).get("text/markdown", "") + o.get("text", "")
                      for o in outputs)  # fmt: skip
    for text in SHOWN[path.stem]:  # the key's table escapes a | (the ε question's |s|)
        assert text in shown or text.replace("|", "\\|") in shown, text


def _marked(path, mark):
    cells = nbformat.read(path, as_version=4).cells
    return [c.source for c in cells if c.cell_type == "markdown" and mark in c.source]


def test_the_key_answers_every_question_of_the_tutorial():
    """The tutorial's own questions (the arm in water, the PD loop) each have their
    answer in the key; the page's come from the bank (above)."""
    asked = _marked(NOTEBOOKS[0], "**Question.**")
    assert len(_marked(NOTEBOOKS[1], "**Answer.**")) == len(asked) == 3
    for path, call in ((NOTEBOOKS[0], "ask("), (NOTEBOOKS[1], "answer(")):
        cells = nbformat.read(path, as_version=4).cells
        asked = [c.source for c in cells if c.cell_type == "code" and c.source.startswith(call)]
        assert asked == [f'{call}"L")', f'{call}"Kp")'], path.stem
