"""``python -m services.mpc``: the thrust MPC as a service (see services/mpc/service.py)."""

from services.mpc.service import MpcService
from shared.runtime import service_main

raise SystemExit(service_main("mpc", MpcService))
