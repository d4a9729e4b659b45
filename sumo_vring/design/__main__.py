"""``python -m sumo_vring.design``: see :mod:`sumo_vring.design.cli`."""

from sumo_vring.design.cli import main

raise SystemExit(main())
