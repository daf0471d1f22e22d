"""``python -m services.sim``: the PyBullet plant as a service (see services/sim/service.py)."""

from services.sim.service import SimService
from shared.runtime import service_main

raise SystemExit(service_main("sim", SimService))
