"""``python -m web``: the dashboard (the launcher maps the process name "dashboard" here)."""

from shared.runtime import service_main
from web.service import DashboardService

raise SystemExit(service_main("dashboard", DashboardService))
