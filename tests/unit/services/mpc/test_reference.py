"""The MPC's answers stay bit-identical to the frozen reference (reference.py, the .npz).

A failure names the scenario and mode, the first reply that differs and the largest difference
among the stored sampled replies. If the change of outputs is intended, regenerate the reference
(``python -m tests.unit.services.mpc.reference``) and say why in the commit.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from shared.messages import ControllerMode
from tests.unit.services.mpc import reference


@pytest.fixture(scope="module")
def stored() -> dict[str, Any]:
    return reference.load()


@pytest.mark.parametrize("mode", reference.MODES)
@pytest.mark.parametrize("scenario", reference.SCENARIOS)
def test_replies_are_bit_identical_to_the_reference(
    stored: dict[str, Any], scenario: str, mode: ControllerMode
) -> None:
    cfg, pairs = reference.inputs(stored, scenario)
    got = reference.replay(cfg, pairs, mode)
    want = stored[f"{scenario}_{mode}_digests"]
    assert len(got) == len(want) == len(pairs)
    assert all(a.all_python_floats for a in got), "a message float that is not a Python float"
    digests = np.array([a.digest for a in got], dtype=np.uint64)
    floats = np.array([a.floats for a in got[:: reference.SAMPLE_EVERY]])
    differ = np.flatnonzero(digests != want)
    if differ.size:
        max_abs = float(np.max(np.abs(floats - stored[f"{scenario}_{mode}_sample_floats"])))
        pytest.fail(
            f"{scenario}/{mode}: {differ.size} of {len(want)} replies differ, the first at "
            f"{differ[0]}; largest difference among the stored sampled replies {max_abs:.3g}"
        )
    assert np.array_equal(floats, stored[f"{scenario}_{mode}_sample_floats"])
