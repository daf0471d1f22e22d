"""The gait's answers stay bit-identical to the frozen reference (reference.py, the .npz).

A failure names the segment, the first answer that differs and the largest difference among
the stored full answers. If the change of outputs is intended, regenerate the reference
(``python -m tests.unit.services.gait.reference``) and say why in the commit.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from tests.unit.services.gait import reference

FloatArray = npt.NDArray[np.float64]


@pytest.fixture(scope="module")
def stored() -> tuple[dict[str, Any], dict[str, FloatArray]]:
    return reference.load()


def test_the_wild_inputs_are_the_recorded_ones(
    stored: tuple[dict[str, Any], dict[str, FloatArray]],
) -> None:
    _, data = stored
    assert reference.inputs_digest(reference.wild_inputs()) == int(data["wild_inputs_digest"][0])


@pytest.mark.parametrize("segment", reference.SEGMENTS)
def test_answers_are_bit_identical_to_the_reference(
    stored: tuple[dict[str, Any], dict[str, FloatArray]], segment: str
) -> None:
    meta, data = stored
    got = reference.answers(meta, data, segment)
    want = data[f"{segment}_digests"]
    assert len(got) == len(want)
    assert all(a.all_python_floats for a in got), "a message float that is not a Python float"
    digests = np.array([a.digest() for a in got], dtype=np.uint64)
    sampled = got[:: reference.SAMPLE_EVERY]
    floats = np.array([a.floats for a in sampled])
    flags = np.array([a.flags for a in sampled])
    differ = np.flatnonzero(digests != want)
    if differ.size:
        max_abs = float(np.max(np.abs(floats - data[f"{segment}_sample_floats"])))
        pytest.fail(
            f"{segment}: {differ.size} of {len(want)} answers differ, the first at {differ[0]}; "
            f"largest difference among the stored full answers {max_abs:.3g}"
        )
    assert np.array_equal(floats, data[f"{segment}_sample_floats"])
    assert np.array_equal(flags, data[f"{segment}_sample_flags"])
