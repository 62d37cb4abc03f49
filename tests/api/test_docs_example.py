"""The runnable example of docs/api.md runs (and its own asserts hold)."""

from __future__ import annotations

import re
from pathlib import Path

DOC = Path(__file__).resolve().parents[2] / "docs" / "api.md"


def test_api_doc_example_runs(capsys) -> None:
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text("utf-8"), re.S)
    assert blocks, "docs/api.md has no python example"
    exec(compile(blocks[0], str(DOC), "exec"), {"__name__": "docs_example"})
    out = capsys.readouterr().out
    assert "simulation completed: True" in out
    # the car ahead makes the pipeline brake, with the car as the lead
    assert re.search(r"^\w+ True car \|", out, re.M), out
