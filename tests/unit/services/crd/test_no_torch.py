"""The live CRD service is numpy only: importing it (and the MPC that reads its checkpoints) loads no torch.

torch costs seconds of start-up and hundreds of MB per process; the learning pipeline in
thrustwalk/learn is the only place that needs it. import-linter forbids the import statically;
this checks what actually ends up in ``sys.modules`` in a fresh interpreter.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

PROBE = "import sys, {module}; print(sorted(m for m in sys.modules if m.split('.')[0] == 'torch'))"


def _torch_modules(module: str) -> str:
    out = subprocess.run(
        [sys.executable, "-c", PROBE.format(module=module)],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    return out.stdout.strip()


@pytest.mark.parametrize(
    "module", ["services.crd.service", "services.crd.core", "services.mpc.service"]
)
def test_service_import_loads_no_torch(module: str) -> None:
    assert _torch_modules(module) == "[]"


def test_the_probe_sees_torch_where_it_is_imported() -> None:
    assert "'torch'" in _torch_modules("thrustwalk.learn.network")
