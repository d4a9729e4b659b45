"""``python -m sumo_vring.energy``: the Fig. 6 energy study, kept under this name for earlier scripts; the
study lives in :mod:`sumo_vring.energy_study` (``python -m sumo_vring.energy_study``)."""

from sumo_vring.energy_study import main

raise SystemExit(main())
