"""ssti-plan: the SSTI urban re-routing planner system (route management, MLR, CIM,
basic mobility, vehicle path, vehicle controller, perception, simulator, API).

``from ssti_plan import Planner`` gives the Python API (see docs/api.md); it is imported
lazily so that ``import ssti_plan`` stays cheap for the CLI.
"""

from typing import Any

__version__ = "0.1.0"

__all__ = ["Planner", "__version__"]


def __getattr__(name: str) -> Any:
    if name == "Planner":
        from ssti_plan.api import Planner

        return Planner
    raise AttributeError(f"module 'ssti_plan' has no attribute {name!r}")
