"""The README's "Using it" commands run top to bottom as written, in a fresh directory."""

from __future__ import annotations

import shlex
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from sea_multilink import SeaRobot
from sea_multilink.cli import main

README = Path(__file__).resolve().parents[1] / "README.md"


def readme_commands() -> list[str]:
    """The shell lines between the README's ``readme-commands`` markers (comments dropped)."""
    text = README.read_text(encoding="utf-8")
    block = text.split("<!-- readme-commands -->", 1)[1].split("<!-- /readme-commands -->", 1)[0]
    return [line.strip() for line in block.splitlines() if line.startswith("sea-multilink ")]


def test_the_block_is_there_and_covers_the_calibration_loop() -> None:
    cmds = readme_commands()
    verbs = [c.split()[1] for c in cmds]
    for verb in ("init", "simulate", "calibrate", "identify", "estimate", "control", "run"):
        assert verb in verbs, verb


@pytest.mark.slow
def test_readme_commands_run_top_to_bottom(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The first command runs as its own process (the entry point, its exit status); the
    others through the same ``main(argv)`` in this process (a fresh process per command cost
    ~5 s of imports and cache loads each, ~90 s of the suite; the files each command writes
    and the next one reads are the same).

    The calibration loop closes on its own directory, no path edited: calibrate and identify
    write into the config's calibration directory and the config then loads their values."""
    monkeypatch.chdir(tmp_path)
    first, *rest = (shlex.split(line, comments=True)[1:] for line in readme_commands())
    done = subprocess.run([sys.executable, "-m", "sea_multilink", *first], capture_output=True,
                          text=True, timeout=900)  # fmt: skip
    assert done.returncode == 0, f"{first}\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    for argv in rest:
        if argv[0] == "run":
            argv.append("--quiet")
        code = main(argv)
        printed = capsys.readouterr()
        assert code == 0, f"{argv}\n{printed.out[-2000:]}\n{printed.err[-2000:]}"
    cal = tmp_path / "calibration" / "my_rig"
    assert (cal / "acc.yaml").is_file() and (cal / "dynamics.yaml").is_file()
    assert (tmp_path / "rig.html").is_file()
    robot = SeaRobot.from_yaml(tmp_path / "configs" / "my_rig.yaml")  # calibrated by default
    dynamics = yaml.safe_load((cal / "dynamics.yaml").read_text())
    assert robot.J_m[0] == pytest.approx(dynamics["joints"]["joint"]["J_m"]["value"])  # in use
    assert robot.calibration is not None and len(robot.calibration.files) == 2
    acc = yaml.safe_load((cal / "acc.yaml").read_text())
    assert robot.config.accelerometers[0].bias[0] == pytest.approx(acc["bias"][0])
