"""The headless browser the dashboard's tests and its RTF bench drive: Debian's Chromium.

Installed by the setup (``apt-get install chromium``) and driven by Playwright; nothing is
downloaded. The flags keep it quiet and offline: no sandbox (containers and CI run as root),
no GPU (software WebGL), no background network traffic.
"""

from __future__ import annotations

from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def require_chromium() -> None:
    """Raise a clear error when the browser is not installed."""
    if not CHROMIUM.exists():
        raise FileNotFoundError(
            f"{CHROMIUM} missing: apt-get update && apt-get install -y chromium"
        )
