"""``collect --scheduler`` on a Dask cluster: the worker returns the recording, this process
writes it (no shared disk), and the episode equals a local collection's.

One short episode of the real stack (router, sim, gait, mpc, recorder as processes of the
worker), on a ``LocalCluster`` of one spawned worker on loopback, against the same episode
collected with the local pool.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from shared.mcap_read import is_complete
from tests.integration.dask_cluster import loopback_cluster
from thrustwalk.cli.main import main

pytestmark = [pytest.mark.integration, pytest.mark.slow]

SHORT = ["--set", "crd.collect.duration_s=2.0", "--set", "crd.collect.push_start_s=[0.8, 1.2]"]
VOLATILE = {"wall_s", "total_wall_s", "rtf"}


def _sidecar(out: Path) -> dict[str, object]:
    doc: dict[str, object] = json.loads((out / "episode_0000.json").read_text())
    metrics = doc.pop("metrics")
    assert isinstance(metrics, dict)
    doc["metrics"] = {k: v for k, v in metrics.items() if k not in VOLATILE}
    return doc


def test_collect_on_a_cluster_writes_what_a_local_collect_writes(tmp_path: Path) -> None:
    local, remote = tmp_path / "local", tmp_path / "remote"
    collect = ["collect", "--episodes", "1", *SHORT]
    assert main([*collect, "--out", str(local)]) == 0
    with loopback_cluster(1) as cluster:
        scheduler = cluster.scheduler_address
        assert main([*collect, "--out", str(remote), "--scheduler", scheduler]) == 0
    assert sorted(p.name for p in remote.iterdir()) == [
        "episode_0000.json",
        "episode_0000.mcap",
        "manifest.json",
    ]
    assert is_complete(remote / "episode_0000.mcap")
    assert _sidecar(remote) == _sidecar(local)
