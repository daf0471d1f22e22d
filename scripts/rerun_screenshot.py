"""Picture of an exported recording in rerun's web viewer, taken by headless Chromium.

    python scripts/rerun_screenshot.py OUT.rrd docs/recording_rerun.png [--wait 600]

Serves the file with the rerun CLI bundled in the rerun-sdk wheel (``--serve-web``, loopback
only, free ports), opens the viewer in Debian's Chromium through Playwright (the flags of
``thrustwalk.browser``) and writes the PNG once the charts show their series and two pictures
``POLL_S`` apart are identical, at most ``--wait`` seconds (software WebGL renders slowly and
the viewer ingests the file frame by frame: on a loaded 2-core machine that took from 1.5 to
more than 3 minutes). The viewer shows the end of the file, so the picture is of the last
state. The viewer's process group is stopped before it returns.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import quote

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from shared.launcher import free_port, wait_for_tcp
from thrustwalk.browser import CHROMIUM, CHROMIUM_ARGS, require_chromium
from web.rerun_bridge import viewer_argv

POLL_S = 30.0


def charts_drawn(png: Path) -> bool:
    """Whether the charts (right 40 % of the picture) show coloured series, not empty axes."""
    import numpy as np  # noqa: PLC0415
    from PIL import Image  # noqa: PLC0415 (pillow comes with rerun-sdk)

    rgb = np.asarray(Image.open(png).convert("RGB"), dtype=np.float64) / 255.0
    right = rgb[:, int(rgb.shape[1] * 0.6) :]
    hi, lo = right.max(axis=2), right.min(axis=2)
    saturated = (hi - lo) / (hi + 1e-9) > 0.4
    return float(saturated.mean()) > 0.01  # drawn: ~2.7 %; empty axes: < 0.01 %


def main() -> int:
    """Serve, open, wait, shoot, stop."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rrd", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--wait", type=float, default=600.0, help="at most this many seconds")
    parser.add_argument("--width", type=int, default=1600)
    parser.add_argument("--height", type=int, default=900)
    args = parser.parse_args()
    require_chromium()
    from playwright.sync_api import sync_playwright  # noqa: PLC0415

    grpc_port, web_port = free_port(), free_port()
    viewer = subprocess.Popen(
        [*viewer_argv("127.0.0.1", grpc_port, web_port), str(args.rrd)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        env={**os.environ, "RUST_LOG": "warn"},
        start_new_session=True,
    )
    try:
        wait_for_tcp(f"tcp/127.0.0.1:{web_port}", 60.0)
        source = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
        url = f"http://127.0.0.1:{web_port}/?url={quote(source, safe='')}"
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(viewport={"width": args.width, "height": args.height})
                page.goto(url)
                args.out.parent.mkdir(parents=True, exist_ok=True)
                deadline = time.monotonic() + args.wait
                previous = b""
                while True:
                    time.sleep(POLL_S)
                    shot = page.screenshot(path=str(args.out), timeout=240_000)
                    settled = shot == previous and charts_drawn(args.out)
                    if settled or time.monotonic() > deadline:
                        break
                    previous = shot
            finally:
                browser.close()
    finally:
        os.killpg(viewer.pid, signal.SIGTERM)
        viewer.wait(10.0)
    print(f"screenshot: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
