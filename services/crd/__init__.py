"""Contact Residual Dynamics inference service: features, numpy network, ensemble mean."""
