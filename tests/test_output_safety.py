"""Nothing is lost and nothing is overwritten: every file a command reads is an input that no
output replaces, an existing output is refused before any work unless ``--force``, a run
directory holds one run, and a bad input (a corrupt side file) is refused before computing."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from sea_multilink import SeaRobot
from sea_multilink.cli import main
from sea_multilink.errors import OutputError
from sea_multilink.experiments.main_job import prepare_run_dir
from sea_multilink.log import read_meta

SIM = ["--scenario", "excitation", "--duration", "0.2", "--quiet"]


@pytest.fixture(scope="module")
def rig(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of the bundled rig (its own URDF) with a calibration directory the config reads,
    and a short simulated log ``run.csv`` next to it."""
    d = tmp_path_factory.mktemp("iosafe")
    assert main(["init", "myrig", "--from", "paper_rig", "--dir", str(d)]) == 0
    cal = d / "calibration" / "myrig"
    acc = {"kind": "sea_multilink.accelerometer", "bias": [0.1, -0.1, 0.1],
           "mount": {"xyz": [0.28, 0.02, 0.03], "rpy": [0.1, 0.0, 0.05]}}  # fmt: skip
    (cal / "acc.yaml").write_text(yaml.safe_dump(acc))
    cfg = d / "configs" / "myrig.yaml"
    assert main(["simulate", str(cfg), *SIM, "--out", str(d / "run.csv")]) == 0
    return cfg


def test_no_output_replaces_the_urdf_or_a_calibration_file_the_config_reads(
    rig: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = rig.parent.parent
    urdf = SeaRobot.from_yaml(rig).urdf_path
    assert urdf.is_relative_to(d)  # the copy's URDF: a failing check replaces no bundled file
    text = urdf.read_bytes()
    log = str(d / "run.csv")
    acc = d / "calibration" / "myrig" / "acc.yaml"
    cases = [
        (["simulate", str(rig), *SIM, "--out", str(urdf)], urdf),
        (["calibrate", str(rig), log, "--sensor", "acc", "--out", str(urdf)], urdf),
        (["identify", str(rig), log, "--out", str(urdf)], urdf),
        (["control", str(rig), "--out", str(acc)], acc),  # calibrated: acc.yaml is read
    ]
    for argv, target in cases:
        before = target.read_bytes()
        assert main([*argv, "--force"]) == 2, argv  # --force never replaces an input
        err = capsys.readouterr().err
        assert f"{target}" in err and "is an input of this command" in err, (argv, err)
        assert target.read_bytes() == before
    assert urdf.read_bytes() == text


def test_a_log_named_like_the_urdf_is_not_an_input(rig: Path) -> None:
    """Only logs and estimates files have side files: ``--out urdf/myrig.csv`` next to the
    URDF (side file myrig.meta.json) replaces no input."""
    from sea_multilink.cli.guards import check_outputs

    robot = SeaRobot.from_yaml(rig)
    out = robot.urdf_path.with_suffix(".csv")
    check_outputs([("--out", out)], [], robots=[robot], force=False)
    with pytest.raises(OutputError, match="is an input of this command"):
        check_outputs([("--out", robot.urdf_path)], [], robots=[robot], force=True)


def test_an_existing_output_is_refused_before_any_work_unless_force(
    rig: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    keep = tmp_path / "keep.csv"
    keep.write_text("keep\n")
    for argv in (
        ["simulate", str(rig), *SIM, "--out", str(keep)],
        ["estimate", str(rig), str(rig.parent.parent / "run.csv"), "--out", str(keep)],
        ["excite", str(rig), "--out", str(keep)],
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert f"--out {keep} exists" in err and "--force" in err, err
        assert keep.read_text() == "keep\n"
    # a side file alone is an output too (it would be replaced)
    fresh = tmp_path / "fresh.csv"
    fresh.with_name("fresh.meta.json").write_text("{}")
    assert main(["simulate", str(rig), *SIM, "--out", str(fresh)]) == 2
    assert "fresh.meta.json exists" in capsys.readouterr().err and not fresh.exists()
    assert main(["simulate", str(rig), *SIM, "--out", str(keep), "--force"]) == 0
    assert keep.read_text().startswith("t,")


def test_estimate_refuses_an_output_that_is_neither_csv_nor_npz(
    rig: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "x2.txt"
    assert main(["estimate", str(rig), str(rig.parent.parent / "run.csv"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"--out {out}" in err and "'.txt'" in err and ".csv or .npz" in err
    assert not out.exists()


def test_a_corrupt_side_file_is_refused_by_every_reader_before_any_work(
    rig: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "m1.csv"
    log.write_bytes((rig.parent.parent / "run.csv").read_bytes())
    log.with_name("m1.meta.json").write_text("{not json")
    out = tmp_path / "e_m1.csv"
    assert main(["estimate", str(rig), str(log), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "m1.meta.json, line 1: not valid JSON" in err and "remove it" in err
    assert not out.exists() and not out.with_name("e_m1.meta.json").exists()
    est = tmp_path / "est.csv"
    assert main(["estimate", str(rig), str(rig.parent.parent / "run.csv"), "--out", str(est)]) == 0
    for argv in (["log-info", str(log)], ["evaluate", str(est), str(log)]):
        assert main(argv) == 2, argv
        assert "m1.meta.json, line 1: not valid JSON" in capsys.readouterr().err


def test_the_log_records_its_config_resolvable_from_any_directory(
    rig: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(rig.parent.parent)
    out = tmp_path / "rel.csv"
    assert main(["simulate", "configs/myrig.yaml", *SIM, "--out", str(out)]) == 0
    meta = read_meta(out)
    assert meta is not None and Path(meta["config"]) == rig.resolve()
    monkeypatch.chdir(tmp_path)
    assert main(["report", "nodir"]) == 2
    assert "nodir: no such directory" in capsys.readouterr().err
    pytest.importorskip("matplotlib")
    run = tmp_path / "rd"
    run.mkdir()
    (run / "log.csv").write_bytes(out.read_bytes())
    est = ["estimate", str(rig), str(out), "--out", str(run / "estimates.csv"), "--quiet"]
    assert main(est) in (0, 1)
    (run / "log.meta.json").write_text(json.dumps({**meta, "config": "configs/gone.yaml"}))
    assert main(["report", str(run)]) == 2
    err = capsys.readouterr().err
    assert "configs/gone.yaml" in err and "--config" in err


def _earlier_run(run_dir: Path) -> list[Path]:
    files = [run_dir / n for n in ("log.csv", "log.meta.json", "identification.txt", "report.html")]
    files += [run_dir / "calibration" / "dynamics.yaml", run_dir / "figures" / "link_state.png"]
    files.append(run_dir / ".log.0a1b2c3d.tmp.csv")  # left by a killed write
    for f in files:
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text("old\n")
    return files


def test_a_run_directory_holds_one_run(tmp_path: Path) -> None:
    run_dir = tmp_path / "runs" / "myrig-seven-stage"
    prepare_run_dir(run_dir, force=False)  # created
    assert run_dir.is_dir()
    prepare_run_dir(run_dir, force=False)  # empty: fine
    files = _earlier_run(run_dir)
    with pytest.raises(OutputError, match=r"holds an earlier run.*--force"):
        prepare_run_dir(run_dir, force=False)
    assert all(f.exists() for f in files)
    notes = run_dir / "figures" / "notes.txt"  # not the job's: --force deletes nothing then
    notes.write_text("mine\n")
    with pytest.raises(OutputError, match=r"1 file\(s\) the main job does not write.*notes.txt"):
        prepare_run_dir(run_dir, force=True)
    assert all(f.exists() for f in files)
    notes.unlink()
    with pytest.raises(OutputError, match="an input of this run"):
        prepare_run_dir(run_dir, force=True, inputs=(run_dir / "calibration" / "dynamics.yaml",))
    assert all(f.exists() for f in files)
    prepare_run_dir(run_dir, force=True)
    assert run_dir.is_dir() and not any(run_dir.iterdir())


def test_run_refuses_an_earlier_run_before_computing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("matplotlib")
    files = _earlier_run(tmp_path / "paper_rig-seven-stage")
    argv = ["run", "paper_rig", "--out", str(tmp_path), "--estimation-only", "--quiet"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "paper_rig-seven-stage holds an earlier run" in err and "--force" in err
    assert all(f.read_text() == "old\n" for f in files)


def test_a_log_of_another_robot_is_named(tmp_path: Path, capsys) -> None:
    """A tilt3 log read with arm3's config has the same columns: it is read, with a warning
    naming both robots (the side file records the robot)."""
    from sea_multilink.cli.guards import checked_log
    from sea_multilink.log import SeaLog, write_log

    robot = SeaRobot.from_yaml("arm3")
    n, N = robot.n, 5
    log = SeaLog(
        t=np.arange(N) * robot.config.Ts,
        q=np.zeros((N, n)), theta=np.zeros((N, n)), tau_m=np.zeros((N, n)),
        acc=np.tile([0.0, 0.0, 9.81], (N, len(robot.sensor_names), 1)),
        joint_names=robot.joint_names, sensor_names=robot.sensor_names,
    )  # fmt: skip
    path = tmp_path / "other.csv"
    write_log(path, log, meta={"robot": "tilt3"})
    checked_log(robot, log, path, unwrap=False)
    assert "recorded with robot 'tilt3'" in capsys.readouterr().err
    write_log(tmp_path / "same.csv", log, meta={"robot": "arm3"})
    checked_log(robot, log, tmp_path / "same.csv", unwrap=False)
    assert "recorded with robot" not in capsys.readouterr().err
