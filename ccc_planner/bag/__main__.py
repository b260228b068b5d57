"""``python -m ccc_planner.bag``: the same as ``ccc-bag``."""

from ccc_planner.bag.cli import main

raise SystemExit(main())
