import sys

from ssti_plan.cli import main

sys.exit(main())
