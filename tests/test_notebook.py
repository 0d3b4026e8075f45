"""The tutorial notebook runs from top to bottom, every cell as written, and is kept without
outputs."""

from pathlib import Path

import nbformat
from nbclient import NotebookClient

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "tutorial.ipynb"


def test_the_tutorial_is_stored_without_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None


def test_the_tutorial_runs_every_cell_as_written(tmp_path):
    nb = nbformat.read(NOTEBOOK, as_version=4)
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
