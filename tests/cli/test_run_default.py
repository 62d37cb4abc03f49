"""``ssti-plan run`` without a scenario is always the built-in default, whatever the working
directory holds; a scenario named like a built-in that exists as a file there is that file."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from ssti_plan.cli.commands.run import _scenario
from ssti_plan.cli.errors import CliError


def test_no_argument_is_the_builtin_default_even_beside_a_folder_called_default(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "default").mkdir()
    monkeypatch.chdir(tmp_path)
    scenario, base = _scenario(argparse.Namespace(scenario=None))
    assert base is None and scenario.name  # the built-in, not the folder
    # named explicitly, the folder is what was asked for, and it is no scenario file
    with pytest.raises(CliError, match="default"):
        _scenario(argparse.Namespace(scenario="default"))
