"""``thrustwalk eval all``: run every eval as its own command, log each, write the report."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from thrustwalk.experiments.report import file_sha256, write_report, written_json

#: The evals in DESIGN.md's order (E1, E2, sweep, E3, E4, E5).
SUITE = ("offline", "push", "sweep", "cat", "trot", "transfer")


def eval_args(name: str, out: Path, n_jobs: int) -> list[str]:
    """The ``thrustwalk`` arguments of one eval of the suite."""
    args = ["eval", name, "--out", str(out), "--jobs", str(n_jobs)]
    if name == "offline":
        args += ["--log-level", "WARNING"]
    else:
        args += ["--no-progress"] if not sys.stderr.isatty() else []
    return args


def run_suite(
    out: Path,
    *,
    n_jobs: int = 2,
    only: list[str] | None = None,
    report_only: bool = False,
    as_json: bool = False,
) -> int:
    """Run the evals (``only``: a subset), append to ``OUT/suite.json``, write the report."""
    names = [n for n in SUITE if only is None or n in only]
    unknown = sorted(set(only or ()) - set(SUITE))
    if unknown:
        print(f"eval all: unknown evals {unknown} (of {', '.join(SUITE)})", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    log_path = out / "suite.json"
    previous = json.loads(log_path.read_text())["runs"] if log_path.is_file() else []
    runs = {r["eval"]: r for r in previous}
    failed = 0
    for name in [] if report_only else names:
        args = eval_args(name, out, n_jobs)
        command = "thrustwalk " + " ".join(args)
        print(f"eval all: {command}", file=sys.stderr)
        t0 = time.monotonic()
        proc = subprocess.run(
            [sys.executable, "-m", "thrustwalk.cli.main", *args], stdout=sys.stderr, check=False
        )
        wall = time.monotonic() - t0
        failed += proc.returncode != 0
        runs[name] = {
            "eval": name,
            "command": command,
            "exit_code": proc.returncode,
            "wall_s": round(wall, 1),
            # Lets the report tell when a later, separate run replaced this run's document.
            "json_sha256": file_sha256(written_json(name, out)),
        }
        ordered = [runs[n] for n in SUITE if n in runs]
        log_path.write_text(json.dumps({"runs": ordered}, indent=1) + "\n")
    report = write_report(out)
    summary = {"report": str(report), "runs": [runs[n] for n in SUITE if n in runs]}
    print(json.dumps(summary) if as_json else f"wrote {report}")
    return 1 if failed else 0
