"""ssti-plan: the SSTI urban re-routing planner system (route management, MLR, CIM,
basic mobility, vehicle path, vehicle controller, perception, simulator, API)."""

__version__ = "0.1.0"
