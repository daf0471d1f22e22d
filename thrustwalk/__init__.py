"""The applications above the services: the CLI, experiments, benchmarks, the CRD learning pipeline."""
