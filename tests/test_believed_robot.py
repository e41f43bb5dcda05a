"""Every command models the robot as the software believes it is: the config's calibration
applied for estimators, controllers and viewers, the nominal config for a simulated plant."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from sea_multilink import SeaRobot
from sea_multilink.cli import control as cli_control
from sea_multilink.cli import estimate as cli_estimate
from sea_multilink.cli import main
from sea_multilink.cli import simulate as cli_simulate
from sea_multilink.cli import view as cli_view
from sea_multilink.log import GapReport
from sea_multilink.viz import meshcat_viewer

K_IDENTIFIED = 305.0  # the rig's nominal K is 280 N·m/rad
BIAS_IDENTIFIED = [0.11, -0.12, 0.13]


class _SeenError(Exception):
    """Raised by the stand-ins once they have seen the robot a command built."""


@pytest.fixture(scope="module")
def calibrated_rig(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("believed")
    assert main(["init", "myrig", "--from", "paper_rig", "--dir", str(d)]) == 0
    cal = d / "calibration" / "myrig"
    dyn = {"kind": "sea_multilink.dynamics",
           "joints": {"joint": {"K": {"value": K_IDENTIFIED, "std_error": 0.1}}}}  # fmt: skip
    acc = {"kind": "sea_multilink.accelerometer", "bias": BIAS_IDENTIFIED,
           "mount": {"xyz": [0.28, 0.02, 0.03], "rpy": [0.1, 0.0, 0.05]}}  # fmt: skip
    (cal / "dynamics.yaml").write_text(yaml.safe_dump(dyn))
    (cal / "acc.yaml").write_text(yaml.safe_dump(acc))
    return d / "configs" / "myrig.yaml"


def test_from_yaml_applies_the_calibration_and_says_so(calibrated_rig: Path) -> None:
    robot = SeaRobot.from_yaml(calibrated_rig)
    assert robot.K[0] == K_IDENTIFIED
    assert list(robot.config.accelerometers[0].bias) == BIAS_IDENTIFIED
    assert robot.calibration is not None
    assert {f.name for f in robot.calibration.files} == {"dynamics.yaml", "acc.yaml"}
    assert "K of every joint (1)" in robot.calibration.describe()
    nominal = SeaRobot.from_yaml(calibrated_rig, calibrated=False)
    assert nominal.K[0] == 280.0 and nominal.calibration is None


def test_commands_use_the_calibrated_robot_and_a_nominal_plant(
    calibrated_rig: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: dict[str, Any] = {}

    def stop(key: str, robot: Any, **extra: Any) -> None:
        seen[key] = robot
        seen.update({f"{key}.{k}": v for k, v in extra.items()})
        raise _SeenError

    monkeypatch.setattr(cli_estimate, "read_log", lambda *a, **k: None)
    monkeypatch.setattr(cli_estimate, "checked_log", lambda robot, log, *a, **k: log)
    monkeypatch.setattr(cli_estimate, "long_log_lines", lambda log, args: [])  # no log here
    monkeypatch.setattr(cli_estimate, "gap_report", lambda log: GapReport(0, 0, None))
    monkeypatch.setattr(cli_estimate, "warm_up", lambda robot, log, settings, **k: None)
    monkeypatch.setattr(
        cli_estimate, "estimate_log", lambda robot, *a, **k: stop("estimate", robot)
    )
    monkeypatch.setattr(
        cli_control, "run_force_step", lambda robot, **k: stop("control", robot, plant=k["plant"])
    )
    monkeypatch.setattr(cli_view, "read_log", lambda *a, **k: None)
    # view imports the viewer when it runs (the viz extra is optional): patch it at its home
    monkeypatch.setattr(meshcat_viewer, "SeaViewer", lambda robot, **k: stop("view", robot))
    monkeypatch.setattr(cli_simulate, "_simulate", lambda robot, *a, **k: stop("simulate", robot))
    cfg = str(calibrated_rig)
    for argv in (
        ["estimate", cfg, "log.csv", "--out", "est.csv", "--quiet"],
        ["control", cfg],
        ["view", cfg, "log.csv", "--save", "x.html"],
        ["simulate", cfg, "--out", "x.csv", "--quiet"],
    ):
        with pytest.raises(_SeenError):
            main(argv)
    for believed in ("estimate", "control", "view"):
        assert seen[believed].K[0] == K_IDENTIFIED, believed
        assert list(seen[believed].config.accelerometers[0].bias) == BIAS_IDENTIFIED
    assert seen["control.plant"].K[0] == 280.0  # the simulated plant: the nominal config
    assert seen["simulate"].K[0] == 280.0


@pytest.mark.parametrize("forced", [False, True])
def test_a_calibration_that_failed_its_guard_is_applied_only_when_forced(
    tmp_path: Path, forced: bool
) -> None:
    """calibrate writes the file of a fit that failed the fit-quality guard (with passed:
    false); the commands that read the config leave it out, and say so, unless calibrate's
    --force accepted it (forced: true)."""
    assert main(["init", "myrig", "--from", "paper_rig", "--dir", str(tmp_path)]) == 0
    acc = {"kind": "sea_multilink.accelerometer", "bias": BIAS_IDENTIFIED,
           "mount": {"xyz": [0.28, 0.02, 0.03], "rpy": [0.1, 0.0, 0.05]},
           "fit_quality": {"ratio": [1.0, 5.4, 1.2], "limit": 3.0, "passed": False,
                           "forced": forced}}  # fmt: skip
    (tmp_path / "calibration" / "myrig" / "acc.yaml").write_text(yaml.safe_dump(acc))
    robot = SeaRobot.from_yaml(tmp_path / "configs" / "myrig.yaml")
    nominal = SeaRobot.from_yaml(tmp_path / "configs" / "myrig.yaml", calibrated=False)
    assert robot.calibration is not None
    text = robot.calibration.describe()
    if forced:
        assert list(robot.config.accelerometers[0].bias) == BIAS_IDENTIFIED
        assert "mount and bias of acc" in text and "not applied" not in text
    else:
        assert robot.config.accelerometers[0] == nominal.config.accelerometers[0]
        assert "warning: acc not applied (config's mount and bias used)" in text
        assert "failed the fit-quality guard (residual up to 5.4 x what the spec explains" in text
        assert "--force" in text


def test_the_calibration_line_names_which_joints_k_came_from_identification(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A dynamics.yaml with K of one of arm3's three joints (identify left the others out) and
    J_m of all three: the line said "J_m, K of 3 joint(s)"; it names the joints of each
    parameter and the ones that keep the config's value, as the applied values show."""
    assert main(["init", "myarm", "--from", "arm3", "--dir", str(tmp_path)]) == 0
    joints = {
        "base_yaw": {"J_m": {"value": 0.31, "std_error": 0.01}},
        "shoulder": {
            "K": {"value": 1850.0, "std_error": 2.0},
            "J_m": {"value": 0.46, "std_error": 0.01},
        },
        "elbow": {"J_m": {"value": 0.081, "std_error": 0.001}},
    }  # fmt: skip
    (tmp_path / "calibration" / "myarm" / "dynamics.yaml").write_text(
        yaml.safe_dump({"kind": "sea_multilink.dynamics", "joints": joints})
    )
    robot = SeaRobot.from_yaml(tmp_path / "configs" / "myarm.yaml")
    assert list(robot.K) == [1200.0, 1850.0, 600.0] and list(robot.J_m) == [0.31, 0.46, 0.081]
    assert robot.calibration is not None
    line = robot.calibration.describe()
    assert "K of shoulder (the config's for base_yaw, elbow)" in line
    assert "J_m of every joint (3)" in line and "3 joint(s)" not in line
    assert main(["check", str(tmp_path / "configs" / "myarm.yaml")]) == 0
    assert line in capsys.readouterr().out  # what check and estimate print
