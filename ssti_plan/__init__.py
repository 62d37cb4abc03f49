"""ssti-plan: the SSTI urban re-routing planner system (route management, MLR, CIM,
basic mobility, vehicle path, vehicle controller, perception, simulator, API).

``from ssti_plan import Planner`` gives the Python API (see docs/api.md); it is imported
lazily so that ``import ssti_plan`` stays cheap for the CLI.
"""

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _distribution_version
from typing import Any

try:
    __version__ = _distribution_version("ssti-plan")
except PackageNotFoundError:  # a source tree on sys.path without the package installed
    __version__ = "0+unknown"

__all__ = ["Planner", "__version__"]


def __getattr__(name: str) -> Any:
    if name == "Planner":
        from ssti_plan.api import Planner

        return Planner
    raise AttributeError(f"module 'ssti_plan' has no attribute {name!r}")
