"""A log estimated in windows (estimation/parallel.py, ``estimate --jobs``) against one pass.

The windows' result differs from the serial pass only by what the estimator still remembers
of the ticks before a window's warm-up: measured here at rounding level (1e-9 or less on
every series) for the bank, the arm filter and the smoother, on a log that starts
mid-motion and has a dropout and a glitching encoder sample near a cut; the counters add up
to the serial pass's; the worker processes give the numbers of the windows run in this
process.
"""

from __future__ import annotations

import argparse
import itertools
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from sea_multilink import InputError, SeaRobot
from sea_multilink.cli import main
from sea_multilink.cli.estimate import long_log_lines
from sea_multilink.estimation import tuning
from sea_multilink.estimation.estimates_file import read_estimates
from sea_multilink.estimation.estimator import EstimatorSettings, estimate_log
from sea_multilink.estimation.parallel import default_overlap, estimate_log_parallel, windows
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.log import write_log


@pytest.fixture(scope="module")
def arm3_log():
    """arm3's excitation cut to start mid-motion (at 1.3 s), with a 0.1 s dropout of every
    accelerometer and one glitching elbow encoder sample (a jump the gate refuses) close to
    the cuts of 1.5 s windows."""
    robot = SeaRobot.from_yaml("arm3", calibrated=False)
    log = run_scenario(robot, excitation(robot, duration=6.3), seed=4).log.ticks(650)
    assert np.abs(log.truth.dq[0]).max() > 0.3  # mid-motion at its first tick
    Ts = robot.config.Ts
    log.acc[round(1.45 / Ts) : round(1.55 / Ts)] = np.nan  # across the first cut
    log.q[round(3.02 / Ts), 2] += 1.0  # a glitch just after the second cut
    return robot, log


def test_windows_cover_the_log_and_refuse_bad_sizes():
    plan = windows(1000, 0.002, window=0.5, overlap=0.1)
    assert [p[1] for p in plan] == [0, 250, 500, 750] and plan[-1][2] == 1000
    assert all(b == nxt[1] for (_, _, b, _), nxt in itertools.pairwise(plan))
    assert plan[0][0] == 0 and plan[1][0] == 200 and plan[-1][3] == 1000
    assert windows(10, 0.002, window=300.0, overlap=2.0) == [(0, 0, 10, 10)]
    for window, overlap in ((0.0, 1.0), (float("nan"), 1.0), (1.0, -1.0)):
        with pytest.raises(InputError, match=r"window|overlap"):
            windows(100, 0.002, window=window, overlap=overlap)


@pytest.mark.parametrize(("filt", "smooth"), [("joint", False), ("arm", False), ("arm", True)])
def test_windows_equal_one_pass(arm3_log, filt, smooth):
    robot, log = arm3_log
    settings = EstimatorSettings.from_config(robot, filter=filt)
    assert default_overlap(settings) == pytest.approx(2.0)  # the config's gains are fast
    serial = estimate_log(robot, log, settings, smooth=smooth)
    cut = estimate_log_parallel(robot, log, settings, smooth=smooth, jobs=1, window=1.5)
    assert set(cut.series) == set(serial.series)
    for name, ref in serial.series.items():
        np.testing.assert_allclose(cut[name], ref, rtol=0, atol=1e-9, err_msg=name)
    np.testing.assert_array_equal(cut.rejected, serial.rejected)
    np.testing.assert_array_equal(cut.saturated, serial.saturated)
    assert cut.gated == serial.gated and sum(cut.gated.values()) >= 1
    # which rule gated them, and the first ticks, as estimate prints them
    assert cut.gated_rules == serial.gated_rules and cut.gated_ticks == serial.gated_ticks
    assert serial.gated_ticks["q.elbow"][0] == round(3.02 / robot.config.Ts)
    assert cut.samples == serial.samples and cut.restart_ticks == serial.restart_ticks
    # a warm-up too short to forget the window's start shows: the test can fail
    short = estimate_log_parallel(
        robot, log, settings, smooth=smooth, jobs=1, window=1.5, overlap=0.05
    )
    assert np.abs(short["tau_de"] - serial["tau_de"]).max() > 1e-6


def test_worker_processes_give_the_windows_numbers(arm3_log):
    robot, log = arm3_log
    settings = EstimatorSettings.from_config(robot, filter="arm")
    here = estimate_log_parallel(robot, log, settings, jobs=1, window=2.5)
    done = []
    spread = estimate_log_parallel(
        robot, log, settings, jobs=2, window=2.5, progress=lambda k, n: done.append((k, n))
    )
    for name, ref in here.series.items():
        np.testing.assert_array_equal(spread[name], ref, err_msg=name)
    assert done[-1] == (log.n_ticks, log.n_ticks)


def test_cli_estimate_jobs(arm3_log, tmp_path):
    _, log = arm3_log
    path = tmp_path / "log.csv"
    write_log(path, log)
    out = tmp_path / "est.csv"
    args = ["estimate", "arm3", str(path), "--out", str(out), "--quiet", "--filter", "arm"]
    assert main([*args, "--jobs", "1", "--window", "1.5"]) == 0
    settings = EstimatorSettings.from_config(SeaRobot.from_yaml("arm3"), filter="arm")
    ref = estimate_log_parallel(SeaRobot.from_yaml("arm3"), log, settings, jobs=1, window=1.5)
    np.testing.assert_array_equal(read_estimates(out)["q"], ref["q"])
    with pytest.raises(SystemExit):
        main([*args, "--jobs", "-1"])
    # settings a worker would refuse are refused before any worker starts, in one line
    with pytest.raises(InputError, match="smoothing needs the arm filter") as info:
        estimate_log_parallel(
            SeaRobot.from_yaml("arm3"), log, EstimatorSettings.from_config(
                SeaRobot.from_yaml("arm3"), filter="joint"), smooth=True, jobs=2, window=1.5,
        )  # fmt: skip
    assert "Traceback" not in str(info.value)


def test_recorded_observer_signals_equal_built_ones(arm3_log):
    """The observers' terms the pass records (signals=True, one pass and windows) are the
    ones the gain search would build from the pass's observer inputs (gated samples
    replaced); the matched observers then come out the same."""
    robot, log = arm3_log
    settings = EstimatorSettings.from_config(robot, filter="arm")
    one = estimate_log(robot, log, settings, signals=True)
    built = tuning._signals(robot, log, replace(one, observer_signals=None))
    cut = estimate_log_parallel(robot, log, settings, jobs=1, window=1.5, signals=True)
    for name in ("p", "beta", "u", "M_upper", "dq"):
        np.testing.assert_array_equal(getattr(one.observer_signals, name), getattr(built, name))
        np.testing.assert_allclose(
            getattr(cut.observer_signals, name), getattr(built, name), rtol=0, atol=1e-9
        )
    recorded, _ = tuning.with_matched_observers(robot, log, one)
    rebuilt, _ = tuning.with_matched_observers(robot, log, replace(one, observer_signals=None))
    np.testing.assert_array_equal(recorded["tau_mob"], rebuilt["tau_mob"])
    np.testing.assert_array_equal(recorded["tau_rtob"], rebuilt["tau_rtob"])


def test_a_long_log_gets_the_notes_of_the_faster_options(arm3_log):
    _, log = arm3_log
    args = argparse.Namespace(jobs=None, out="est.csv")
    assert long_log_lines(log, args) == []  # 5 s
    hour = SimpleNamespace(n_ticks=1_800_000, Ts=0.002)
    notes = long_log_lines(hour, args)
    assert "60 min" in notes[0] and "--jobs 0" in notes[0] and ".npz" in notes[1]
    assert long_log_lines(hour, argparse.Namespace(jobs=2, out="est.npz")) == []
