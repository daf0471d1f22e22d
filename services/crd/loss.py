"""The physics-informed CRD loss: L = (1 - α) L_GRF + α L_contact (paper, "Physics-informed loss").

* ``L_GRF`` = mean over samples of ‖(ω̇_res,pred - (ω̇_true - ω̇_nominal)) / σ‖², the paper's
  squared norm over the three BODY axes, each axis divided by σ_axis = the RMS of the residual
  target on the training set. Without σ the roll axis (smallest inertia, largest ω̇) would
  dominate pitch and yaw; with it each axis weighs the same, L_GRF ≈ 3 for a zero predictor
  and α is a trade-off between dimensionless terms.
* ``L_contact`` = the paper's binary cross-entropy, mean over samples and legs, computed from
  the logit (``binary_cross_entropy_with_logits``: same value as -[y log C + (1-y) log(1-C)],
  without log(0) at saturation).
* Without contact labels (hardware, ``--freeze-contact``) only (1 - α) L_GRF remains.
"""

from __future__ import annotations

from dataclasses import dataclass

from torch import Tensor
from torch.nn import functional


@dataclass(frozen=True)
class LossTerms:
    """The total and its parts (tensors, so ``total.backward()`` works)."""

    total: Tensor
    grf: Tensor
    contact: Tensor | None


def grf_loss(residual_pred: Tensor, residual_target: Tensor, target_scale: Tensor) -> Tensor:
    """Mean over N of Σ_axes ((pred - target) / σ)²; inputs (N, 3), σ (3,)."""
    err = (residual_pred - residual_target) / target_scale
    return (err * err).sum(dim=-1).mean()


def contact_loss(contact_logit: Tensor, contact_label: Tensor) -> Tensor:
    """Binary cross-entropy of C = sigmoid(logit) against labels in {0, 1}; mean over N and legs."""
    return functional.binary_cross_entropy_with_logits(contact_logit, contact_label)


def crd_loss(
    *,
    residual_pred: Tensor,
    residual_target: Tensor,
    target_scale: Tensor,
    contact_logit: Tensor,
    contact_label: Tensor | None,
    alpha: float,
) -> LossTerms:
    """L = (1 - α) L_GRF + α L_contact; the contact term is dropped when labels are None."""
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must be in [0, 1], got {alpha}")
    grf = grf_loss(residual_pred, residual_target, target_scale)
    if contact_label is None:
        return LossTerms((1.0 - alpha) * grf, grf, None)
    bce = contact_loss(contact_logit, contact_label)
    return LossTerms((1.0 - alpha) * grf + alpha * bce, grf, bce)
