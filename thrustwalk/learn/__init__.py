"""The CRD learning pipeline: collection plan, dataset, loss, training, ensembling, calibration, E1."""
