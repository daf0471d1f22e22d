"""Make recordings look like the hardware's: no contact sensors, so no contact labels.

Every RobotState in the copy has ``foot_contact`` and ``foot_force_world_n`` set to None (what
the hardware plant publishes); every other message and field is copied byte for byte, and each
episode's ``.json`` sidecar goes along (the MCAP metadata records, a copy of the config that
the sidecar also names, are not). The CRD dataset builder then sees unlabelled episodes
(``Samples.contact is None``), so fine-tuning CAN only use L_GRF: the contact labels are not
merely ignored by a flag, they are gone.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import msgspec

from shared.mcap_io import McapFileWriter
from shared.mcap_read import iter_records
from shared.messages import RobotState
from shared.topics import STATE, topic_for_key


@dataclass(frozen=True)
class StripResult:
    """What a strip did."""

    episodes: int
    states: int


def strip_recording(src: Path, dst: Path) -> int:
    """Copy ``src`` to ``dst`` without contact labels; returns the number of states rewritten."""
    decode = msgspec.json.Decoder(RobotState).decode
    encode = msgspec.json.Encoder().encode
    writer = McapFileWriter(dst)
    n = 0
    try:
        for rec in iter_records(src):
            payload = rec.payload
            topic = topic_for_key(rec.key)
            if topic is not None and topic.template == STATE.template:
                state = decode(payload)
                payload = encode(
                    msgspec.structs.replace(state, foot_contact=None, foot_force_world_n=None)
                )
                n += 1
            writer.write(rec.key, rec.log_time_ns, payload)
    finally:
        writer.close()
    return n


def strip_directory(src: Path, dst: Path) -> StripResult:
    """Strip every ``*.mcap`` of ``src`` into ``dst`` (sidecars and manifest copied)."""
    dst.mkdir(parents=True, exist_ok=True)
    episodes = states = 0
    for path in sorted(src.glob("*.mcap")):
        states += strip_recording(path, dst / path.name)
        sidecar = path.with_suffix(".json")
        if sidecar.is_file():
            shutil.copyfile(sidecar, dst / sidecar.name)
        episodes += 1
    manifest = src / "manifest.json"
    if manifest.is_file():
        shutil.copyfile(manifest, dst / "manifest.json")
    if episodes == 0:
        raise FileNotFoundError(f"{src}: no *.mcap recordings to strip")
    return StripResult(episodes, states)


def has_labels(path: Path) -> bool:
    """Whether any RobotState in the recording carries contact labels."""
    decode = msgspec.json.Decoder(RobotState).decode
    for rec in iter_records(path):
        topic = topic_for_key(rec.key)
        if topic is not None and topic.template == STATE.template:
            s = decode(rec.payload)
            if s.foot_contact is not None or s.foot_force_world_n is not None:
                return True
    return False
