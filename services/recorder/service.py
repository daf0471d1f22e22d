"""The recorder service: raw samples from Zenoh, through a bounded queue, into MCAP files.

The Zenoh callback only stamps the sample with the receive time (wall clock, ns) and puts
``(key, time, payload)`` on a bounded queue, so it never waits on the disk; one writer thread
owns the MCAP writer. A full queue drops the sample and counts it in Health (``drops``), never
silently. On stop the queue is drained and the file finished, so every received message is in
it. The payload is written verbatim: what the bus carried is what Foxglove and replay read.
Each state is followed by the robot's frames for Foxglove's 3D panel (``services.recorder.frames``).
"""

from __future__ import annotations

import functools
import logging
import os
import queue
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Literal

import msgspec

from services.recorder.frames import FrameTransformWriter, robot_urdf
from shared.config import StackConfig
from shared.runtime import ServiceBase, ServiceContext
from shared.topics import ROOT

log = logging.getLogger(__name__)
_IDLE_S = 0.05  # the writer thread applies the flush policy at least this often
Item = tuple[str, int, bytes]


def recording_path(cfg: StackConfig, index: int, started: time.struct_time) -> Path:
    """File ``index`` of a recording: ``recorder.path`` or ``out_dir/name``; ``_N`` if rotated."""
    rc = cfg.recorder
    if rc.path:
        base = Path(rc.path)
    else:
        base = Path(rc.out_dir) / time.strftime(rc.name.format(robot=cfg.robot), started)
    return base if index == 0 else base.with_name(f"{base.stem}_{index}{base.suffix}")


def recording_metadata(cfg: StackConfig) -> dict[str, dict[str, str]]:
    """MCAP metadata records: who recorded what, and the full stack config (reproducibility)."""
    return {
        "thrustwalk": {
            "robot": cfg.robot,
            "key_expr": cfg.recorder.key_expr,
            "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "host": socket.gethostname(),
            "log_time": "receive time at the recorder, ns since the Unix epoch",
        },
        "stack_config": {"json": msgspec.json.encode(cfg).decode()},
    }


class RecorderService(ServiceBase):
    """Record ``recorder.key_expr`` into rotating MCAP files until stopped."""

    def __init__(self, ctx: ServiceContext) -> None:
        super().__init__(ctx)
        rc = ctx.cfg.recorder
        started = time.localtime()
        self._writer = FrameTransformWriter(  # a RotatingWriter that adds the Foxglove frames
            lambda i: recording_path(ctx.cfg, i, started),
            urdf_path=robot_urdf(ctx.cfg),
            chunk_size_bytes=rc.chunk_size_bytes,
            flush_s=rc.flush_s,
            rotate_bytes=rc.rotate_bytes,
            rotate_s=rc.rotate_s,
            metadata=recording_metadata(ctx.cfg),
        )
        self._queue: queue.Queue[Item | None] = queue.Queue(maxsize=rc.queue_size)
        self._accepting = True
        self._ignored_after_stop = 0
        self._fault = ""
        self._prefix = f"{ROOT}/{ctx.cfg.robot}/"
        self._thread = threading.Thread(target=self._write_loop, name="mcap-writer", daemon=True)
        self._thread.start()
        ctx.bus.subscribe_raw(rc.key_expr, self._on_sample)
        log.info("recording %s into %s", rc.key_expr, recording_path(ctx.cfg, 0, started))

    # -- Zenoh thread: stamp and enqueue, nothing else ----------------------------------------

    def _on_sample(self, key: str, payload: bytes) -> None:
        t_ns = time.time_ns()
        if not self._accepting:
            self._ignored_after_stop += 1
            return
        try:
            self._queue.put_nowait((key, t_ns, payload))
        except queue.Full:
            self.ctx.bus.drops.count(key.removeprefix(self._prefix), "recorder_queue_full")

    # -- writer thread --------------------------------------------------------------------------

    def _write_loop(self) -> None:
        writer = self._writer
        while True:
            try:
                item = self._queue.get(timeout=_IDLE_S)
            except queue.Empty:
                self._guarded(writer.tick)
                continue
            if item is None:
                return
            if self._fault:
                self.ctx.bus.drops.count(item[0].removeprefix(self._prefix), "write_error")
                continue
            with self.ctx.handling():
                self._guarded(functools.partial(writer.write, *item))

    def _guarded(self, action: Callable[[], None]) -> None:
        try:
            action()
        except Exception as err:  # disk full, permissions: report, keep counting
            if not self._fault:
                log.exception("writing the recording failed")
                self._fault = f"write failed: {err}"

    # -- runtime hooks ----------------------------------------------------------------------------

    def health_extra(self) -> dict[str, float]:
        """Messages written and safely flushed, queue depth, files so far."""
        return {
            "written": float(self._writer.messages),
            "flushed": float(self._writer.flushed_messages),
            "queue_depth": float(self._queue.qsize()),
            "files": float(len(self._writer.paths)),
        }

    def health_status(self) -> tuple[Literal["ok", "degraded", "fault"], str]:
        """``fault`` once a write failed; else ``ok`` with the current file."""
        if self._fault:
            return "fault", self._fault
        paths = self._writer.paths
        return "ok", str(paths[-1]) if paths else "waiting for the first message"

    def close(self) -> None:
        """Stop accepting, drain the queue, finish the file (counts equal what was received)."""
        self._accepting = False
        self._queue.put(None)
        self._thread.join()
        try:
            self._writer.close()
        except Exception:
            log.exception("finishing the recording failed")
        total = self._writer.messages
        files = ", ".join(str(p) for p in self._writer.paths) or "no file (nothing received)"
        log.info(
            "wrote %d messages to %s (pid %d); %d arrived after stop",
            total,
            files,
            os.getpid(),
            self._ignored_after_stop,
        )
