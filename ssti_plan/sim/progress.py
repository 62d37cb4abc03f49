"""Progress of a closed-loop run, as the simulator reports it while it runs.

:meth:`ssti_plan.sim.simulator.Simulation.run` takes ``progress=callback`` and calls it with a
:class:`SimProgress` at t = 0, every ``progress_every_s`` of simulated time, and once at the
end; the command line draws it as a bar on stderr, the HTTP service stores it in the
simulation's status (``GET /api/simulations/{id}``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class SimProgress:
    """Where a run is: simulated time against its limit, checkpoints reached of the mission's,
    the behaviour now, and whether the run has ended (``done``: the last report)."""

    t_s: float
    time_limit_s: float
    checkpoints_reached: int
    checkpoints_total: int
    behavior: str
    done: bool = False

    @property
    def fraction(self) -> float:
        """Simulated time over the limit, in [0, 1] (1 once the run has ended)."""
        if self.done:
            return 1.0
        if self.time_limit_s <= 0:
            return 0.0
        return min(max(self.t_s / self.time_limit_s, 0.0), 1.0)

    def to_json(self) -> dict[str, Any]:
        return {"t_s": round(self.t_s, 3), "time_limit_s": round(self.time_limit_s, 3),
                "fraction": round(self.fraction, 4),
                "checkpoints_reached": self.checkpoints_reached,
                "checkpoints_total": self.checkpoints_total, "behavior": self.behavior,
                "done": self.done}


ProgressHook = Callable[[SimProgress], None]
"""What ``Simulation.run(progress=...)`` calls."""
