"""The physics-informed loss against a case computed by hand."""

from __future__ import annotations

import math

import pytest
import torch

from thrustwalk.learn.loss import crd_loss, swing_jacobian_loss

LN3 = math.log(3.0)


def _case(alpha: float, labels: bool = True) -> tuple[float, float, float | None]:
    terms = crd_loss(
        residual_pred=torch.tensor([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]]),
        residual_target=torch.tensor([[0.0, 2.0, 1.0], [1.0, -1.0, 0.0]]),
        target_scale=torch.tensor([1.0, 2.0, 1.0]),
        contact_logit=torch.tensor([[0.0, LN3, -LN3, 0.0], [LN3, LN3, LN3, LN3]]),
        contact_label=torch.tensor([[1.0, 1.0, 0.0, 0.0], [1.0, 0.0, 1.0, 0.0]])
        if labels
        else None,
        alpha=alpha,
    )
    return (
        float(terms.total),
        float(terms.grf),
        None if terms.contact is None else float(terms.contact),
    )


def test_hand_computed() -> None:
    # L_GRF: errors / sigma = (1, 0, 2) and (-1, 0.5, 0): squared norms 5 and 1.25, mean 3.125.
    # BCE: C = 0.5, 0.75, 0.25, 0.5 | 0.75 x 4 against labels 1 1 0 0 | 1 0 1 0:
    #   -[ln .5 + ln .75 + ln .75 + ln .5 + ln .75 + ln .25 + ln .75 + ln .25] / 8
    #   = (6 ln 2 + 4 ln(4/3)) / 8
    bce = (6 * math.log(2) + 4 * math.log(4 / 3)) / 8
    total, grf, contact = _case(alpha=0.25)
    assert grf == pytest.approx(3.125)
    assert contact == pytest.approx(bce)
    assert total == pytest.approx(0.75 * 3.125 + 0.25 * bce)


def test_without_labels_only_the_force_term() -> None:
    total, grf, contact = _case(alpha=0.25, labels=False)
    assert contact is None
    assert total == pytest.approx(0.75 * 3.125) and grf == pytest.approx(3.125)


def test_alpha_outside_unit_interval_is_refused() -> None:
    with pytest.raises(ValueError, match="alpha"):
        _case(alpha=1.5)


def test_swing_term_counts_only_the_legs_out_of_contact() -> None:
    # two samples; per-leg shares (N, 4, 3) before and after the thrust step
    base = torch.zeros(2, 4, 3)
    raised = torch.zeros(2, 4, 3)
    raised[0, 0] = torch.tensor([2.0, 0.0, 0.0])  # leg 0 moves, in contact: not counted
    raised[0, 1] = torch.tensor([2.0, 2.0, 0.0])  # leg 1 moves, out of contact: (1, 1, 0) / σ
    raised[1, 3] = torch.tensor([0.0, 0.0, 3.0])  # leg 3 moves, out of contact: (0, 0, 3)
    label = torch.tensor([[1.0, 0.0, 1.0, 1.0], [1.0, 1.0, 1.0, 0.0]])
    scale = torch.tensor([2.0, 2.0, 1.0])
    value = swing_jacobian_loss(base, raised, label, scale)
    assert float(value) == pytest.approx((2.0 + 9.0) / 2)


def _zero_case(swing: torch.Tensor | None, swing_weight: float) -> float:
    """Total of a case whose L_GRF is 0 and α = 0: only the swing term can contribute."""
    terms = crd_loss(
        residual_pred=torch.zeros(1, 3),
        residual_target=torch.zeros(1, 3),
        target_scale=torch.ones(3),
        contact_logit=torch.zeros(1, 4),
        contact_label=torch.ones(1, 4),
        alpha=0.0,
        swing=swing,
        swing_weight=swing_weight,
    )
    return float(terms.total)


def test_swing_term_enters_the_total_with_its_weight() -> None:
    assert _zero_case(None, 5.0) == 0.0
    assert _zero_case(torch.tensor(0.4), 5.0) == pytest.approx(2.0)
    with pytest.raises(ValueError, match="swing_weight"):
        _zero_case(torch.tensor(0.4), -1.0)
