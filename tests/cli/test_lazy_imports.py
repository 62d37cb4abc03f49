"""Fast commands (issue 20 item 2): what each command imports, read from ``python -X
importtime`` of the real entry point in a fresh interpreter. ``--help``, ``run --list``,
``config show/check`` and ``map info`` never import CasADi (nor the CIM, the simulator, the
controllers' OSQP and scipy); a ``maneuver`` run imports the NMPC but not the closed loop's
nodes (``config.adapters`` imports each node package only in the adapter that needs it)."""

from __future__ import annotations

import subprocess
import sys

import pytest

HEAVY = ("casadi", "maneuvers", "ssti_plan.cim", "ssti_plan.sim.simulator", "ssti_plan.api",
         "controllers", "osqp", "scipy", "fcl", "matplotlib", "networkx")
"""What the light commands must not import (each costs 0.1 to 0.8 s to import)."""


def imported(*args: str) -> tuple[set[str], subprocess.CompletedProcess]:
    """The modules that ``ssti-plan ARGS`` imported, and the finished process."""
    out = subprocess.run([sys.executable, "-X", "importtime", "-m", "ssti_plan", *args],
                         capture_output=True, text=True, timeout=120)
    mods = set()
    for line in out.stderr.splitlines():
        if line.startswith("import time:") and line.count("|") == 2:
            name = line.rsplit("|", 1)[1].strip()
            if name != "package":  # the header line
                mods.add(name)
    assert mods, out.stderr[-2000:]
    return mods, out


@pytest.mark.parametrize("args", [
    ("--help",),
    ("run", "--list"),
    ("run", "--list", "--json"),
    ("config", "show"),
    ("config", "show", "--json"),
    ("config", "check", "{cfg}"),
    ("map", "info", "darpa_sample"),
    ("map", "info", "darpa_sample", "--json"),
    ("maneuver", "lane-change", "--help"),
])
def test_light_commands_import_no_solver(args: tuple[str, ...], tmp_path) -> None:
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("vehicle:\n  length_m: 4.9\n", "utf-8")
    mods, out = imported(*(a.format(cfg=cfg) for a in args))
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip(), "the command printed nothing"
    assert not mods & set(HEAVY), sorted(mods & set(HEAVY))


def test_a_maneuver_imports_the_nmpc_but_not_the_closed_loop() -> None:
    mods, out = imported("maneuver", "turnaround", "--road-width-m", "7",
                         "--lanes-each-way", "1", "--json")
    assert out.returncode == 0, out.stderr[-2000:]
    assert {"casadi", "maneuvers", "ssti_plan.config.adapters"} <= mods
    closed_loop = {"ssti_plan.cim", "ssti_plan.sim.simulator", "controllers", "osqp",
                   "ssti_plan.perception", "ssti_plan.nodes.safety_monitor", "fcl"}
    assert not mods & closed_loop, sorted(mods & closed_loop)
