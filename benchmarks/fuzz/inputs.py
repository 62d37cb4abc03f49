"""The campaign's inputs and where they come from: the embedded DARPA files and the public corpus
(``SSTI_SHARED_DATA`` or ``../shared/data/rndf``; skipped with a message when absent)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from benchmarks import harness

REPO = Path(__file__).resolve().parents[2]
RESULTS_DIR = harness.RESULTS_DIR / "fuzz"
EMBEDDED_DIR = REPO / "rndf" / "data"
DEFAULT_N = 10_000
DEFAULT_TIME_LIMIT_S = 10.0
MAX_DRIVE_LEGS = 3  # the drive plan is built for the first legs of a mission (cost)
MEMORY_LIMIT_BYTES = 3 << 30  # per worker, beyond what it maps when it starts: a blow-up is a MemoryError
OUTCOMES = ("accepted", "parse", "typed", "FAILURE", "HANG")


# ---- inputs ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class FuzzInput:
    """One campaign input.

    family: ``mutated_rndf``, ``mutated_mdf`` or ``generated``; kind: the source file or the
    generator; target: which text is the fuzzed one (``rndf`` or ``mdf``); for an MDF input
    ``rndf`` is the unmutated map it belongs to; ops: the mutations applied.
    """

    id: str
    family: str
    kind: str
    target: str
    rndf: str | None
    mdf: str | None = None
    ops: tuple[str, ...] = ()
    seed: int = 0

    @property
    def filename(self) -> str:
        return f"{self.id}.{self.target}"


def shared_data_dir() -> Path | None:
    """``$SSTI_SHARED_DATA`` or ``../shared/data/rndf`` (None: absent)."""
    from ssti_plan.sim.maps import shared_dir

    return shared_dir()


def _read(p: Path) -> str:
    data = p.read_bytes()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


@dataclass
class Sources:
    """The real files: name -> text, and for each MDF the RNDF it belongs to."""

    rndf: dict[str, str] = field(default_factory=dict)
    mdf: dict[str, str] = field(default_factory=dict)
    mdf_map: dict[str, str] = field(default_factory=dict)  # mdf name -> rndf name
    notes: list[str] = field(default_factory=list)


def load_sources(corpus: bool = True, log: Callable[[str], None] = print) -> Sources:
    import rndf

    src = Sources()
    dirs = [("embedded", EMBEDDED_DIR)]
    if corpus:
        shared = shared_data_dir()
        if shared is None:
            msg = ("fuzz: public corpus not found (set SSTI_SHARED_DATA or provide "
                   "../shared/data/rndf): mutating the embedded DARPA files only")
            log(msg)
            src.notes.append(msg)
        else:
            dirs.append(("corpus", shared))
    for tag, d in dirs:
        for p in sorted(d.iterdir()):
            if p.suffix.lower() == ".rndf":
                src.rndf[f"{tag}/{p.name}"] = _read(p)
            elif p.suffix.lower() == ".mdf":
                src.mdf[f"{tag}/{p.name}"] = _read(p)
    # pair each MDF with an RNDF that defines all its checkpoints (same directory and team
    # prefix first)
    nets: dict[str, Any] = {}
    for name, text in src.rndf.items():
        try:
            nets[name] = rndf.parse_rndf(text, filename=name)
        except rndf.ParseError:
            pass
    for name, text in src.mdf.items():
        try:
            mission = rndf.parse_mdf(text, filename=name)
        except rndf.ParseError:
            continue
        prefix = name.split("/")[1].split("_")[0]
        cands = sorted(nets, key=lambda r: (r.split("/")[0] != name.split("/")[0],
                                            r.split("/")[1].split("_")[0] != prefix,
                                            len(src.rndf[r])))
        for r in cands:
            if rndf.check_mission(nets[r], mission).ok:
                src.mdf_map[name] = r
                break
    unpaired = sorted(set(src.mdf) - set(src.mdf_map))
    if unpaired:
        src.notes.append(f"{len(unpaired)} MDFs without a matching RNDF are mutated against "
                         "the DARPA sample map")
        for name in unpaired:
            src.mdf_map[name] = "embedded/darpa_sample_rndf_rev1.5.rndf"
    return src
