"""The recorder service: raw samples from Zenoh, through a bounded buffer, into MCAP files.

The Zenoh callback only stamps the sample with the receive time (wall clock, ns) and appends
``(key, time, payload)`` to a bounded buffer, so it never waits on the disk and wakes nobody;
one writer thread owns the MCAP writer and drains the buffer in batches every ``_BATCH_S``
(Health's handler time is per message, the mean of each batch). A full buffer drops the sample
and counts it in Health (``drops``), never silently. On stop the buffer is drained and the file
finished, so every received message is in it. The payload is written verbatim: what the bus
carried is what Foxglove and replay read, except ``STATE_MPC``, a copy of ``STATE`` on the MPC's
ticks, which is not recorded (``thrustwalk replay`` publishes it again from the states).
States are followed by the robot's frames for Foxglove's 3D panel at ``recorder.tf_hz``
(``services.recorder.frames``). Files rotate at ``rotate_s`` / ``rotate_bytes``; with
``max_total_bytes`` the oldest complete recordings of the same naming scheme are deleted
(:func:`retained_recordings` finds them at start), counted in Health (``deleted_files``).
"""

from __future__ import annotations

import logging
import os
import re
import socket
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Literal

import msgspec

from services.recorder.frames import FrameTransformWriter, robot_urdf
from shared.config import StackConfig
from shared.mcap_read import is_complete
from shared.runtime import ServiceBase, ServiceContext
from shared.topics import ROOT, STATE_MPC

log = logging.getLogger(__name__)
_BATCH_S = 0.02  # the writer thread drains the buffer (and applies the flush policy) this often
Item = tuple[str, int, bytes]


def recording_path(cfg: StackConfig, index: int, started: time.struct_time) -> Path:
    """File ``index`` of a recording: ``recorder.path`` or ``out_dir/name``; ``_N`` if rotated."""
    rc = cfg.recorder
    if rc.path:
        base = Path(rc.path)
    else:
        base = Path(rc.out_dir) / time.strftime(rc.name.format(robot=cfg.robot), started)
    return base if index == 0 else base.with_name(f"{base.stem}_{index}{base.suffix}")


def name_glob(name: str, robot: str) -> str:
    """The glob matching every file of the ``recorder.name`` scheme (rotated ones included):
    ``{robot}_%Y%m%d_%H%M%S.mcap`` -> ``husky_*_*.mcap``."""
    pattern = re.sub(r"%.", "*", name.replace("{robot}", robot).replace("%%", "\0"))
    pattern = re.sub(r"\*+", "*", pattern).replace("\0", "%")
    stem, dot, suffix = pattern.rpartition(".")
    return f"{stem}*{dot}{suffix}" if dot and not stem.endswith("*") else pattern


def retained_recordings(cfg: StackConfig, current: Path) -> list[Path]:
    """Complete earlier recordings that ``max_total_bytes`` counts, oldest first.

    With ``recorder.path`` set none (only this recorder's own files count); otherwise the files
    of ``recorder.name``'s scheme in the recording's directory. Files without a footer (a killed recorder's,
    waiting for ``thrustwalk recover``) are neither counted nor deleted.
    """
    rc = cfg.recorder
    if rc.path or not rc.max_total_bytes:
        return []
    found = []
    for p in current.parent.glob(name_glob(Path(rc.name).name, cfg.robot)):
        if p == current or not p.is_file() or not is_complete(p):
            continue
        found.append((p.stat().st_mtime, p.name, p))
    return [p for _, _, p in sorted(found)]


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
            tf_hz=rc.tf_hz,
            chunk_size_bytes=rc.chunk_size_bytes,
            flush_s=rc.flush_s,
            rotate_bytes=rc.rotate_bytes,
            rotate_s=rc.rotate_s,
            metadata=recording_metadata(ctx.cfg),
            zstd_level=rc.zstd_level,
            max_total_bytes=rc.max_total_bytes,
            retained=retained_recordings(ctx.cfg, recording_path(ctx.cfg, 0, started)),
        )
        self._buffer: deque[Item] = deque()  # appends and pops are atomic in CPython
        self._capacity = rc.queue_size
        self._accepting = True
        self._closing = threading.Event()
        self._ignored_after_stop = 0
        self._fault = ""
        self._prefix = f"{ROOT}/{ctx.cfg.robot}/"
        self._copy_key = STATE_MPC.key(ctx.cfg.robot)
        self._thread = threading.Thread(target=self._write_loop, name="mcap-writer", daemon=True)
        self._thread.start()
        ctx.bus.subscribe_raw(rc.key_expr, self._on_sample)
        log.info("recording %s into %s", rc.key_expr, recording_path(ctx.cfg, 0, started))

    # -- Zenoh thread: stamp and append, nothing else -----------------------------------------

    def _on_sample(self, key: str, payload: bytes) -> None:
        t_ns = time.time_ns()
        if key == self._copy_key:
            return  # a copy of a recorded state
        if not self._accepting:
            self._ignored_after_stop += 1
            return
        if len(self._buffer) >= self._capacity:
            self.ctx.bus.drops.count(key.removeprefix(self._prefix), "recorder_queue_full")
            return
        self._buffer.append((key, t_ns, payload))

    # -- writer thread --------------------------------------------------------------------------

    def _write_loop(self) -> None:
        while True:
            closing = self._closing.wait(_BATCH_S)
            self._drain()
            self._guarded(self._writer.tick)
            if closing:
                self._drain()  # what arrived while the last batch was written
                return

    def _drain(self) -> None:
        buffer, writer = self._buffer, self._writer
        n = 0
        t0 = time.perf_counter()
        while buffer:
            key, t_ns, payload = buffer.popleft()
            if self._fault:
                self.ctx.bus.drops.count(key.removeprefix(self._prefix), "write_error")
                continue
            try:
                writer.write(key, t_ns, payload)
            except Exception as err:  # disk full, permissions: report, keep counting
                self._failed(err)
                continue
            n += 1
        self.ctx.stats.record_batch(time.perf_counter() - t0, n)

    def _guarded(self, action: Callable[[], None]) -> None:
        try:
            action()
        except Exception as err:
            self._failed(err)

    def _failed(self, err: Exception) -> None:
        if not self._fault:
            log.exception("writing the recording failed")
            self._fault = f"write failed: {err}"

    # -- runtime hooks ----------------------------------------------------------------------------

    def health_extra(self) -> dict[str, float]:
        """Messages written and safely flushed, queue depth, files so far, retention."""
        w = self._writer
        return {
            "written": float(w.messages),
            "flushed": float(w.flushed_messages),
            "queue_depth": float(len(self._buffer)),
            "files": float(len(w.paths)),
            "tf_written": float(w.tf_written),
            "kept_bytes": float(w.kept_bytes),
            "deleted_files": float(w.deleted_files),
            "deleted_bytes": float(w.deleted_bytes),
        }

    def health_status(self) -> tuple[Literal["ok", "degraded", "fault"], str]:
        """``fault`` once a write failed; else ``ok`` with the current file."""
        if self._fault:
            return "fault", self._fault
        paths = self._writer.paths
        return "ok", str(paths[-1]) if paths else "waiting for the first message"

    def close(self) -> None:
        """Stop accepting, drain the buffer, finish the file (counts equal what was received)."""
        self._accepting = False
        self._closing.set()
        self._thread.join()
        self._drain()  # a callback that passed the check just before the stop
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
