"""E5's cache key: a fine-tuned model is reused only for the same recipe."""

from __future__ import annotations

from thrustwalk.experiments.transfer import _overrides_suffix


def test_no_overrides_keep_the_earlier_names() -> None:
    assert _overrides_suffix(()) == ""


def test_a_changed_recipe_gets_its_own_name() -> None:
    a = _overrides_suffix(("crd.train.lr=0.0001",))
    b = _overrides_suffix(("crd.train.lr=0.0003",))
    assert a.startswith("_") and len(a) == 9
    assert a != b
    assert a == _overrides_suffix(("crd.train.lr=0.0001",))
