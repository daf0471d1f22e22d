"""``python -m services.hardware [config args] [--dry-run]``: the hardware plant as a service.

``--dry-run`` is the operator's spelling of ``--set hardware.dry_run=true`` (the config field
is the one truth; the flag only appends that override).
"""

import sys

from services.hardware.service import HardwareService
from shared.runtime import service_main

argv = sys.argv[1:]
if "--dry-run" in argv:
    argv = [a for a in argv if a != "--dry-run"] + ["--set", "hardware.dry_run=true"]
raise SystemExit(service_main("hardware", HardwareService, argv))
