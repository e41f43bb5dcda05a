"""The online estimator end to end: the paper's figures on the rig, metrics, files, CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sea_multilink import SeaRobot
from sea_multilink.cli import main
from sea_multilink.errors import LogFormatError
from sea_multilink.estimation.estimates_file import read_estimates, write_estimates
from sea_multilink.estimation.estimator import EstimatorSettings, estimate_log
from sea_multilink.estimation.metrics import evaluate, lag_seconds, noise_rms
from sea_multilink.estimation.tuning import match_observer_gains
from sea_multilink.log import write_log

DATA = Path(__file__).parent / "data"


def test_lag_recovers_a_known_delay():
    Ts = 0.002
    t = np.arange(0, 1, Ts)
    truth = np.tanh((t - 0.5) / 0.03)
    late = np.interp(t - 0.0034, t, truth)  # 3.4 ms late
    window = (t > 0.4) & (t < 0.6)
    assert lag_seconds(late, truth, window, Ts) == pytest.approx(0.0034, abs=2e-4)
    early = np.interp(t + 0.005, t, truth)
    assert lag_seconds(early, truth, window, Ts) == pytest.approx(-0.005, abs=2e-4)
    assert np.isnan(lag_seconds(late, np.zeros_like(t), window, Ts))


def test_no_lag_for_an_estimate_that_does_not_follow_the_truth():
    """A smooth estimate passes the noise test however little of the truth it carries: on a
    user's Kinova wrist roll the true τ_ext changed by 4e-6 N·m at the press (round-off) and
    MOB, whose output there is its own slow error, "led" it by 33 ms. Such an estimate has no
    lag; one that follows the same truth late keeps its lag, however small the truth."""
    Ts = 0.002
    t = np.arange(0, 1, Ts)
    truth = 4e-6 * np.tanh((t - 0.5) / 0.03)
    window = (t > 0.4) & (t < 0.6)
    unrelated = 4e-6 * np.sin(2 * np.pi * 8.0 * t)  # its own motion, unrelated to the press
    assert np.isnan(lag_seconds(unrelated, truth, window, Ts))
    # without the rule the best shift is inside the search: a "lag" of 22 ms
    spread = [np.var(np.roll(unrelated, -k)[window] - truth[window]) for k in range(-50, 51)]
    assert 0 < np.argmin(spread) < 100
    late = np.interp(t - 0.0034, t, truth)
    assert lag_seconds(late, truth, window, Ts) == pytest.approx(0.0034, abs=2e-4)


def test_the_lag_of_a_causal_estimate_of_a_ringing_press_is_not_negative():
    """evaluate's lag picked the peak of the correlation coefficient, which is blind to offset
    and scale: over a press window holding the contact's ringing (init's xArm7, joint5: a
    bounce, then ringing at ~21 Hz) it peaks once per period, and the peak a period early won
    for an estimate that rings with it (the xArm7's MOB and RTOB on joints 5 and 6: −30 ms, a
    causal estimator leading the truth). On that truth (tests/data): a copy 6 ms late reads 6
    ms; a causal second-order response to it (20 Hz, ζ = 0.2: it rings with the contact, as
    that MOB did) read −33.7 ms with the coefficient and reads 13.6 ms (its phase lag at the
    ringing, 90° = 12 ms; 3.2 ms at DC); a first-order low-pass (a MOB of gain 200 1/s fed
    the last tick: group delay 6.1 ms) reads between 0 and 6.1 ms, the same with an offset
    (not a lag), within 1.5 ms of it with a 10 % gain error."""
    import scipy.signal

    data = np.loadtxt(DATA / "xarm7_press_joint5.csv", delimiter=",", skiprows=3)
    window, truth = data[:, 0] > 0, data[:, 1]
    Ts = 0.002
    t = np.arange(len(truth)) * Ts
    late = np.interp(t - 0.006, t, truth, left=0.0)
    assert lag_seconds(late, truth, window, Ts) == pytest.approx(0.006, abs=3e-4)
    wn = 2 * np.pi * 20.0
    b, a, _ = scipy.signal.cont2discrete(([wn**2], [1, 0.4 * wn, wn**2]), Ts, method="zoh")
    ringing = scipy.signal.lfilter(b.ravel(), a, truth)
    assert 0.010 < lag_seconds(ringing, truth, window, Ts) < 0.016
    g = np.exp(-200.0 * Ts)  # the observer's discrete first-order low-pass
    mob = scipy.signal.lfilter([0.0, 1 - g], [1.0, -g], truth)
    delay = Ts / (1 - g)  # its group delay at DC: 6.1 ms (one tick of it the input's)
    lag = lag_seconds(mob, truth, window, Ts)
    assert 0.0 < lag <= delay
    assert lag_seconds(mob + 0.05, truth, window, Ts) == pytest.approx(lag, abs=1e-9)
    assert lag_seconds(mob + 0.05, 0.9 * truth, window, Ts) == pytest.approx(lag, abs=1.5e-3)


@pytest.fixture(scope="module")
def rig(rig_seven_stage, rig_seven_stage_estimates):
    """The rig's seven-stage run (tests/conftest.py), the estimates with the observer gains
    matched to DE's noise, the matching's noise target and the unmatched estimates."""
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    res, est = rig_seven_stage, rig_seven_stage_estimates
    k_o, g_r, target = match_observer_gains(robot, res.log, est)
    matched = estimate_log(
        robot,
        res.log,
        EstimatorSettings.from_config(robot, mob_gain=k_o.tolist(), rtob_cutoff=g_r.tolist()),
    )
    return robot, res, matched, target, est


def _row(rows, quantity, method):
    return next(r for r in rows if r.quantity == quantity and r.method == method)


def test_direct_estimate_meets_the_papers_figures(rig):
    """Paper rig, seven stages, the paper's sensor specs: DE with the EKF within ±0.16 N·m of
    the true τ_ext over all stages and no more than 2 ms behind it while pressing; MOB and
    RTOB at DE's noise level lag visibly and show false torque in free vibration (stage 6)."""
    _, res, est, _, _ = rig
    rows = evaluate(est, res.log, res.meta["stages"])
    de, mob, rtob = (_row(rows, "tau_ext", m) for m in ("de", "mob", "rtob"))
    assert de.max_truth <= 0.16
    assert abs(de.lag_stage3) <= 0.002
    for obs in (mob, rtob):
        assert obs.lag_stage3 > 5 * max(abs(de.lag_stage3), 0.002)
        assert obs.false_stage6 > 3 * de.false_stage6
    # the EKF's acceleration is far closer to the truth than differentiation + filtering
    assert _row(rows, "ddq", "ekf").rms_truth < 0.3 * _row(rows, "ddq", "diff").rms_truth


def test_matched_gains_give_des_noise_level(rig):
    """The matching's target is DE's noise, measured independently of the smoother it uses:
    in the two stationary stages (1 and 7, contact-free, past 0.2 s of settling) the truth is
    known, so DE's error against it is its noise (and a constant bias, removed by the std).
    MOB and RTOB, re-run by the online estimator at the matched gains, carry that noise."""
    _, res, est, target, unmatched = rig
    Ts, t, stages = res.log.Ts, res.log.t, res.meta["stages"]
    err = est["tau_de"] - res.log.truth.tau_ext
    for s in (0, 6):
        still = (t > stages[s][0] + 0.2) & (t < stages[s][1])
        np.testing.assert_allclose(np.std(err[still], axis=0), target, rtol=0.10)
    for attr in ("tau_mob", "tau_rtob"):
        np.testing.assert_allclose(noise_rms(est[attr], Ts), target, rtol=0.05)
    # the observers' gains do not touch DE: the matched run's DE is the unmatched one
    np.testing.assert_array_equal(est["tau_de"], unmatched["tau_de"])


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_estimates_file_round_trip(rig, tmp_path, suffix):
    robot, _, est, _, _ = rig
    path = write_estimates(tmp_path / f"est{suffix}", est)
    back = read_estimates(path, robot.joint_names)
    np.testing.assert_array_equal(back.t, est.t)
    for name, arr in est.series.items():
        np.testing.assert_array_equal(back[name], arr)
    assert back.gated == est.gated and back.samples == est.samples


def test_a_bad_estimates_archive_is_refused(rig, tmp_path):
    """An .npz that is not a zip, holds a 2-D or a non-numeric (pickled) entry, or lacks a
    column gets the project's LogFormatError naming the file."""
    robot, _, est, _, _ = rig
    good = np.load(write_estimates(tmp_path / "est.npz", est))
    columns = {k: good[k] for k in good.files}
    (tmp_path / "text.npz").write_text("t,q\n0,1\n")
    np.savez(tmp_path / "twod.npz", **{**columns, "t": np.zeros((len(est.t), 2))})
    np.savez(tmp_path / "obj.npz", **{**columns, "t": np.array(["a"] * len(est.t), object)})
    np.savez(tmp_path / "short.npz", **{k: v for k, v in columns.items() if k != "t"})
    for name, match in [
        ("text", "not an estimates .npz"), ("twod", "1-D arrays"), ("obj", "not an estimates"),
        ("short", "missing \\['t'\\]"),
    ]:  # fmt: skip
        with pytest.raises(LogFormatError, match=match) as info:
            read_estimates(tmp_path / f"{name}.npz", robot.joint_names)
        assert f"{name}.npz" in str(info.value)


def test_cli_estimate_then_evaluate(tmp_path, capsys, arm3_seven_stage):
    res = arm3_seven_stage
    log_path = write_log(tmp_path / "log.csv", res.log.ticks(0, 1500), meta=res.meta)
    out = tmp_path / "est.csv"
    assert (
        main(["estimate", "arm3", str(log_path), "--out", str(out), "--quiet", "--offset", "model"])
        == 0
    )
    assert out.exists()
    assert main(["evaluate", str(out), str(log_path), "--config", "arm3"]) == 0
    text = capsys.readouterr().out
    assert "tau_ext  de     elbow" in text and "lag s3[ms]" in text
    # a bad override is the project's error, not a traceback
    argv = ["estimate", "arm3", str(log_path), "--out", str(out), "--sweeps", "0", "--force"]
    assert main(argv) == 2
    assert "sweeps" in capsys.readouterr().err


def test_a_real_rigs_log_without_truth_or_reference(tmp_path, capsys, rig_seven_stage):
    """What a real rig logs (no true.* columns, no reference sensor, sparse accelerometer
    samples) estimates and evaluates without the truth; metrics needing it are nan."""
    import dataclasses

    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    log = rig_seven_stage.log.ticks(0, 1200)
    acc = log.acc.copy()
    acc[1::2] = np.nan  # a 250 Hz accelerometer on a 500 Hz loop
    rig_log = dataclasses.replace(log, acc=acc, truth=None, tau_ext_ref=None)
    path = write_log(tmp_path / "rig.csv", rig_log)
    out = tmp_path / "est.csv"
    assert main(["estimate", "paper_rig", str(path), "--out", str(out), "--quiet"]) == 0
    est = read_estimates(out, robot.joint_names)
    assert np.isfinite(est["tau_de"]).all() and np.isfinite(est["q"]).all()
    assert main(["evaluate", str(out), str(path)]) == 0
    text = capsys.readouterr().out
    assert "tau_ext  de     joint" in text and "no stage times" in text
    # the two files the other way round: said so, with the command to run
    assert main(["evaluate", str(path), str(out)]) == 2
    err = capsys.readouterr().err
    assert f"the arguments look swapped: {path} is a log" in err
    assert f"`sea-multilink evaluate {out} {path}`" in err


@pytest.mark.slow
def test_the_main_job_writes_everything_and_the_report(tmp_path, capsys):
    """The README's first command (``sea-multilink run``) on the rig: estimation, identification
    and control parts, every file saved, the report holding all their sections."""
    assert main(["run", "--quiet", "--out", str(tmp_path)]) == 0
    run_dir = tmp_path / "paper_rig-seven-stage"
    for name in (
        "log.csv",
        "estimates.csv",
        "metrics.txt",
        "identification.txt",
        "control.txt",
        "calibration/dynamics.yaml",
        "calibration/acc.yaml",
        "figures/force_steps.png",
    ):
        assert (run_dir / name).is_file(), name  # fmt: skip
    page = (run_dir / "report.html").read_text()
    for section in (
        "<h2>Estimation</h2>",
        "<h2>Identification and calibration</h2>",
        "<h2>Force control</h2>",
        "Figure 14",
        "Figure 18",
        "calibration residuals",
    ):
        assert section in page, section  # fmt: skip
    out = capsys.readouterr().out
    assert "report:" in out and "rr+comp" in out


def test_a_false_torque_comparable_to_the_press_is_named(rig, tmp_path, capsys):
    """A free-swing false torque as large as the press it should measure was not flagged
    (init's xArm7, DE on joint4: 3.3 against 2.8 N·m). evaluate's rows carry the press torque
    (the largest true |τ_ext| in stages 3-5) and false_torque_warnings names each estimate at
    FALSE_TORQUE_RATIO of it or more. On the rig: DE (false 0.06 against a 4.8 N·m press) and
    the matched MOB (0.33 of it) are not named; DE with 0.5 × the press added in stage 6 is,
    its figures in the line; a joint the press hardly loads is not compared."""
    import dataclasses

    from sea_multilink.estimation.metrics import (
        FALSE_TORQUE_RATIO,
        PRESS_SHARE,
        Row,
        false_torque_warnings,
    )

    _, res, est, _, _ = rig
    stages = res.meta["stages"]
    rows = evaluate(est, res.log, stages)
    de = _row(rows, "tau_ext", "de")
    contact = (res.log.t >= stages[2][0]) & (res.log.t < stages[4][1])
    assert de.press == pytest.approx(np.max(np.abs(res.log.truth.tau_ext[contact, 0])))
    assert de.press > 4.0 and de.false_stage6 < 0.1 * de.press
    assert false_torque_warnings(rows) == []
    free = (res.log.t >= stages[5][0]) & (res.log.t < stages[5][1])
    tau = est["tau_de"].copy()
    tau[free] += FALSE_TORQUE_RATIO * de.press
    bad = dataclasses.replace(est, series={**est.series, "tau_de": tau})
    (line,) = false_torque_warnings(evaluate(bad, res.log, stages))
    assert line.startswith("warning: DE on joint: its false torque in free swing (stage 6) is ")
    assert f"× the press torque it is there to measure ({de.press:.3g} N·m" in line
    est_path = write_estimates(tmp_path / "est.csv", bad)
    log_path = write_log(tmp_path / "log.csv", res.log, meta=res.meta)
    assert main(["evaluate", str(est_path), str(log_path)]) == 0  # a warning, not exit 1
    assert line in capsys.readouterr().err
    nan = float("nan")
    light = Row("tau_ext", "de", "wrist", nan, nan, nan, nan, nan, 1.0, 1.0, 0.9 * PRESS_SHARE)
    loaded = Row("tau_ext", "de", "elbow", nan, nan, nan, nan, nan, 0.1, 1.0, 1.0)
    assert false_torque_warnings([light, loaded]) == []  # the wrist: not loaded by the press
