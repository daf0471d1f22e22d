"""Typed configuration: frozen structs loaded from ``configs/`` (see ``loader``)."""

from shared.config.loader import ConfigError
from shared.config.stack import CONFIGS_DIR, StackConfig, load_stack

__all__ = ["CONFIGS_DIR", "ConfigError", "StackConfig", "load_stack"]
