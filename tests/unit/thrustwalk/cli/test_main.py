"""The entry point's argument handling: vectors take negative components as typed."""

from __future__ import annotations

import pytest

from thrustwalk.cli.main import attach_negative_vectors, build_parser


@pytest.mark.parametrize(
    ("typed", "force"),
    [
        (["--force", "-20,5,0"], (-20.0, 5.0, 0.0)),
        (["--force", "-20,-5,-0.5"], (-20.0, -5.0, -0.5)),
        (["--force", "-.5,0,1e1"], (-0.5, 0.0, 10.0)),
        (["--force=-20,5,0"], (-20.0, 5.0, 0.0)),
        (["--force", "20,-5,0"], (20.0, -5.0, 0.0)),
    ],
)
def test_push_force_takes_negative_components_as_typed(
    typed: list[str], force: tuple[float, float, float]
) -> None:
    argv = ["push", *typed, "--duration", "0.5"]
    assert build_parser().parse_args(attach_negative_vectors(argv)).force == force


def test_only_vectors_after_an_option_are_attached() -> None:
    assert attach_negative_vectors(["run", "-5", "--x", "-1"]) == ["run", "-5", "--x", "-1"]
    assert attach_negative_vectors(["--a=1", "-1,2"]) == ["--a=1", "-1,2"]
    assert attach_negative_vectors(["--a", "-1,2"]) == ["--a=-1,2"]
