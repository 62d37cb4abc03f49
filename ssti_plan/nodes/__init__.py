"""The nodes of the SSTI pipeline (4D/RCS): route management, advanced navigation (CIM),
basic mobility, vehicle path, vehicle controller. Messages are in :mod:`ssti_plan.messages`."""
