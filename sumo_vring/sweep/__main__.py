"""``python -m sumo_vring.sweep``."""

from sumo_vring.sweep.cli import main

raise SystemExit(main())
