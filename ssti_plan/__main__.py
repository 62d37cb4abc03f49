"""``python -m ssti_plan ...``: the ``ssti-plan`` command (``python -m ssti_plan --version``)."""

import sys

from ssti_plan.cli import main

sys.exit(main())
