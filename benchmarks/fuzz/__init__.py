"""The fuzz campaign (issue 14): hostile maps through the whole map pipeline.

``python -m benchmarks fuzz [--n N] [--seed S] [--time-limit-s T] [--workers W] [--json]``

Every input goes through parse (``rndf.parse_rndf`` / ``parse_mdf``, tolerant and strict, and
the writer round trip) -> :class:`ssti_plan.Planner` (``load_map``, ``load_mission``, the
route planner, ``mission`` / ``route``, the MLR, a route from a pose) -> the drive plan
(``Planner.start_drive``, ``start_pose`` and one ``step``), in a worker process with a hard
per-input time limit. Each input ends in one outcome class:

accepted  every stage ran
parse     rejected with ``rndf.ParseError`` naming ``FILE:LINE``
typed     rejected with one of the project's typed errors (:data:`TYPED_ERRORS`), or a route
          query answered "no route" (``RouteOutcome.ok`` False, the routing ``NoRoute``)
FAILURE   any other exception (IndexError, KeyError, GEOSException, ...), a ParseError that
          does not name the file and line, a strict parse that accepts with warnings, a writer
          round trip that changes the map, or a worker that died
HANG      over the time limit (the worker is killed and replaced)

Inputs: seeded line/token mutations of the embedded DARPA files and of the public corpus
(``SSTI_SHARED_DATA`` or ``../shared/data/rndf``; skipped with a message when absent), and
seeded generated degenerate-but-valid maps (:data:`GENERATORS`). Every FAILURE and HANG is
saved under ``benchmarks/results/fuzz/<run>/`` (the RNDF and, if any, the MDF) and listed with
its exception type and its last traceback frame; the report groups them into distinct bugs.
Exit status 1 when there is any FAILURE or HANG.

One module per part: ``inputs`` (sources and the input record), ``mutate`` (the mutation
operators), ``generated`` (the degenerate-but-valid maps), ``pipeline`` (one input through the
map pipeline and its classifier), ``pool`` (the worker processes), ``report`` (the campaign,
its report and command line).
"""

from __future__ import annotations

import os

# before numpy is imported by the modules below: one thread per worker process
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from benchmarks.fuzz.generated import GENERATORS, generated_inputs  # noqa: E402
from benchmarks.fuzz.inputs import REPO, FuzzInput, Sources, load_sources  # noqa: E402
from benchmarks.fuzz.mutate import mutate, mutated_inputs  # noqa: E402
from benchmarks.fuzz.pipeline import Probe, Violation, classify, pipeline  # noqa: E402
from benchmarks.fuzz.pool import run_inputs  # noqa: E402
from benchmarks.fuzz.report import campaign, main, markdown  # noqa: E402

__all__ = [
    "GENERATORS",
    "REPO",
    "FuzzInput",
    "Probe",
    "Sources",
    "Violation",
    "campaign",
    "classify",
    "generated_inputs",
    "load_sources",
    "main",
    "markdown",
    "mutate",
    "mutated_inputs",
    "pipeline",
    "run_inputs",
]
