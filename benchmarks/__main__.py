"""``python -m benchmarks [NAME ...] [--quick] [--json]``; ``python -m benchmarks fuzz ...``
runs the fuzz campaign (benchmarks/fuzz/), ``python -m benchmarks blockages ...`` the
road-block campaign (benchmarks/blockages.py), ``python -m benchmarks campaign ...`` the
randomized scenario campaign (benchmarks/campaign.py)."""

import sys

if sys.argv[1:2] == ["blockages"]:
    from benchmarks.blockages import main as blockages_main

    sys.exit(blockages_main(sys.argv[2:]))

if sys.argv[1:2] == ["campaign"]:
    from benchmarks.campaign import main as campaign_main

    sys.exit(campaign_main(sys.argv[2:]))

if sys.argv[1:2] == ["fuzz"]:
    from benchmarks.fuzz import main as fuzz_main

    sys.exit(fuzz_main(sys.argv[2:]))

from benchmarks.cli import main

sys.exit(main())
