"""``thrustwalk calibrate`` against the emulated servos: offsets recovered, nothing written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from shared.config.hardware import load_calibration
from shared.layout import JOINT_NAMES
from thrustwalk.cli.main import main

pytestmark = pytest.mark.integration
TRUE_OFFSETS = {name: 1950 + 17 * i for i, name in enumerate(JOINT_NAMES)}


def test_calibrate_joints_recovers_the_zero_offsets(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    link = tmp_path / "thrustwalk-cal-dxl0"
    common = [
        "--set", "robot=cal",
        "--set", f"hardware.servo.buses=[{{port: {link}, joints: [{', '.join(JOINT_NAMES)}]}}]",
        "--set", "hardware.servo.reply_margin_ms=25",
        "--set", f"hardware.emulator.link_dir={tmp_path}",
        "--set", "hardware.fc.url=udpin:127.0.0.1:9",  # the FC emulator sends into the void
    ]  # fmt: skip
    truth = (
        "{" + ", ".join(f"{n}: {{zero_offset_ticks: {t}}}" for n, t in TRUE_OFFSETS.items()) + "}"
    )
    emu = subprocess.Popen(
        [
            *(sys.executable, "-m", "services.hardware.emulators", *common),
            *("--set", f"hardware.calibration.joints={truth}"),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert emu.stdout is not None and emu.stdout.readline().startswith("READY")
        out = tmp_path / "calibration.yaml"
        code = main(
            ["calibrate", "joints", "--pose", "stand", "--write", "--out", str(out), *common]
        )
        assert code == 0, capsys.readouterr()
        cal = load_calibration(out)
        assert cal.calibrated and "stand pose" in cal.note
        got = {n: j.zero_offset_ticks for n, j in cal.joints.items()}
        assert all(abs(got[n] - TRUE_OFFSETS[n]) <= 1 for n in JOINT_NAMES), got
        capsys.readouterr()
        assert main(["calibrate", "check", "--seconds", "0.6", *common]) == 0
        assert capsys.readouterr().out.splitlines()[0].split() == list(JOINT_NAMES)
    finally:
        emu.terminate()
        emu.wait(10.0)
