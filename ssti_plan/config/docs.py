"""The reference tables of docs/config.md, generated from the schema (key, default, range,
meaning): ``python -m ssti_plan.config.docs SECTION ...`` prints them; ``--readers`` prints
the "who reads what" table, generated from the code (:func:`readers_table`)."""

from __future__ import annotations

import ast
import sys
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

from annotated_types import Ge, Gt, Le, Lt, MaxLen, MinLen
from pydantic.fields import FieldInfo

from ssti_plan.config.schema import Config


def _range(f: FieldInfo) -> str:
    lo = hi = None
    lo_open = hi_open = False
    choices = None
    ann = f.annotation
    if getattr(ann, "__origin__", None) is not None and str(ann).startswith("typing.Literal"):
        choices = ann.__args__  # type: ignore[union-attr]
    for m in f.metadata:
        if isinstance(m, Ge):
            lo = m.ge
        elif isinstance(m, Gt):
            lo, lo_open = m.gt, True
        elif isinstance(m, Le):
            hi = m.le
        elif isinstance(m, Lt):
            hi, hi_open = m.lt, True
        elif isinstance(m, MinLen | MaxLen):
            return "string"
    if choices:
        return " / ".join(f"`{c}`" for c in choices)
    if ann is bool:
        return "bool"
    if lo is None and hi is None:
        return "any"
    left = "(" if lo_open else "["
    right = ")" if hi_open else "]"
    return f"{left}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{right}"


def section_table(name: str) -> str:
    """The markdown table of one config section."""
    model = type(getattr(Config(), name))
    rows = ["| key | default | range | meaning |", "|---|---|---|---|"]
    for key, f in model.model_fields.items():
        default = f.default
        shown = str(default).lower() if isinstance(default, bool) else default
        rows.append(f"| `{key}` | {shown} | {_range(f)} | {f.description or ''} |")
    return "\n".join(rows)


ROOT = Path(__file__).resolve().parents[2]
ADAPTERS = Path(__file__).resolve().with_name("adapters.py")
SCANNED = ("ssti_plan", "benchmarks")


@dataclass(frozen=True)
class SectionReaders:
    """Who reads one config section: the adapters that read it (``config/adapters.py``), the
    modules that call those adapters, and the modules that read the section directly
    (``cfg.<section>``); module paths relative to the checkout."""

    section: str
    adapters: tuple[str, ...]
    via_adapters: tuple[str, ...]
    direct: tuple[str, ...]


def _section_reads(tree: ast.AST, sections: set[str]) -> set[str]:
    """The sections read as ``<x>.<section>`` where ``<x>`` is a name or attribute whose name
    says config (``cfg``, ``config``, ``self.cfg``, ...)."""
    out = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.Attribute) and n.attr in sections:
            v = n.value
            name = v.id if isinstance(v, ast.Name) else v.attr if isinstance(v, ast.Attribute) \
                else ""
            if "cfg" in name or "config" in name:
                out.add(n.attr)
    return out


def readers(root: Path = ROOT) -> list[SectionReaders]:
    """Every config section's readers, found by parsing the code (see :class:`SectionReaders`)."""
    sections = set(Config.model_fields)
    adapter_reads: dict[str, set[str]] = {}
    for node in ast.parse(ADAPTERS.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.FunctionDef) and not node.name.startswith("_"):
            adapter_reads[node.name] = _section_reads(node, sections)
    via: dict[str, set[str]] = defaultdict(set)
    direct: dict[str, set[str]] = defaultdict(set)
    config_dir = ADAPTERS.parent
    for pkg in SCANNED:
        for f in sorted((root / pkg).rglob("*.py")):
            if f.parent == config_dir:
                continue
            rel = f.relative_to(root).as_posix()
            tree = ast.parse(f.read_text(encoding="utf-8"))
            for sec in _section_reads(tree, sections):
                direct[sec].add(rel)
            for n in ast.walk(tree):
                if isinstance(n, ast.Call):
                    fn = n.func
                    name = fn.attr if isinstance(fn, ast.Attribute) else \
                        fn.id if isinstance(fn, ast.Name) else ""
                    for sec in adapter_reads.get(name, ()):
                        via[sec].add(rel)
    return [SectionReaders(
        sec, tuple(sorted(a for a, r in adapter_reads.items() if sec in r)),
        tuple(sorted(via[sec])), tuple(sorted(direct[sec]))) for sec in Config.model_fields]


def readers_table(root: Path = ROOT) -> str:
    """The markdown "who reads what" table of docs/config.md."""
    def cell(items: tuple[str, ...], fmt: str = "`{}`") -> str:
        return ", ".join(fmt.format(i) for i in items) or "-"

    rows = ["| section | adapters (`config/adapters.py`) | modules calling them | read directly by |",
            "|---|---|---|---|"]
    for r in readers(root):
        rows.append(f"| `{r.section}` | {cell(r.adapters, '`{}(cfg)`')} | "
                    f"{cell(r.via_adapters)} | {cell(r.direct)} |")
    return "\n".join(rows)


def main(argv: list[str]) -> int:
    if argv == ["--readers"]:
        print(readers_table())
        return 0
    names = argv or list(Config.model_fields)
    for n in names:
        model = type(getattr(Config(), n))
        para = (model.__doc__ or "").strip().split("\n\n")[0]
        print(f"## `{n}`: {' '.join(para.split())}\n")
        print(section_table(n))
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
