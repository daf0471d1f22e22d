"""``OUT/README.md`` from the eval documents in OUT (``<eval>.json``, ``e1_offline.json``).

Everything in it comes from those files: tables, checks, plots, the exact commands with their
wall times and exit codes (``suite.json``), seeds, config hashes and package versions. It also
reads, when present, the 40-onset sweep of both MPCs (``OUT/sweep40/nominal.json`` and
``OUT/sweep40/crd.json``, paired trial by trial) and includes the hand-written
``OUT/reading.md`` (what the numbers mean and where they stop) verbatim.
"""

from __future__ import annotations

import hashlib
import json
import math
import shlex
from pathlib import Path
from typing import Any

from thrustwalk.experiments.criteria import RECOVERY_BAND_DEG, RECOVERY_HOLD_S
from thrustwalk.experiments.results import EvalResult, decode
from thrustwalk.experiments.tables import markdown

ORDER = ("push", "sweep", "cat", "trot", "transfer")
SECTIONS = {
    "offline": "E1 offline: ω̇ prediction on held-out episodes",
    "push": "E2 push recovery (the paper's Fig. 6)",
    "sweep": "Push-recovery sweep",
    "sweep40": "Push-recovery sweep with 40 onsets per cell (paired)",
    "cat": "E3 cat gait (1.5 Hz, narrow)",
    "trot": "E4 normal-width trot",
    "transfer": "E5 transfer to a hardware stand-in",
}


def written_json(name: str, out: Path) -> Path:
    """The eval document one eval of the suite writes into OUT."""
    return out / ("e1_offline.json" if name == "offline" else f"{name}.json")


def file_sha256(path: Path) -> str | None:
    """Hex SHA-256 of a file's bytes, or None when it does not exist."""
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


def load_results(out: Path) -> dict[str, EvalResult]:
    """Every ``OUT/<eval>.json`` that parses as an EvalResult, by eval name."""
    found: dict[str, EvalResult] = {}
    for name in ORDER:
        path = out / f"{name}.json"
        if path.is_file():
            found[name] = decode(path.read_bytes())
    return found


def _offline_section(doc: dict[str, Any]) -> list[str]:
    nom, crd, red = doc["rmse_nominal_rad_s2"], doc["rmse_crd_rad_s2"], doc["reduction_pct"]
    lines = [
        f"Model `{doc.get('model_id')}` on {len(doc.get('episodes', []))} held-out episodes "
        f"({doc.get('n_samples')} samples; {doc.get('excluded_trained_episodes', 0)} trained-on "
        "episodes excluded).",
        "",
        "| axis | nominal RMSE [rad/s²] | nominal + CRD RMSE [rad/s²] | reduction [%] |",
        "|---|---|---|---|",
    ]
    for k, axis in enumerate(("roll", "pitch", "yaw")):
        lines.append(f"| {axis} | {nom[k]:.3f} | {crd[k]:.3f} | {red[k]:.1f} |")
    if doc.get("contact_accuracy") is not None:
        lines += ["", f"Contact-prediction accuracy: {doc['contact_accuracy']:.3f}."]
    checks = doc.get("checks", {})
    lines += ["", *(f"- check `{k}`: **{'PASS' if v else 'FAIL'}**" for k, v in checks.items())]
    if (Path(doc.get("plot", "")).name or "") != "":
        lines += ["", f"![E1]({Path(doc['plot']).name})"]
    return lines


def sign_test_p(n_a: int, n_b: int) -> float:
    """Two-sided exact binomial p of n_a against n_b discordant trials (p = 1/2)."""
    n = n_a + n_b
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(n_a, n_b) + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


Trial = tuple[float, str, int]


def trial_outcomes(r: EvalResult, controller: str) -> dict[Trial, bool]:
    """recovered per (force, direction, seed) of one controller of a sweep document."""
    episodes = r.controllers[controller].episodes
    return {(e["force_n"], e["direction"], e["seed"]): bool(e["recovered"]) for e in episodes}


def paired_sweep_section(out: Path) -> list[str]:
    """The 40-onset sweep of ``OUT/sweep40/``: CRD against nominal, trial by trial."""
    folder = out / "sweep40"
    paths = {name: folder / f"{name}.json" for name in ("nominal", "crd")}
    if not all(p.is_file() for p in paths.values()):
        return []
    docs = {name: decode(p.read_bytes()) for name, p in paths.items()}
    nom, crd = trial_outcomes(docs["nominal"], "nominal"), trial_outcomes(docs["crd"], "crd")
    common = sorted(set(nom) & set(crd))
    groups: list[tuple[str, list[Trial]]] = [("all", common)]
    groups += [
        (f"{f:g} N", [t for t in common if t[0] == f]) for f in sorted({t[0] for t in common})
    ]
    groups += [(d, [t for t in common if t[1] == d]) for d in ("+y", "-y", "+x", "-x")]
    lines = [
        f"Both MPCs on the sweep's forces and directions with 40 onsets per cell, spread over one "
        f"gait period ({len(common)} paired trials). Only CRD / only nominal: trials one of them "
        "recovers and the other does not; p: two-sided sign test on those.",
        "",
        "| cell | trials | nominal | CRD | only CRD / only nominal | p |",
        "|---|---|---|---|---|---|",
    ]
    for name, trials in groups:
        n_nom, n_crd = sum(nom[t] for t in trials), sum(crd[t] for t in trials)
        only_crd = sum(crd[t] and not nom[t] for t in trials)
        only_nom = sum(nom[t] and not crd[t] for t in trials)
        lines.append(
            f"| {name} | {len(trials)} | {n_nom} | {n_crd} | {only_crd} / {only_nom} | "
            f"{sign_test_p(only_crd, only_nom):.3f} |"
        )
    lines.append("")
    for name, r in docs.items():
        model = r.controllers[name].model
        lines.append(
            f"- {name}: commit `{r.versions.get('thrustwalk_commit', '?')}`, "
            f"wall time {r.wall_s:.0f} s, config_hash `{r.controllers[name].config_hash}`"
            + (f", CRD model {model['model_id']}" if model else "")
            + f", command `{shlex.join(r.command)}`"
        )
    return lines


def _eval_section(r: EvalResult) -> list[str]:
    lines = [r.title, "", markdown(r), ""]
    lines += [f"- check `{k}`: **{'PASS' if v else 'FAIL'}**" for k, v in r.checks.items()]
    lines += [f"- {n}" for n in r.notes]
    lines += [
        f"- wall time {r.wall_s:.0f} s, backend `{r.backend}`, command `{shlex.join(r.command)}`"
    ]
    commands = r.protocol.get("commands")
    if isinstance(commands, list) and commands:
        lines += ["", "Steps run:", "", "```", *map(str, commands), "```"]
    lines += ["", *(f"![{r.eval}]({p})" for p in r.plots)]
    lines += ["", "<details><summary>protocol</summary>", ""]
    lines += [f"- `{k}`: `{json.dumps(v)}`" for k, v in r.protocol.items() if k != "commands"]
    lines += ["", "</details>"]
    return lines


def commands_table(out: Path) -> list[str]:
    """The table of ``eval all``'s runs; a run whose document was replaced since is marked."""
    path = out / "suite.json"
    if not path.is_file():
        return []
    runs = json.loads(path.read_text())["runs"]
    lines = ["| command | exit code | wall time [s] |", "|---|---|---|"]
    replaced = False
    for run in runs:
        recorded = run.get("json_sha256")
        current = file_sha256(written_json(run["eval"], out))
        stale = recorded is not None and recorded != current
        replaced |= stale
        mark = " (document since replaced*)" if stale else ""
        lines.append(f"| `{run['command']}` | {run['exit_code']} | {run['wall_s']:.0f}{mark} |")
    if replaced:
        lines += [
            "",
            "\\* A later, separate run rewrote that eval's JSON; its section below gives the "
            "wall time and command of the run whose numbers are shown.",
        ]
    return lines


def write_report(out: Path) -> Path:
    """Write ``OUT/README.md`` and return its path."""
    results = load_results(out)
    any_result = next(iter(results.values()), None)
    lines = [
        "# thrustwalk results",
        "",
        "Generated by `thrustwalk eval all --out docs/results` from the JSON documents beside "
        "this file (one per eval, one shape: per controller `metrics`, `seeds`, "
        "`config_hash`, `episodes`, `error`). Every number below is as measured; failures "
        "are listed, not dropped.",
        "",
        f"Recovery criterion (all push evals, all controllers): no fall, and |roll| back inside "
        f"±{RECOVERY_BAND_DEG:g}° for {RECOVERY_HOLD_S:g} s before the episode ends "
        "(thrustwalk/experiments/criteria.py says why).",
        "",
    ]
    commands = commands_table(out)
    if commands:
        lines += ["## Commands", "", *commands, ""]
    reading = out / "reading.md"
    if reading.is_file():
        lines += [reading.read_text().strip(), ""]
    offline = out / "e1_offline.json"
    if offline.is_file():
        lines += [
            f"## {SECTIONS['offline']}",
            "",
            *_offline_section(json.loads(offline.read_text())),
        ]
        lines += [""]
    for name in ORDER:
        if name in results:
            lines += [f"## {SECTIONS[name]}", "", *_eval_section(results[name]), ""]
        paired = paired_sweep_section(out) if name == "sweep" else []
        if paired:
            lines += [f"## {SECTIONS['sweep40']}", "", *paired, ""]
    if any_result is not None:
        lines += ["## Versions", "", "| package | version |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in any_result.versions.items()]
    path = out / "README.md"
    path.write_text("\n".join(lines).rstrip() + "\n")
    return path
