"""The road-block library of ``python -m benchmarks blockages`` (issue 15.7): every case is
consistent with its map and with an independent reachability answer, the fast cases meet
their expectation in closed loop, and the judge fails the runs it must fail."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import pytest

from benchmarks import blockages as B
from ssti_plan.config import default_config
from ssti_plan.sim.simulator import load_map

SHARED_REASON = "../shared/data/rndf absent (clone the project beside ../shared or set SSTI_SHARED_DATA)"


def _case(name: str) -> B.Case:
    return next(c for c in B.CASES if c.name == name)


def _need_map(case: B.Case) -> str:
    mv = B.map_source(case)
    if mv is None:
        pytest.skip(SHARED_REASON)
    return mv


def test_library_size_and_maps() -> None:
    maps = {c.map for c in B.CASES}
    assert len(B.CASES) >= 20 and len(maps) >= 4
    assert {c.expect for c in B.CASES} == {"completed", "unreachable"}
    assert len({c.name for c in B.CASES}) == len(B.CASES)


@pytest.mark.parametrize("name", [c.name for c in B.CASES])
@pytest.mark.parametrize("seed", [2])
def test_expectation_agrees_with_an_independent_reachability_check(name, seed) -> None:
    """Each case's expected outcome is what a plain networkx search on the raw RNDF says
    (lanes, exits, lane changes, zones, the lane pieces under the barriers cut, a turnaround
    where the car meets the blockage), for the seed's placement; and the first route passes
    the blockage (prepare raises otherwise)."""
    case = _case(name)
    mv = _need_map(case)
    doc, _ = B.prepare(case, seed)
    net = load_map(mv)
    w = default_config().map.default_lane_width_m
    reach = B.reference_reachable(case, doc["traffic"], net, w, B.route_lanes(case))
    assert reach == (case.expect == "completed")
    assert B.reference_reachable(case, [], net, w, B.route_lanes(case))  # unblocked: fine


def test_seeds_move_the_blockage() -> None:
    case = _case("darpa_closure_4_kturn")
    xs = {B.prepare(case, s)[0]["traffic"][0]["x_m"] for s in range(4)}
    ys = {B.prepare(case, s)[0]["traffic"][0]["y_m"] for s in range(4)}
    assert len(xs | ys) > 4  # four different placements


def test_a_blockage_off_the_route_is_a_case_error() -> None:
    bad = dataclasses.replace(_case("darpa_closure_4_kturn"),
                              blocks=(B.Block("1.1.2", 10.0, "lane"),))
    with pytest.raises(B.CaseError, match="off the first route"):
        B.prepare(bad, 0)


@pytest.mark.parametrize("name", [c.name for c in B.CASES if c.quick])
def test_fast_cases_meet_their_expectation(name, tmp_path) -> None:
    case = _case(name)
    _need_map(case)
    o = B.run_one(case, 1, str(tmp_path))
    assert o is not None and o.ok, (o.outcome, o.why, o.events)
    assert (tmp_path / f"{name}_s1.yaml").is_file()  # runnable alone with ssti-plan run


def _res(**kw):
    base = dict(outcome="completed", collisions=0, road_violations=0, sim_time_s=50.0,
                unreachable=None)
    base.update(kw)
    return SimpleNamespace(**base)


def test_the_judge_fails_what_it_must() -> None:
    done = _case("darpa_closure_4_kturn")
    cut = _case("darpa_closure_4_unreachable")
    assert B.judge(done, _res()) == (True, "")
    assert not B.judge(done, _res(outcome="time_limit"))[0]
    assert not B.judge(done, _res(outcome="unreachable"))[0]
    assert not B.judge(done, _res(collisions=1))[0]
    assert not B.judge(done, _res(road_violations=1))[0]
    ok_u = _res(outcome="unreachable", unreachable={"excluded": ["4.2.2"]}, sim_time_s=40.0)
    assert B.judge(cut, ok_u) == (True, "")
    assert not B.judge(cut, _res(outcome="completed"))[0]
    assert not B.judge(cut, _res(outcome="unreachable", unreachable={"excluded": ["4.2.2"]},
                                 sim_time_s=0.5 * cut.time_limit_s))[0]  # too late
    assert not B.judge(cut, _res(outcome="unreachable", unreachable={"excluded": []},
                                 sim_time_s=10.0))[0]  # names nothing
    assert not B.judge(cut, _res(outcome="unreachable", unreachable={"excluded": ["4.2.2"]},
                                 sim_time_s=40.0, road_violations=1))[0]  # off the road first


def test_command_line(capsys) -> None:
    assert B.main(["--list"]) == 0
    assert len(capsys.readouterr().out.strip().splitlines()) == len(B.CASES)
    assert B.main(["--cases", "no_such_case"]) == 2
    assert "unknown case" in capsys.readouterr().err
    assert B.main(["--seeds", "0"]) == 2
