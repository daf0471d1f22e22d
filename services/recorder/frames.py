"""The recorder's Foxglove channel: the robot's frames from every recorded RobotState.

:class:`FrameTransformWriter` is the recorder's rotating MCAP writer plus one thing: after it
writes a message of a ``thrustwalk/<robot>/state`` key, it writes that state's
``foxglove.FrameTransforms`` (:mod:`shared.foxglove`) on ``thrustwalk/<robot>/tf``, with the
same log time, on a channel registered with Foxglove's JSON schema in every file. The state
itself is written first and verbatim, so the recording never depends on this channel: a state
that cannot be converted is kept without its frames and counted in ``tf_skipped``. Frames that
arrive from the bus (``thrustwalk replay`` republishes a recording's) are not written, only
counted in ``tf_ignored``: the states they came from are, and get their frames here, once.

``tf_hz`` (> 0) thins the frames, not the states: a state gets its frames when its log time is
at least ``1/tf_hz`` after the last state of its robot that got them (and the first state of
every file does), so the 3D panel moves at ``tf_hz`` while every state stays recorded. Skipped
states cost no decoding. 0 writes frames for every state.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

import msgspec

from shared.config import StackConfig
from shared.config.robot import load_robot_params
from shared.foxglove import (
    SCHEMA_ENCODING,
    SCHEMA_NAME,
    FrameTransforms,
    is_tf_key,
    schema_data,
    tf_key,
)
from shared.mcap_io import McapFileWriter
from shared.mcap_rotation import RotatingWriter
from shared.messages import RobotState
from shared.topics import STATE, topic_for_key

log = logging.getLogger(__name__)


def robot_urdf(cfg: StackConfig) -> Path:
    """The URDF of the config's robot: the links whose frames are written."""
    return load_robot_params(cfg.path(cfg.robot_model)).urdf_path(Path(cfg.configs_dir))


class FrameTransformWriter(RotatingWriter):
    """A :class:`RotatingWriter` that also writes ``thrustwalk/<robot>/tf`` for each state."""

    def __init__(
        self,
        path_for: Callable[[int], Path],
        *,
        urdf_path: Path,
        tf_hz: float = 0.0,
        **kwargs: Any,
    ) -> None:
        super().__init__(path_for, **kwargs)
        self._tf_period_ns = round(1e9 / tf_hz) if tf_hz > 0 else 0
        self._tf_last_ns: dict[str, int] = {}  # tf key -> log time of its last frames
        self._frames = FrameTransforms(urdf_path)
        self._decode = msgspec.json.Decoder(RobotState).decode
        self._schema = schema_data()
        self._tf_keys: dict[str, str | None] = {}  # key -> its tf key (None: not a state)
        self._schema_id = 0
        self._channels: set[str] = set()  # tf channels of the current file
        self.tf_written = 0
        self.tf_skipped = 0
        self.tf_ignored = 0
        self.tf_thinned = 0  # states without frames because of tf_hz

    def _open(self) -> McapFileWriter:
        f = super()._open()
        self._schema_id = f.add_schema(SCHEMA_NAME, SCHEMA_ENCODING, self._schema)
        self._channels = set()
        self._tf_last_ns = {}  # every file starts with frames
        return f

    def _tf_key(self, key: str) -> str | None:
        if key not in self._tf_keys:
            is_state = topic_for_key(key) is STATE
            self._tf_keys[key] = tf_key(key.split("/")[1]) if is_state else None
        return self._tf_keys[key]

    def write(self, key: str, log_time_ns: int, payload: bytes) -> None:
        """Append one message; after a state, its frames (in the same file); then the policies."""
        if is_tf_key(key):
            self.tf_ignored += 1
            return
        f = self.append(key, log_time_ns, payload)
        tf = self._tf_key(key)
        if tf is not None:
            self._write_frames(f, tf, log_time_ns, payload)
        self.tick()

    def _write_frames(self, f: McapFileWriter, tf: str, log_time_ns: int, payload: bytes) -> None:
        if self._tf_period_ns:
            last = self._tf_last_ns.get(tf)
            if last is not None and log_time_ns - last < self._tf_period_ns:
                self.tf_thinned += 1
                return
        try:
            frames = self._frames.encode(self._decode(payload), log_time_ns)
        except (msgspec.DecodeError, msgspec.ValidationError, ValueError) as err:
            if not self.tf_skipped:
                log.warning("a state got no frames on %s (%s); later ones counted", tf, err)
            self.tf_skipped += 1
            return
        if tf not in self._channels:
            f.add_channel(tf, self._schema_id)
            self._channels.add(tf)
        self.append(tf, log_time_ns, frames)
        self._tf_last_ns[tf] = log_time_ns
        self.tf_written += 1
