"""``python -m sumo_vring.study``: see :mod:`sumo_vring.study.cli`."""

from sumo_vring.study.cli import main

raise SystemExit(main())
