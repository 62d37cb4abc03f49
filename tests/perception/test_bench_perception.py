"""The perception benchmarks run (quick mode) and their correctness checks pass: the frame's
tracks are placed on the MLR lanes where the ground truth is, and the placement benchmark's
objects are found at the stations they were put at."""

from __future__ import annotations

import pytest

from benchmarks import bench_perception, harness


@pytest.mark.parametrize("name", ["lidar_frame", "observe_tracks_20",
                                  "project_point_by_point_20"])
def test_perception_benchmark_case_runs(name: str) -> None:
    case = next(c for c in bench_perception.cases(quick=True) if c.name == name)
    rec = harness.run_case(case, "bench_perception", quick=True)
    assert rec.n > 0 and rec.median_s > 0


def test_the_placement_check_fails_on_a_misplaced_object(monkeypatch) -> None:
    # the check must be able to fail: shift every object 1 m along its lane's route direction
    real = bench_perception._observe

    def shifted(n: int):
        w = real(n)
        objs = tuple(type(o)(o.id, o.lane, o.s_back_m + 1.0, o.s_front_m + 1.0, o.speed_mps,
                             o.moving) for o in w.objects)
        return type(w)(objs, w.desired_speed_mps)

    monkeypatch.setattr(bench_perception, "_observe", shifted)
    with pytest.raises(AssertionError):
        bench_perception._observe_check(20)
