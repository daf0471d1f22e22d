"""Contact Residual Dynamics: per-leg network, physics-informed loss, dataset, training, service."""
