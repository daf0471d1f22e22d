"""The paper's Fig. 5: ω̇ per axis over time, ground truth vs nominal vs nominal + CRD (Agg)."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

from thrustwalk.learn.residual_error import AXES

matplotlib.use("Agg")

FloatArray = npt.NDArray[np.float64]


def plot_offline(
    path: Path,
    t_s: FloatArray,
    true: FloatArray,
    nominal: FloatArray,
    crd: FloatArray,
    *,
    title: str,
    rmse: tuple[list[float], list[float]],
) -> Path:
    """Three panels (ω̇ about body x, y, z) written to ``path``; ``rmse`` = (nominal, CRD)."""
    rmse_nominal, rmse_crd = rmse

    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(t_s, true[:, k], color="black", lw=1.2, label="ground truth (sim)")
        ax.plot(t_s, nominal[:, k], color="tab:blue", lw=1.0, alpha=0.85, label="nominal")
        ax.plot(t_s, crd[:, k], color="tab:red", lw=1.0, alpha=0.85, label="nominal + CRD")
        ax.set_ylabel(f"{AXES[k]} ω̇ [rad/s²]")
        ax.set_title(
            f"{AXES[k]}: RMSE over all held-out episodes: nominal {rmse_nominal[k]:.2f}, "
            f"nominal + CRD {rmse_crd[k]:.2f} rad/s²",
            fontsize=9,
            loc="left",
        )
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8, ncol=3)
    axes[-1].set_xlabel("sim time [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
