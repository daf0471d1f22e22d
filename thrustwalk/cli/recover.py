"""``thrustwalk recover FILE [--out FILE]``: a clean, indexed MCAP from one whose writer died.

A recorder killed with SIGKILL leaves a file without summary and footer, which most readers
(Foxglove, ``mcap``'s seeking reader) refuse. Every complete chunk is still there: this command
streams them and rewrites them into a chunked, indexed file, with their original keys, schemas,
log times, sequence numbers and metadata records (the stack config, the recording file index).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from shared.mcap_read import recover


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``recover FILE [--out FILE]``."""
    parser.add_argument("file", type=Path, help="the damaged recording")
    parser.add_argument(
        "--out", type=Path, default=None, help="output file (default: FILE.recovered.mcap)"
    )


def default_out(src: Path) -> Path:
    """``run.mcap`` -> ``run.recovered.mcap`` beside it."""
    return src.with_name(f"{src.stem}.recovered{src.suffix or '.mcap'}")


def run(args: argparse.Namespace) -> int:
    """Rewrite and print what was kept; exit 1 when the input is not a readable MCAP at all."""
    src: Path = args.file
    dst: Path = args.out or default_out(src)
    if not src.is_file():
        print(f"recover: {src}: no such file")
        return 1
    try:
        result = recover(src, dst)
    except Exception as err:  # not an MCAP, unreadable header, ...
        print(f"recover: {src}: {err}")
        return 1
    state = "truncated; complete chunks kept" if result.truncated else "complete"
    print(f"{src} ({state}) -> {dst}: {result.messages} messages on {len(result.counts)} channels")
    print(f"  metadata: {', '.join(result.metadata) or 'none'}")
    for key, n in sorted(result.counts.items()):
        print(f"  {n:>8}  {key}")
    return 0
