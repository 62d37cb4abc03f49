"""Compiled NLP functions (``LaneChangeConfig.codegen``): same solution as the SX virtual
machine, cache hits, cache invalidation on a changed formulation, build-time errors."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import shapely

from maneuvers import (
    FrenetState,
    LaneChangeConfig,
    LaneChangePlanner,
    LaneChangeRequest,
    ReferencePath,
    VehicleParams,
    check_feasibility,
)
from maneuvers.codegen import compiled_nlp, source_key

VEH = VehicleParams(max_speed_mps=35.0)
# a short horizon and one formulation (no obstacle slots) keep the compile to a few seconds
CFG = LaneChangeConfig(horizon_steps=12, dt_s=0.1, max_obstacles=0, obstacle_free_variant=False)
REGION = shapely.box(-20.0, -1.75, 500.0, 5.25)


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("codegen_cache")


@pytest.fixture(scope="module")
def compiled_planner(cache_dir: Path) -> LaneChangePlanner:
    return LaneChangePlanner(VEH, dataclasses.replace(CFG, codegen=True,
                                                      codegen_dir=str(cache_dir)))


def _ticks(planner: LaneChangePlanner, n: int) -> list:
    ref = ReferencePath.straight(1000.0)
    planner.reset()
    state = FrenetState(0.0, 0.0, 0.0, 10.0)
    out = []
    for k in range(n):
        req = LaneChangeRequest(state, 3.5, 10.0, -1.75, 5.25, start_s_m=0.0, start_offset_m=0.0)
        res = planner.solve(ref, req)
        assert res.success, res.message
        out.append(res)
        z = res.frenet_states[1]
        state = FrenetState(z[0], z[1] + 0.003 * math.sin(k), z[2], z[3], z[4], z[5])
    return out


def test_codegen_gives_the_sx_solution(compiled_planner: LaneChangePlanner) -> None:
    sx = _ticks(LaneChangePlanner(VEH, CFG), 4)
    cg = _ticks(compiled_planner, 4)
    for a, b in zip(sx, cg, strict=True):
        assert b.iterations == a.iterations
        np.testing.assert_allclose(b.frenet_states, a.frenet_states, atol=1e-6, rtol=0)
        assert b.cost == pytest.approx(a.cost, rel=1e-6, abs=1e-9)
        assert check_feasibility(b.trajectory, VEH, REGION) == []
    # the lane change is under way (not a trivial zero solution)
    assert cg[-1].frenet_states[-1, 1] > 0.1


def test_codegen_fatrop_gives_the_sx_solution(cache_dir: Path) -> None:
    cfg = dataclasses.replace(CFG, solver="fatrop")
    sx = _ticks(LaneChangePlanner(VEH, cfg), 3)
    compiled = LaneChangePlanner(VEH, dataclasses.replace(cfg, codegen=True,
                                                          codegen_dir=str(cache_dir)))
    cg = _ticks(compiled, 3)
    assert "fatrop" in compiled.compiled_libraries[0].path.name
    for a, b in zip(sx, cg, strict=True):
        assert b.iterations == a.iterations
        np.testing.assert_allclose(b.frenet_states, a.frenet_states, atol=1e-6, rtol=0)
        assert check_feasibility(b.trajectory, VEH, REGION) == []


def test_cache_hit_then_invalidation(compiled_planner: LaneChangePlanner, cache_dir: Path) -> None:
    first = compiled_planner.compiled_libraries[0]
    assert first.path.exists() and first.path.parent == cache_dir
    again = LaneChangePlanner(VEH, compiled_planner.config).compiled_libraries[0]
    assert not again.compiled and again.path == first.path and again.key == first.key
    # a changed weight is a changed formulation: a new key and a new library, the old one kept
    changed = LaneChangePlanner(VEH, dataclasses.replace(compiled_planner.config, w_lateral=2.0))
    lib = changed.compiled_libraries[0]
    assert lib.compiled and lib.key != first.key and lib.path != first.path
    assert {first.path.name, lib.path.name} <= {p.name for p in cache_dir.glob("*.so")}
    # the changed planner solves its own problem (a heavier lateral weight tracks closer)
    res = changed.solve(ReferencePath.straight(1000.0),
                        LaneChangeRequest(FrenetState(0.0, 0.0, 0.0, 10.0), 3.5, 10.0, -1.75, 5.25))
    assert res.success, res.message


def test_source_key_depends_on_every_input() -> None:
    base = source_key("int f(void);", "/usr/bin/gcc", ("-O1",), "3.8.2")
    assert base == source_key("int f(void);", "/usr/bin/gcc", ("-O1",), "3.8.2")
    assert base != source_key("int g(void);", "/usr/bin/gcc", ("-O1",), "3.8.2")
    assert base != source_key("int f(void);", "/usr/bin/gcc", ("-O1",), "3.9.0")
    assert base != source_key("int f(void);", "/usr/bin/gcc", ("-O2",), "3.8.2")
    assert base != source_key("int f(void);", "/usr/bin/clang", ("-O1",), "3.8.2")


def test_missing_compiler_is_a_clear_error(tmp_path: Path) -> None:
    x = ca.SX.sym("x")
    nlp = {"x": x, "p": ca.SX.sym("p", 0), "f": x * x, "g": x}
    with pytest.raises(RuntimeError, match="no-such-cc"):
        compiled_nlp("tiny", nlp, tmp_path, compiler="no-such-cc")
