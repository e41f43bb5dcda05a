"""A log exported with another separator, stamps that jitter, an output in a directory that does
not exist: each named, with what to do (docs/log-format.md)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from sea_multilink.cli import main
from sea_multilink.errors import LogFormatError
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.log import SeaLog, read_log, write_log
from sea_multilink.robot import SeaRobot


@pytest.fixture(scope="module")
def rig_log(tmp_path_factory: pytest.TempPathFactory):
    robot = SeaRobot.from_yaml("paper_rig")
    log = run_scenario(robot, excitation(robot, duration=2.0), seed=1).log
    return robot, log, write_log(tmp_path_factory.mktemp("rig") / "log.csv", log)


@pytest.mark.parametrize(("sep", "name"), [(";", "';'"), ("\t", "a tab")])
def test_another_separator_is_named(rig_log, tmp_path, sep, name):
    robot, _log, path = rig_log
    other = tmp_path / "other.csv"
    pd.read_csv(path).to_csv(other, sep=sep, decimal=",", index=False)
    with pytest.raises(LogFormatError, match=f"the separator looks like {name} and the numbers"):
        read_log(other, robot)
    pd.read_csv(path).to_csv(other, sep=sep, index=False)
    with pytest.raises(LogFormatError, match=f"looks like {name}; a log is comma-separated"):
        read_log(other, robot)


def jittered(log: SeaLog, fraction: float, seed: int = 0) -> SeaLog:
    Ts = float(log.t[1] - log.t[0])
    rng = np.random.default_rng(seed)
    return dataclasses.replace(log, t=log.t + rng.uniform(-fraction, fraction, len(log.t)) * Ts)


def test_jittering_stamps_are_read_with_ts_tolerance(rig_log, tmp_path, capsys):
    robot, log, _ = rig_log
    path = write_log(tmp_path / "jitter.csv", jittered(log, 0.02))
    with pytest.raises(LogFormatError, match="--ts-tolerance on the command line"):
        read_log(path, robot)
    assert main(["log-info", str(path), "--config", "paper_rig"]) == 2
    assert "spacings are off, by up to 0.0" in capsys.readouterr().err
    assert main(["log-info", str(path), "--config", "paper_rig", "--ts-tolerance", "0.05"]) == 0
    assert f"{len(log.t)} ticks" in capsys.readouterr().out
    # each row is one tick: the online estimates are those of the unjittered log
    clean = write_log(tmp_path / "clean.csv", log)
    outs = []
    for p in (path, clean):
        out = tmp_path / f"e_{p.stem}.csv"
        argv = ["estimate", "paper_rig", str(p), "--out", str(out), "--quiet"]
        assert main([*argv, "--ts-tolerance", "0.05"]) == 0
        outs.append(pd.read_csv(out))
    for col in ("tau_ext.de.joint", "q_hat.joint", "ddq_hat.joint"):
        np.testing.assert_array_equal(outs[0][col].to_numpy(), outs[1][col].to_numpy())
    for bad in ("0", "0.5", "nan"):
        with pytest.raises(SystemExit):
            main(["log-info", str(path), "--ts-tolerance", bad])


def test_an_output_in_a_missing_directory_is_said(rig_log, tmp_path, capsys):
    """The writers create a missing directory (the docs' ``--out runs/...``), and say so once."""
    _robot, _log, path = rig_log
    out = tmp_path / "nodir" / "e.csv"
    assert main(["estimate", "paper_rig", str(path), "--out", str(out), "--quiet"]) == 0
    said = capsys.readouterr().out
    assert said.count(f"the directory {out.parent} does not exist; it is created") == 1
    assert out.exists()
    again = tmp_path / "nodir" / "e2.csv"
    assert main(["estimate", "paper_rig", str(path), "--out", str(again), "--quiet"]) == 0
    assert "does not exist" not in capsys.readouterr().out
