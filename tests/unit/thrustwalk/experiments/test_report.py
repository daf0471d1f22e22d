"""The report's command table: a run whose eval document was replaced later is marked."""

from __future__ import annotations

import json
from pathlib import Path

from thrustwalk.experiments.report import commands_table, file_sha256, written_json


def _suite(out: Path, runs: list[dict[str, object]]) -> None:
    (out / "suite.json").write_text(json.dumps({"runs": runs}))


def _run(name: str, out: Path, wall_s: float) -> dict[str, object]:
    return {
        "eval": name,
        "command": f"thrustwalk eval {name} --out {out}",
        "exit_code": 0,
        "wall_s": wall_s,
        "json_sha256": file_sha256(written_json(name, out)),
    }


def test_documents_by_eval(tmp_path: Path) -> None:
    assert written_json("offline", tmp_path).name == "e1_offline.json"
    assert written_json("transfer", tmp_path).name == "transfer.json"
    assert file_sha256(tmp_path / "missing.json") is None


def test_unchanged_document_is_not_marked(tmp_path: Path) -> None:
    (tmp_path / "e1_offline.json").write_text('{"a": 1}')
    _suite(tmp_path, [_run("offline", tmp_path, 142.3)])
    text = "\n".join(commands_table(tmp_path))
    assert "| 142 |" in text
    assert "since replaced" not in text


def test_replaced_document_is_marked(tmp_path: Path) -> None:
    (tmp_path / "e1_offline.json").write_text('{"a": 1}')
    (tmp_path / "transfer.json").write_text('{"first": true}')
    runs = [_run("offline", tmp_path, 142.3), _run("transfer", tmp_path, 735.3)]
    _suite(tmp_path, runs)
    (tmp_path / "transfer.json").write_text('{"second": true}')  # a later, separate run
    lines = commands_table(tmp_path)
    transfer_row = next(x for x in lines if "eval transfer" in x)
    offline_row = next(x for x in lines if "eval offline" in x)
    assert "735 (document since replaced*)" in transfer_row
    assert "since replaced" not in offline_row
    assert any(x.startswith("\\* A later, separate run rewrote") for x in lines)


def test_no_suite_log_no_table(tmp_path: Path) -> None:
    assert commands_table(tmp_path) == []


def test_suite_logs_without_digests_are_read(tmp_path: Path) -> None:
    # suite.json files written before the digest existed have no json_sha256: shown unmarked.
    _suite(tmp_path, [{"eval": "push", "command": "c", "exit_code": 0, "wall_s": 29.1}])
    assert "| `c` | 0 | 29 |" in commands_table(tmp_path)
