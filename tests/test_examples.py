"""The examples run as users run them (DESIGN.md: examples are short scripts the suite runs)."""

from __future__ import annotations

import runpy
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_online_estimation_example(capsys):
    module = runpy.run_path(str(EXAMPLES / "online_estimation.py"))
    error = module["main"]()
    assert error <= 0.16  # the paper's figure, now from inside a control loop
    assert "largest |DE - true tau_ext|" in capsys.readouterr().out


def test_new_robot_example(tmp_path, capsys):
    module = runpy.run_path(str(EXAMPLES / "new_robot.py"))
    path = module["main"](tmp_path)
    assert path.is_file() and (tmp_path / "two_link.yaml").is_file()
    assert "SeaRobot('two_link', joints=['shoulder', 'elbow']" in capsys.readouterr().out
