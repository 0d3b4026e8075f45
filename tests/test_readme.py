"""The README's Python example runs (on a shorter horizon) and its commands are the CI's."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_examples_run(capsys):
    """The loop from blocks, then the one with an extra block, in one namespace."""
    first, second = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)[:2]
    namespace = {}
    for code in (first, second):
        assert "simulate(loop, 300.0" in code
        short = code.replace("reference_block(arm)", "reference_block(arm, horizon=5.0)")
        exec(compile(short.replace("300.0", "5.0"), "README.md", "exec"), namespace)
    assert "Table3Row(E_x=" in capsys.readouterr().out
    assert "tau_cmd[0]" in namespace["response"].output_labels


def test_readme_starts_with_the_setup_and_the_main_job():
    text = README.read_text()
    blocks = re.findall(r"```bash\n(.*?)```", text, re.S)
    assert 'pip install -e ".[test]"' in blocks[0] and "python -m pytest" in blocks[0]
    assert blocks[1].strip() == "fismc reproduce --out out/"
    ci = (README.parent / ".ci" / "run").read_text()
    assert 'pip install --quiet -e ".[test]"' in ci and "python -m pytest" in ci
