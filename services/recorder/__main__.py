"""``python -m services.recorder``: record the bus into MCAP (see services/recorder/service.py)."""

from services.recorder.service import RecorderService
from shared.runtime import service_main

raise SystemExit(service_main("recorder", RecorderService))
