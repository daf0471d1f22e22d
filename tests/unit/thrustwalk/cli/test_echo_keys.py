"""Which key expression ``thrustwalk echo`` subscribes to for what the user typed."""

from __future__ import annotations

import pytest

from thrustwalk.cli.echo import absolute_key


@pytest.mark.parametrize(
    ("typed", "subscribed"),
    [
        ("state", "thrustwalk/husky/state"),
        ("/health/*", "thrustwalk/husky/health/*"),
        ("thrustwalk/other/cmd/**", "thrustwalk/other/cmd/**"),
        # every robot's, inside the one prefix the router admits
        ("**", "thrustwalk/**"),
        ("**/state", "thrustwalk/**/state"),
    ],
)
def test_a_typed_key_is_subscribed_under_the_stack_prefix(typed: str, subscribed: str) -> None:
    assert absolute_key(typed, "husky") == subscribed
