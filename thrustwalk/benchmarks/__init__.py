"""Benchmarks run by ``thrustwalk bench`` (one module per subsystem)."""
