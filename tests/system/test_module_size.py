"""No source file over 600 lines (issue 19.3: each file one idea a newcomer can name).

Every ``.py`` file under ``ssti_plan/``, ``controllers/``, ``maneuvers/``, ``rndf/`` and
``benchmarks/`` has at most :data:`MAX_LINES` lines, except the files of :data:`STILL_OVER`,
the ones not split yet (docs/architecture.md, "File size"). The list can only shrink: a file
on it that has come down to the limit fails the test until its entry is removed, and a file
that is not on it may never cross the limit.
"""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ("ssti_plan", "controllers", "maneuvers", "rndf", "benchmarks")
MAX_LINES = 600

STILL_OVER: dict[str, int] = {
    # path: its size in lines, a cap it may not grow beyond (2026-12-25, after this stop's
    # changes to them); each cap only comes down
    # (empty since behaviors/navigator.py and drive_plan.py were split: no file is over)
}


def source_files(root: Path = REPO) -> list[Path]:
    """Every Python source file of the five packages (benchmark results left out)."""
    out: list[Path] = []
    for pkg in PACKAGES:
        out += [f for f in sorted((root / pkg).rglob("*.py"))
                if "results" not in f.relative_to(root).parts]
    return out


def line_count(path: Path) -> int:
    with path.open("rb") as f:
        return sum(1 for _ in f)


def oversize(root: Path = REPO, limit: int = MAX_LINES) -> dict[str, int]:
    """The files over ``limit`` lines, by their path relative to ``root``."""
    counts = {f.relative_to(root).as_posix(): line_count(f) for f in source_files(root)}
    return {path: n for path, n in counts.items() if n > limit}


def test_no_source_file_over_the_limit_but_the_listed_ones() -> None:
    over = oversize()
    assert len(source_files()) > 200  # the five packages were read
    new = {path: n for path, n in over.items() if path not in STILL_OVER}
    assert not new, (
        f"over {MAX_LINES} lines (split by concept, docs/architecture.md 'File size'): "
        + ", ".join(f"{p} ({n})" for p, n in sorted(new.items()))
    )


def test_the_list_of_files_still_over_only_shrinks() -> None:
    missing = [p for p in STILL_OVER if not (REPO / p).is_file()]
    assert not missing, f"listed in STILL_OVER but gone: {missing} (remove the entries)"
    done = [p for p in STILL_OVER if line_count(REPO / p) <= MAX_LINES]
    assert not done, f"now within {MAX_LINES} lines: {done} (remove them from STILL_OVER)"
    grown = {p: line_count(REPO / p) for p, cap in STILL_OVER.items()
             if line_count(REPO / p) > cap}
    assert not grown, (f"grew past their listed size (split them rather than raise the cap): "
                       f"{grown}")


def test_the_check_catches_a_long_file(tmp_path: Path) -> None:
    for pkg in PACKAGES:
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
    (tmp_path / "rndf" / "long.py").write_text("x = 1\n" * (MAX_LINES + 1))
    (tmp_path / "rndf" / "ok.py").write_text("x = 1\n" * MAX_LINES)
    (tmp_path / "benchmarks" / "results").mkdir()
    (tmp_path / "benchmarks" / "results" / "big.py").write_text("x = 1\n" * 1000)
    assert oversize(tmp_path) == {"rndf/long.py": MAX_LINES + 1}
