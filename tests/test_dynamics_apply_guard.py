"""A dynamics.yaml whose training fit or validation failed (the identified model does not
explain its data: a contact in the training log, a wrong URDF) is refused by the commands
that read the config, naming the file, the field and its value, unless ``identify --force``
accepted it (``forced: true``). Before, such a file was applied as any other (issue 11)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from sea_multilink import SeaRobot
from sea_multilink.cli import identification as cli_identification
from sea_multilink.cli import main
from sea_multilink.errors import IdentificationError
from sea_multilink.identification.results import DynamicsResult, JointDynamics, ParameterValue
from sea_multilink.robot.calibration import read_result

K_IDENTIFIED = 1850.0  # arm3's shoulder: 1800 N·m/rad nominal


def _side(ratio: float) -> dict[str, Any]:
    """One side of a validation entry as validate_dynamics writes it."""
    return {"rms_error": 0.02 * ratio, "expected_rms": 0.02, "ratio": ratio,
            "relative_rms": 0.004 * ratio, "passed": ratio <= 3.0, "max_error": 0.1}  # fmt: skip


def _entries(link_ratio: float) -> dict[str, Any]:
    return {j: {"link": _side(link_ratio if j == "shoulder" else 1.1), "motor": _side(0.9)}
            for j in ("base_yaw", "shoulder", "elbow")}  # fmt: skip


@pytest.fixture
def myarm(tmp_path: Path) -> Path:
    assert main(["init", "myarm", "--from", "arm3", "--dir", str(tmp_path)]) == 0
    return tmp_path


def _write(d: Path, **extra: Any) -> Path:
    dyn = {"kind": "sea_multilink.dynamics",
           "joints": {"shoulder": {"K": {"value": K_IDENTIFIED, "std_error": 2.0}}},
           "training_fit": _entries(1.2), "validation": _entries(1.3), **extra}  # fmt: skip
    f = d / "calibration" / "myarm" / "dynamics.yaml"
    f.write_text(yaml.safe_dump(dyn))
    return f


@pytest.mark.parametrize("run", ["training_fit", "validation"])
def test_a_failed_dynamics_result_is_refused_naming_file_field_and_value(
    myarm: Path, run: str
) -> None:
    f = _write(myarm, **{run: _entries(245.0)})
    with pytest.raises(IdentificationError) as e:
        SeaRobot.from_yaml(myarm / "configs" / "myarm.yaml")
    msg = str(e.value)
    assert Path(msg.split(": ")[0]).resolve() == f.resolve()  # the file, first
    assert f"{run}.shoulder.link.passed: false (RMS error 245 x what the noise explains" in msg
    assert "98.00 % of the torque RMS" in msg
    assert "base_yaw" not in msg  # the sides that passed are not named
    assert "identify ... --force" in msg
    # the nominal robot (what identify and calibrate load) is not blocked by it
    assert SeaRobot.from_yaml(myarm / "configs" / "myarm.yaml", calibrated=False).K[1] == 1800.0


@pytest.mark.parametrize("forced", [False, True])
def test_a_result_that_passed_or_was_forced_is_applied(myarm: Path, forced: bool) -> None:
    failing = {"training_fit": _entries(245.0), "forced": True} if forced else {}
    _write(myarm, **failing)
    robot = SeaRobot.from_yaml(myarm / "configs" / "myarm.yaml")
    assert robot.K[1] == K_IDENTIFIED


def _fake_result(link_ratio: float) -> DynamicsResult:
    K = ParameterValue(K_IDENTIFIED, 2.0)
    return DynamicsResult(
        robot="myarm",
        joints=[JointDynamics(name="shoulder", params={"K": K})],
        link_parameters=None, base={}, sources={"log": "exc.csv"}, date="2026-12-17",
        training_fit=_entries(link_ratio), validation={},
    )  # fmt: skip


def _identify(myarm: Path, monkeypatch: pytest.MonkeyPatch, ratio: float, force: bool) -> int:
    """`identify` on myarm with a fit whose training-fit ratio is ``ratio`` (the fit itself
    replaced), with or without --force; its exit code."""
    monkeypatch.setattr(cli_identification, "_read_checked", lambda *a, **k: None)
    monkeypatch.setattr(cli_identification, "identify_dynamics",
                        lambda *a, **k: _fake_result(ratio))  # fmt: skip
    log = myarm / "exc.csv"
    log.write_text("t\n")
    cfg = str(myarm / "configs" / "myarm.yaml")
    return main(["identify", cfg, str(log), *(["--force"] if force else [])])


@pytest.mark.parametrize("force", [False, True])
def test_identify_records_whether_force_accepted_a_failed_fit(
    myarm: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
    force: bool,
) -> None:  # fmt: skip
    """identify's wiring (the fit itself is test_identification's): a failed training fit
    exits 1 either way; the file says forced: true only with --force, and only then is it
    applied."""
    cfg = str(myarm / "configs" / "myarm.yaml")
    assert _identify(myarm, monkeypatch, 245.0, force) == 1
    err = capsys.readouterr().err
    f = myarm / "calibration" / "myarm" / "dynamics.yaml"
    assert read_result(f)["forced"] is force
    if force:
        assert "accepted with --force" in err
        assert SeaRobot.from_yaml(cfg).K[1] == K_IDENTIFIED
    else:
        assert "refuse it unless identify's --force accepts it" in err
        with pytest.raises(IdentificationError, match=r"training_fit\.shoulder\.link\.passed"):
            SeaRobot.from_yaml(cfg)


def test_identify_does_not_mark_a_passing_result_forced(
    myarm: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert _identify(myarm, monkeypatch, 1.2, True) == 0
    assert read_result(myarm / "calibration" / "myarm" / "dynamics.yaml")["forced"] is False
