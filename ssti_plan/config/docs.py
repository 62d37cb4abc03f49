"""The reference tables of docs/config.md, generated from the schema (key, default, range,
meaning): ``python -m ssti_plan.config.docs SECTION ...`` prints them."""

from __future__ import annotations

import sys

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


def main(argv: list[str]) -> int:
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
