"""Pausing the cyclic garbage collector around large allocations."""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def gc_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector while building a large acyclic object graph.

    A 9,000-waypoint file allocates ~60,000 long-lived objects, which triggers repeated
    collections that re-scan everything built so far (10-25 % of the parse time) and free
    nothing; collecting afterwards finds the same garbage. The previous state is restored, also
    when the block raises. (Process-wide: another thread allocating meanwhile is merely not
    collected for those milliseconds.)
    """
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()
