"""``python -m services.crd``: the CRD inference service."""

from services.crd.service import CrdService
from shared.runtime import service_main

raise SystemExit(service_main("crd", CrdService))
