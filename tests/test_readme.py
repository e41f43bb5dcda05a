"""The README's "Using it" commands run top to bottom as written, in a fresh directory."""

from __future__ import annotations

import shlex
import subprocess
import sys
from pathlib import Path

import pytest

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
def test_readme_commands_run_top_to_bottom(tmp_path: Path) -> None:
    for line in readme_commands():
        argv = [sys.executable, "-m", "sea_multilink", *shlex.split(line, comments=True)[1:]]
        if "run" in argv[3:4]:
            argv.append("--quiet")
        done = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=900)
        assert done.returncode == 0, f"{line}\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    assert (tmp_path / "calibration" / "my_rig" / "acc.yaml").is_file()
    assert (tmp_path / "calibration" / "my_rig" / "dynamics.yaml").is_file()
    assert (tmp_path / "rig.html").is_file()
