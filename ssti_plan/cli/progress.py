"""Progress bars on stderr for the long commands (``run``, ``sweep``, ``bench``, ``route``).

Shown by default, hidden with ``--json`` (a script reads stdout; stderr stays quiet) unless
``--progress`` is given; ``--no-progress`` hides them always. Never on stdout: stdout holds
the command's output (with ``--json`` exactly one JSON document)."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, TextIO

from ssti_plan.sim.progress import SimProgress


def add_flags(p: argparse.ArgumentParser) -> None:
    """``--progress`` / ``--no-progress`` (default: shown unless ``--json``)."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--progress", dest="progress", action="store_true", default=None,
                   help="progress on stderr, with --json too")
    g.add_argument("--no-progress", dest="progress", action="store_false",
                   help="no progress on stderr")


def wanted(args: argparse.Namespace) -> bool:
    """Whether to draw progress: the explicit flag, else not with ``--json``."""
    flag = getattr(args, "progress", None)
    return (not getattr(args, "json", False)) if flag is None else bool(flag)


@contextmanager
def bar(show: bool, total: float | None, desc: str, unit: str = "it",
        stream: TextIO | None = None) -> Iterator[Any]:
    """A tqdm bar on stderr (``stream``), disabled when not ``show``; closed on exit."""
    from tqdm import tqdm

    b = tqdm(total=total, desc=desc, unit=unit, file=stream or sys.stderr, disable=not show,
             dynamic_ncols=True, mininterval=0.25, leave=True)
    try:
        b.refresh()  # drawn now, before any update: the command has started
        yield b
    finally:
        b.close()


class SimBar:
    """Draws a run's :class:`SimProgress` reports on a bar (simulated seconds of the limit,
    checkpoints reached and the behaviour as the postfix)."""

    def __init__(self, b: Any) -> None:
        self.bar = b

    def stage(self, text: str) -> None:
        """Before the simulation starts: what the command is doing (loading, planning)."""
        self.bar.set_description_str(text)
        self.bar.refresh()

    def close(self) -> None:
        """Done: the bar's last state stays on stderr (before stdout gets the results)."""
        self.bar.close()

    def __call__(self, p: SimProgress) -> None:
        b = self.bar
        total = math.ceil(p.time_limit_s)  # whole simulated seconds
        if b.total != total:
            b.total = total
            b.set_description_str("simulating", refresh=False)
        b.set_postfix_str(f"checkpoints {p.checkpoints_reached}/{p.checkpoints_total}, "
                          f"{p.behavior}", refresh=False)
        n = total if p.done else min(int(p.t_s), total)
        b.update(n - b.n)  # tqdm draws at most every mininterval of wall time
        if p.done:
            b.set_description_str(f"simulated {p.t_s:.0f} s")
