"""``python -m services.gait``: the Raibert gait as a service (see services/gait/service.py)."""

from services.gait.service import GaitService
from shared.runtime import service_main

raise SystemExit(service_main("gait", GaitService))
