"""``thrustwalk run``: the real distributed episode, its JSON, and lockstep determinism."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from shared.mcap_read import iter_messages
from thrustwalk.episode import EpisodeSpec, run_episode

pytestmark = pytest.mark.integration
THRUSTWALK = str(Path(sys.executable).parent / "thrustwalk")
RUN_KEYS = {
    "scenario", "controller", "seed", "duration_s", "ticks", "fell", "fall_time_s",
    "max_abs_roll_deg", "roll_rmse_deg", "pitch_rmse_deg", "mean_thrust_n",
    "forward_distance_m", "wall_s", "rtf",
}  # fmt: skip
#: Topics whose payloads depend only on config + seed (Health and solve times carry wall time).
DETERMINISTIC = ("state", "cmd/joints", "gait/phase")


def test_run_json_has_the_documented_keys() -> None:
    out = subprocess.run(
        [THRUSTWALK, "run", "stand", "--controller", "none", "--duration", "1", "--json"],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    result = json.loads(out.stdout)
    assert set(result) >= RUN_KEYS
    assert result["ticks"] == 501 and not result["fell"]  # ticks 0..500


def _payloads(path: Path) -> dict[str, list[bytes]]:
    """Per topic, the payload sequence with the plant's lockstep resends collapsed."""
    out: dict[str, list[bytes]] = {}
    for key, _t, payload in iter_messages(path):
        name = key.split("/", 2)[2]
        if name in DETERMINISTIC:
            seq = out.setdefault(name, [])
            if not seq or seq[-1] != payload:
                seq.append(payload)
    return out


def test_same_seed_gives_identical_recordings(tmp_path: Path) -> None:
    runs = []
    for i in range(2):
        spec = EpisodeSpec(
            scenario="stand",
            controller="none",
            seed=3,
            duration_s=2.0,
            record=tmp_path / f"{i}.mcap",
        )
        run_episode(spec)
        runs.append(_payloads(tmp_path / f"{i}.mcap"))
    assert set(runs[0]) == set(DETERMINISTIC)
    assert len(runs[0]["state"]) == 1001  # ticks 0..1000
    for name in DETERMINISTIC:
        assert runs[0][name] == runs[1][name], name
