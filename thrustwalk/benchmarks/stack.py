"""``thrustwalk bench --only stack``: the whole picture in one run, against ``machine_ref_us``.

In this order, so the in-process figures are taken before any stack loads the machine:

* the per-component entries (``COMPONENTS``), each in a process of its own (as each runs in the
  stack: no other component's modules or heap beside it), each with the ``machine_ref_us`` of
  its own process;
* ``inproc_rtf``: the in-process chain (``thrustwalk.experiments.inproc``) on the trot, nominal
  and CRD, in a process of its own;
* ``stack_lockstep_rtf``: ``thrustwalk run trot --controller crd --json`` (every service its own
  process, lockstep), its ``rtf``;
* ``stack_realtime`` (and ``stack_realtime_page`` with ``--page``): ``thrustwalk up`` in
  realtime (``thrustwalk.benchmarks.realtime``).

Every child runs in a process group of its own and is stopped by it; an entry that fails is
reported with its error and the others still run.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from typing import Any

from shared.launcher import signal_group

#: Per-component entries, in the order they run (each is also ``--only NAME`` on its own).
COMPONENTS = ("sim_tick_us", "gait_tick_us", "crd_predict_us", "mpc_step_us_h20", "state_codec_us")
THRUSTWALK = [sys.executable, "-m", "thrustwalk.cli.main"]
#: The lockstep episode ``stack_lockstep_rtf`` runs.
LOCKSTEP_RUN = ("run", "trot", "--controller", "crd", "--json", "--quiet")


def run_child(argv: list[str], timeout_s: float) -> str:
    """Run ``argv`` in a process group of its own; its stdout. Raise RuntimeError on failure."""
    proc = subprocess.Popen(
        argv,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        signal_group(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=10.0)
        raise RuntimeError(f"{' '.join(argv[2:])}: still running after {timeout_s:.0f} s") from None
    finally:
        signal_group(proc.pid, signal.SIGKILL)  # whatever it left in its group
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv[2:])}: exit code {proc.returncode}\n{err[-2000:]}")
    return out


def last_json(text: str) -> dict[str, Any]:
    """The JSON object a command printed: the whole output, else its last line that is one."""
    try:
        obj = json.loads(text)
    except json.JSONDecodeError:
        for line in reversed(text.splitlines()):
            if line.startswith("{"):
                obj = json.loads(line)
                break
        else:
            raise ValueError(f"no JSON object in the output: {text[-500:]!r}") from None
    if not isinstance(obj, dict):
        raise ValueError(f"not a JSON object: {text[-500:]!r}")
    return obj


def bench_child(name: str, args: argparse.Namespace, timeout_s: float = 600.0) -> dict[str, Any]:
    """``thrustwalk bench --only NAME --json`` in a process of its own: its entries, with that
    process's ``machine_ref_us`` inside the entry named ``name``."""
    argv = [*THRUSTWALK, "bench", "--json", "--only", name, "--n", str(args.n)]
    got = last_json(run_child(argv, timeout_s))
    ref = got.pop("machine_ref_us", None)
    entry = got.get(name)
    if isinstance(entry, dict):
        entry["machine_ref_us"] = ref
    return got


def bench_inproc_rtf(_args: argparse.Namespace) -> dict[str, Any]:
    """``inproc_rtf``: sim seconds per wall second of the in-process chain on the trot."""
    from thrustwalk.episode import EpisodeSpec  # noqa: PLC0415
    from thrustwalk.experiments.inproc import run_inproc  # noqa: PLC0415

    out: dict[str, Any] = {}
    for controller in ("nominal", "crd"):
        m = run_inproc(EpisodeSpec(scenario="trot", controller=controller)).metrics
        out[controller] = m["rtf"]
        out[f"{controller}_wall_s"] = m["wall_s"]
        out["sim_time_s"] = m["sim_time_s"]
    return {"inproc_rtf": out}


def bench_lockstep_rtf(_args: argparse.Namespace) -> dict[str, Any]:
    """``stack_lockstep_rtf``: ``thrustwalk run trot --controller crd --json``'s rtf."""
    t0 = time.monotonic()
    m = last_json(run_child([*THRUSTWALK, *LOCKSTEP_RUN], timeout_s=900.0))
    return {
        "stack_lockstep_rtf": {
            "rtf": m["rtf"],
            "wall_s": m["wall_s"],
            "sim_time_s": m["sim_time_s"],
            "fell": m["fell"],
            "command_wall_s": round(time.monotonic() - t0, 1),
            "command": "thrustwalk " + " ".join(LOCKSTEP_RUN),
            "load1": round(os.getloadavg()[0], 2),
        }
    }


def bench_realtime(args: argparse.Namespace) -> dict[str, Any]:
    """``stack_realtime`` (``--page``: also ``stack_realtime_page``)."""
    from thrustwalk.benchmarks.realtime import run_realtime  # noqa: PLC0415

    return run_realtime(
        window_s=args.window,
        warmup_s=args.warmup,
        with_page=args.page,
        log_out=sys.stderr if args.verbose else None,
    )


def bench_realtime_page(args: argparse.Namespace) -> dict[str, Any]:
    """``stack_realtime_page`` (with ``stack_realtime``, the closed window before it)."""
    return bench_realtime(argparse.Namespace(**{**vars(args), "page": True}))


def _guarded(name: str, fn: Any, *fn_args: Any) -> dict[str, Any]:
    print(f"bench stack: {name} ...", file=sys.stderr, flush=True)
    t0 = time.monotonic()
    try:
        got: dict[str, Any] = fn(*fn_args)
    except Exception as err:  # reported in the JSON; the other entries still run
        return {name: {"error": f"{type(err).__name__}: {err}"}}
    print(f"bench stack: {name} done in {time.monotonic() - t0:.0f} s", file=sys.stderr)
    return got


def bench_stack(args: argparse.Namespace) -> dict[str, Any]:
    """Every entry of the module docstring, in its order."""
    out: dict[str, Any] = {}
    for name in COMPONENTS:
        out.update(_guarded(name, bench_child, name, args))
    out.update(_guarded("inproc_rtf", bench_child, "inproc_rtf", args))
    out.update(_guarded("stack_lockstep_rtf", bench_lockstep_rtf, args))
    out.update(_guarded("stack_realtime", bench_realtime, args))
    return out
