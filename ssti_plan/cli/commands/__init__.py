"""Sub-commands of ``ssti-plan``; one module each (see :mod:`ssti_plan.cli`)."""
