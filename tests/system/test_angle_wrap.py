"""One angle-wrap helper: ``controllers.wrap_angle_rad`` (the libraries cannot share a module,
and ``rndf`` and ``maneuvers`` need none; ``ssti_plan`` imports the one of ``controllers``)."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from controllers import wrap_angle_rad

REPO = Path(__file__).resolve().parents[2]
HOME = REPO / "controllers" / "path.py"


def _wraps(path: Path) -> list[int]:
    """Lines of ``... % <something with pi or a period>``: a hand-written wrap."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [n.lineno for n in ast.walk(tree) if isinstance(n, ast.BinOp)
            and isinstance(n.op, ast.Mod)
            and any(w in ast.unparse(n.right).lower() for w in ("pi", "period"))]


def test_the_wrap_is_written_once() -> None:
    files = [f for pkg in ("rndf", "maneuvers", "controllers", "ssti_plan", "benchmarks")
             for f in sorted((REPO / pkg).rglob("*.py"))]
    found = {f.relative_to(REPO).as_posix(): lines for f in files if (lines := _wraps(f))}
    assert found == {"controllers/path.py": _wraps(HOME)} and len(found["controllers/path.py"]) == 1


def test_the_checker_sees_a_hand_written_wrap(tmp_path: Path) -> None:
    f = tmp_path / "m.py"
    f.write_text("import math\nTWO_PI = 2 * math.pi\n"
                 "def w(a):\n    return (a + math.pi) % TWO_PI - math.pi\n")
    assert _wraps(f) == [4]


@pytest.mark.parametrize("a, want", [(3 * math.pi, -math.pi), (math.pi, -math.pi), (0.5, 0.5),
                                     (-math.pi, -math.pi), (-4.0, 2 * math.pi - 4.0)])
def test_wrap_angle_rad_is_in_minus_pi_to_pi(a: float, want: float) -> None:
    assert wrap_angle_rad(a) == pytest.approx(want)


@pytest.mark.parametrize("a, period, want", [(2.0, math.pi, 2.0 - math.pi),
                                             (math.pi / 2, math.pi, -math.pi / 2),
                                             (1.0, math.pi / 2, 1.0 - math.pi / 2)])
def test_wrap_angle_rad_with_a_period(a: float, period: float, want: float) -> None:
    assert wrap_angle_rad(a, period) == pytest.approx(want)


def test_wrap_angle_rad_takes_arrays() -> None:
    out = wrap_angle_rad(np.array([0.0, 7.0, -7.0]))
    assert np.allclose(out, [0.0, 7.0 - 2 * math.pi, -7.0 + 2 * math.pi])
