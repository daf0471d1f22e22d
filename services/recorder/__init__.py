"""The MCAP recorder: everything on ``thrustwalk/**`` into Foxglove-ready MCAP files."""
