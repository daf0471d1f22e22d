"""The ``thrustwalk`` command line."""
