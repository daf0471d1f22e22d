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
* Optional, this project's (``crd.train.swing_jacobian_weight`` β > 0): ``L_swing`` = mean over
  samples of Σ over the legs labelled out of contact of ‖Δ_i / σ‖², Δ_i = the change of leg i's
  share of ω̇_res, I⁻¹ (d_i × C_i F_i), when its thrust feature is raised by δ newtons. The
  network models the residual as ground reaction moments; a foot in the air has none, whatever
  its prop does, so that sensitivity is zero by physics. L_GRF trains the network's values
  only, and the MPC uses its derivative ∂ω̇_res/∂f (models/README.md): without this term the
  derivative of a swinging leg is whatever the fit left (p10–p90 of its roll entry ±0.15
  rad/s² per N on held-out data, against a nominal entry of ~0.28). L = ... + β L_swing.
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
    swing: Tensor | None = None


def grf_loss(residual_pred: Tensor, residual_target: Tensor, target_scale: Tensor) -> Tensor:
    """Mean over N of Σ_axes ((pred - target) / σ)²; inputs (N, 3), σ (3,)."""
    err = (residual_pred - residual_target) / target_scale
    return (err * err).sum(dim=-1).mean()


def contact_loss(contact_logit: Tensor, contact_label: Tensor) -> Tensor:
    """Binary cross-entropy of C = sigmoid(logit) against labels in {0, 1}; mean over N and legs."""
    return functional.binary_cross_entropy_with_logits(contact_logit, contact_label)


def swing_jacobian_loss(
    leg_residual: Tensor, leg_residual_raised: Tensor, contact_label: Tensor, target_scale: Tensor
) -> Tensor:
    """Mean over N of Σ over legs out of contact of ‖Δ_i / σ‖²; residuals (N, 4, 3), labels (N, 4).

    ``leg_residual_raised`` is the same network's per-leg share with every leg's thrust feature
    raised by δ (each leg's subnet sees only its own thrust, so one pass moves all four).
    """
    delta = (leg_residual_raised - leg_residual) / target_scale
    return ((delta * delta).sum(dim=-1) * (1.0 - contact_label)).sum(dim=-1).mean()


def crd_loss(
    *,
    residual_pred: Tensor,
    residual_target: Tensor,
    target_scale: Tensor,
    contact_logit: Tensor,
    contact_label: Tensor | None,
    alpha: float,
    swing: Tensor | None = None,
    swing_weight: float = 0.0,
) -> LossTerms:
    """L = (1 - α) L_GRF + α L_contact [+ β L_swing]; the contact term is dropped when labels
    are None, the swing term when ``swing`` is None (it needs the labels too)."""
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must be in [0, 1], got {alpha}")
    if swing_weight < 0.0:
        raise ValueError(f"swing_weight must be >= 0, got {swing_weight}")
    grf = grf_loss(residual_pred, residual_target, target_scale)
    if contact_label is None:
        return LossTerms((1.0 - alpha) * grf, grf, None)
    bce = contact_loss(contact_logit, contact_label)
    total = (1.0 - alpha) * grf + alpha * bce
    if swing is not None:
        total = total + swing_weight * swing
    return LossTerms(total, grf, bce, swing)
