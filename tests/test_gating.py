"""Impossible samples are gated (inputs/gating.py), unit mistakes caught (inputs/units.py), and
the commands fail with the project's error, never a traceback, never replacing an input.

Each hostile case of issue #14 is reproduced on a short simulated run of the paper's rig, and
the message the user sees is asserted.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import numpy as np
import pytest

from sea_multilink.cli import main
from sea_multilink.errors import InputError, LogFormatError
from sea_multilink.estimation.estimates_file import read_estimates, write_estimates
from sea_multilink.estimation.estimator import (
    ONLINE_FIELDS,
    EstimatorSettings,
    OnlineEstimator,
    estimate_log,
    measurements_of,
)
from sea_multilink.estimation.tuning import match_observer_gains, with_matched_observers
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.inputs.gating import (
    ACC_FACTOR,
    RESET_AFTER_S,
    SATURATION_MARGIN,
    TORQUE_FACTOR,
    GateLimits,
    InputGate,
    _stuck_ticks,
    screen_log,
)
from sea_multilink.inputs.units import check_units
from sea_multilink.log import SeaLog, read_log, write_log
from sea_multilink.measurement import Measurement
from sea_multilink.robot import SeaRobot


@pytest.fixture(scope="module")
def rig(tmp_path_factory: pytest.TempPathFactory) -> tuple[SeaRobot, SeaLog, Path, object]:
    """The rig moving (3 s of excitation, 1500 ticks), its log file and clean estimates."""
    robot = SeaRobot.from_yaml("paper_rig")
    res = run_scenario(robot, excitation(robot, duration=3.0), seed=1)
    path = write_log(tmp_path_factory.mktemp("rig") / "log.csv", res.log, meta=res.meta)
    return robot, res.log, path, estimate_log(robot, res.log)


def damaged(log: SeaLog, **cells: dict[int, float]) -> SeaLog:
    """A copy of log with cells set: damaged(log, q={800: 1e4}) (joint 0; acc: sensor 0, x)."""
    arrays = {name: getattr(log, name).copy() for name in ("q", "theta", "tau_m", "acc")}
    for name, edits in cells.items():
        for k, v in edits.items():
            if name == "acc":
                arrays["acc"][k, 0, 0] = v
            else:
                arrays[name][k, 0] = v
    return dataclasses.replace(log, **arrays)


def finite(est) -> bool:
    return all(np.isfinite(est[attr]).all() for _, attr in ONLINE_FIELDS)


# ----------------------------------------------------------------- the measured cases
def test_a_glitching_link_encoder_cell_is_gated_not_believed(rig):
    """Issue: one q cell of 1e4 rad sent DE to 2.6e263 N·m at the end of the log. Gated, the
    estimates stay within 0.05 N·m of the clean run's and the cell is counted."""
    robot, log, _, clean = rig
    est = estimate_log(robot, damaged(log, q={800: 1e4}))
    assert finite(est)
    assert est.gated["q.joint"] == 1 and sum(est.gated.values()) == 1
    assert int(est.rejected.sum()) == 0  # gated, not "non-finite"
    assert np.max(np.abs(est["tau_de"] - clean["tau_de"])) < 0.05
    assert np.max(np.abs(est["tau_de"][-100:] - clean["tau_de"][-100:])) < 1e-6
    assert est["gated"][800, 0] == 1 and est["gated"].sum() == 1


def test_a_huge_motor_encoder_cell_is_gated_and_observers_stay_finite(rig):
    """Issue: a 1e300 θ cell left MOB/RTOB at 4e266 N·m 11 s later with "0 non-finite"."""
    robot, log, _, clean = rig
    est = estimate_log(robot, damaged(log, theta={700: 1e300}))
    assert finite(est)
    assert est.gated["theta.joint"] == 1
    for attr in ("tau_mob", "tau_rtob"):
        assert np.max(np.abs(est[attr] - clean[attr])) < 0.05, attr
    # DE holds the last θ for the gated tick only: off there by at most K·(θ's step), then exact
    de = np.abs(est["tau_de"] - clean["tau_de"])[:, 0]
    step = np.max(np.abs(np.diff(log.theta[:, 0])))
    assert de[700] <= robot.K[0] * step * 1.01 and np.delete(de, 700).max() == 0.0


def test_the_cli_counts_gated_samples_and_writes_them_in_the_estimates_file(rig, tmp_path, capsys):
    robot, log, _, _ = rig
    path = write_log(tmp_path / "glitch.csv", damaged(log, q={800: 1e4}, theta={900: 1e300}))
    out = tmp_path / "est.csv"
    assert main(["estimate", "paper_rig", str(path), "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "0 non-finite" in text and "2 gated (impossible, or an encoder glitch)" in text
    assert "gated q.joint: 1 of 1500 samples" in text
    assert "gated theta.joint: 1 of 1500 samples" in text
    back = read_estimates(out, robot.joint_names)
    assert back.gated["q.joint"] == 1 and back.gated["theta.joint"] == 1
    assert back.samples["q.joint"] == 1500
    assert back["gated"][800, 0] == 1 and back["gated"][900, 0] == 1


def test_each_physical_bound_gates(rig):
    """Angle far outside the URDF limits, an accelerometer beyond ACC_FACTOR × its range, a
    spring torque beyond TORQUE_FACTOR × torque_limit: each gated and counted per column."""
    robot, log, _, _ = rig
    acc_range = robot.config.accelerometers[0].range
    est = estimate_log(robot, damaged(log, q={300: 5.0}, acc={400: 1.6 * acc_range}))
    assert est.gated["q.joint"] == 1 and est.gated["acc.acc.x"] == 1
    assert est.gated["acc.acc.y"] == 0
    assert finite(est)
    # the screen of a whole log names the reason
    deflected = dataclasses.replace(log, theta=log.q + 1.0)  # 280 N·m of spring torque
    report = screen_log(robot, deflected)
    assert report.counts == {"theta.joint": 1500}
    assert f"spring torque beyond {TORQUE_FACTOR:g} × torque_limit" in report.describe(log)
    report = screen_log(robot, damaged(log, tau_m={5: 1e3}, acc={9: 1e3}))
    assert report.counts == {"tau_m.joint": 1, "acc.acc.x": 1}
    assert f"beyond {ACC_FACTOR:g} × the sensor's range" in report.describe(log)


def test_a_run_with_many_gated_samples_is_not_a_result(rig, tmp_path, capsys):
    _robot, log, _, _ = rig
    bad = {k: 1e4 for k in range(100, 1500, 50)}  # 28 of 1500 = 1.9 %
    path = write_log(tmp_path / "many.csv", damaged(log, q=bad))
    out = tmp_path / "est.csv"
    assert main(["estimate", "paper_rig", str(path), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "not a result: 1.87 % of q.joint is gated, more than --max-gated 0.01" in err
    args = [
        "estimate",
        "paper_rig",
        str(path),
        "--out",
        str(out),
        "--quiet",
        "--max-gated",
        "0.05",
        "--force",
    ]
    assert main(args) == 0


def test_filters_restart_cleanly_after_a_long_gated_stretch(rig):
    """0.4 s of a dead link encoder (a constant 1e4): the filters predict through it, restart
    when it comes back, and are back on the clean estimate 0.3 s later."""
    robot, log, _, clean = rig
    stretch = range(500, 700)
    assert len(stretch) * robot.config.Ts > RESET_AFTER_S
    est = estimate_log(robot, damaged(log, q=dict.fromkeys(stretch, 1e4)))
    assert est.restarts == 1 and est.gated["q.joint"] == len(stretch)
    assert finite(est)
    after = slice(850, None)
    assert np.max(np.abs(est["tau_de"][after] - clean["tau_de"][after])) < 0.05
    assert np.max(np.abs(est["q"][after] - clean["q"][after])) < 1e-3


def test_saturation_is_seen_a_little_under_the_configured_range():
    """A sensor whose real range is 39.2 m/s² against 39.2266 in the config: saturated."""
    robot = SeaRobot.from_yaml("paper_rig")
    est = OnlineEstimator(robot)
    acc = np.array([[39.2, 0.0, -3.0]])
    meas = Measurement(0.0, np.array([0.25]), np.array([0.25]), acc, np.array([np.nan]))
    est.step(meas)
    assert est.saturated.sum() == 1 and est.rejected.sum() == 0
    rng = robot.config.accelerometers[0].range
    assert rng * (1 - SATURATION_MARGIN) <= 39.2


def test_evaluate_refuses_an_rms_over_a_fraction_of_the_ticks(rig, tmp_path, capsys):
    """Issue: a MOB RMS computed over the 55 % of ticks that were not NaN was printed as a
    result. Now the coverage is printed and the RMS is not computed (exit 1)."""
    _robot, _log, path, clean = rig
    series = {k: v.copy() for k, v in clean.series.items()}
    series["tau_mob"][675:] = np.nan  # 55 % left
    est = dataclasses.replace(clean, series=series)
    out = write_estimates(tmp_path / "est.csv", est)
    assert main(["evaluate", str(out), str(path)]) == 1
    cap = capsys.readouterr()
    assert "not a result: RMS and max over less than 95 % of the ticks" in cap.err
    assert "tau_ext mob joint (45 %)" in cap.err
    line = next(ln for ln in cap.out.splitlines() if ln.startswith("tau_ext  mob"))
    assert line.split()[3] == "nan" and line.split()[-1] == "45.0"
    assert "input coverage (samples present and not gated): q.joint 100 %" in cap.out


# ----------------------------------------------------------------- units and conventions
def test_accelerations_in_g_are_refused(rig, tmp_path, capsys):
    _robot, log, _, _ = rig
    path = write_log(tmp_path / "g.csv", dataclasses.replace(log, acc=log.acc / 9.80665))
    out = tmp_path / "est.csv"
    assert main(["estimate", "paper_rig", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "acc.acc.x/y/z: the median magnitude is 1" in err and "in g" in err
    assert not out.exists()


def test_angles_in_degrees_are_refused(rig, tmp_path, capsys):
    _robot, log, _, _ = rig
    deg = dataclasses.replace(log, q=np.degrees(log.q), theta=np.degrees(log.theta))
    path = write_log(tmp_path / "deg.csv", deg)
    out = tmp_path / "est.csv"
    assert main(["estimate", "paper_rig", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "q.joint:" in err and "within them once divided by 57.3" in err
    assert "in degrees; convert it to radians" in err and "theta.joint:" in err


def test_an_encoder_wrap_is_refused_or_unwrapped_and_reported(rig, tmp_path, capsys):
    robot, log, _, _ = rig
    q = log.q.copy()
    q[900:] += 2 * math.pi  # the link encoder wraps (the motor encoder does not)
    path = write_log(tmp_path / "wrap.csv", dataclasses.replace(log, q=q))
    out = tmp_path / "est.csv"
    assert main(["estimate", "paper_rig", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "encoder wrap: q.joint jumps by +6.28" in err and "line 902" in err
    assert "give --unwrap" in err
    args = ["estimate", "paper_rig", str(path), "--out", str(out), "--quiet", "--unwrap"]
    assert main(args) == 0
    assert "unwrapped: q.joint jumps by +6.28" in capsys.readouterr().out
    est = read_estimates(out, robot.joint_names)
    ref_out = tmp_path / "est_clean.csv"  # the CLI's robot is the calibrated one: compare alike
    assert main(["estimate", "paper_rig", str(write_log(tmp_path / "clean.csv", log)), "--out",
                 str(ref_out), "--quiet"]) == 0  # fmt: skip
    np.testing.assert_allclose(est["tau_de"], read_estimates(ref_out)["tau_de"], atol=1e-9)
    unwrapped, wraps = check_units(robot, read_log(path, robot), "wrap.csv", unwrap_jumps=True)
    assert [w.tick for w in wraps] == [900]
    np.testing.assert_allclose(unwrapped.q, log.q, atol=1e-12)


# ----------------------------------------------------------------- errors, not tracebacks
def test_an_output_equal_to_the_input_is_refused(rig, tmp_path, capsys):
    _, log, _, _ = rig
    path = write_log(tmp_path / "raw.csv", log)
    before = path.read_bytes()
    assert main(["estimate", "paper_rig", str(path), "--out", str(path), "--quiet"]) == 2
    assert "is an input of this command" in capsys.readouterr().err
    assert path.read_bytes() == before
    same = tmp_path / "sub" / ".." / "raw.csv"
    (tmp_path / "sub").mkdir()
    assert main(["estimate", "paper_rig", str(path), "--out", str(same), "--quiet"]) == 2
    assert "would replace the input" in capsys.readouterr().err


def test_an_unwritable_output_fails_before_computing(rig, tmp_path, capsys, monkeypatch):
    _, _, path, _ = rig
    import sea_multilink.cli.estimate as cli_estimate

    def never(*a, **k):
        raise AssertionError("computed before checking the output")

    monkeypatch.setattr(cli_estimate, "estimate_log", never)
    for out, msg in (
        (tmp_path, "is a directory; give a file path"),
        (tmp_path / "afile" / "sub" / "est.csv", "afile is not a directory"),
    ):
        (tmp_path / "afile").write_text("")
        assert main(["estimate", "paper_rig", str(path), "--out", str(out), "--quiet"]) == 2
        assert msg in capsys.readouterr().err
    if os.geteuid() != 0:  # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        try:
            out = ro / "est.csv"
            assert main(["estimate", "paper_rig", str(path), "--out", str(out), "--quiet"]) == 2
            assert "is not writable" in capsys.readouterr().err
        finally:
            ro.chmod(0o700)


def test_ctrl_c_prints_one_line_and_exits_130(rig, tmp_path, capsys, monkeypatch):
    _, _, path, _ = rig
    import sea_multilink.cli.estimate as cli_estimate

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_estimate, "estimate_log", interrupted)
    out = tmp_path / "est.csv"
    assert main(["estimate", "paper_rig", str(path), "--out", str(out), "--quiet"]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["sea-multilink: interrupted (no partial output written)"]
    assert not out.exists()


def test_identify_and_calibrate_refuse_impossible_samples(rig, tmp_path, capsys):
    """Issue: identify on a log with an encoder glitch raised LinAlgError ("SVD did not
    converge"), calibrate with a 1e300 cell a scipy ValueError."""
    _, log, _, _ = rig
    glitch = write_log(tmp_path / "glitch.csv", damaged(log, q={800: 1e4}))
    out = tmp_path / "dyn.yaml"
    assert main(["identify", "paper_rig", str(glitch), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "samples the robot cannot produce" in err
    assert "q.joint: 2 impossible sample(s), the first at t = 1.6000 s (line 802): 10000" in err
    huge = write_log(tmp_path / "huge.csv", damaged(log, acc={10: 1e300}))
    out = tmp_path / "acc.yaml"
    assert main(["calibrate", "paper_rig", str(huge), "--sensor", "acc", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "acc.acc.x: 1 impossible sample(s)" in err and "1e+300" in err
    assert not out.exists()


@pytest.mark.parametrize("value", ["nan", "inf", "-1"])
def test_simulate_duration_must_be_finite_and_positive(value, tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["simulate", "paper_rig", "--duration", value, "--out", str(tmp_path / "x.csv")])
    assert info.value.code == 2
    assert f"argument --duration: must be a finite number > 0, got {value}" in (
        capsys.readouterr().err
    )


def test_messages_print_numbers_not_numpy_reprs(rig, tmp_path):
    _, _log, path, _ = rig
    lines = path.read_text().splitlines()
    lines[3] = lines[2]  # tick 2 repeats tick 1
    bad = tmp_path / "repeat.csv"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(LogFormatError) as info:
        read_log(bad)
    msg = str(info.value)
    assert "np.float64" not in msg and "t = 0.002 s after t = 0.002 s" in msg


def test_a_trailing_comma_on_every_line_is_named(rig, tmp_path):
    _, _, path, _ = rig
    lines = path.read_text().splitlines()
    every = tmp_path / "every.csv"
    every.write_text("".join(ln + ",\n" for ln in lines))
    with pytest.raises(LogFormatError) as info:
        read_log(every)
    assert "trailing comma: the header ends with a comma and on line 2" in str(info.value)
    data = tmp_path / "data.csv"
    data.write_text(lines[0] + "\n" + "".join(ln + ",\n" for ln in lines[1:]))
    with pytest.raises(LogFormatError) as info:
        read_log(data)
    assert "trailing comma: line 2 has 14 cells for the header's 13 columns" in str(info.value)
    assert "empty cell" not in str(info.value)


def test_check_units_passes_a_good_log(rig):
    robot, log, _, _ = rig
    out, wraps = check_units(robot, log, "log.csv")
    assert out is log and wraps == []
    assert screen_log(robot, log).total == 0
    with pytest.raises(InputError, match="in g"):
        check_units(robot, dataclasses.replace(log, acc=log.acc / 9.81), "g.csv")


def test_matched_observers_see_what_the_online_observers_saw(rig):
    """The observer gains matched after the run (estimate's default) replay the observers on
    the inputs the online estimator fed them: a gated 1e300 θ cell and a restart after a dead
    encoder stretch give the numbers of rerunning the estimator at those gains, not the
    glitch (which, replayed from the raw log, made every MOB sample non-finite)."""
    robot, log, _, _ = rig
    bad = damaged(log, theta={300: 1e300}, q=dict.fromkeys(range(500, 700), 1e4))
    est = estimate_log(robot, bad)
    assert est.restarts == 1 and est.restart_ticks == (700,)
    k_o, g_r, _ = match_observer_gains(robot, bad, est)
    matched, _ = with_matched_observers(robot, bad, est)
    rerun = estimate_log(
        robot, bad, EstimatorSettings.from_config(robot, mob_gain=k_o, rtob_cutoff=g_r)
    )
    for attr in ("tau_mob", "tau_rtob"):
        assert np.isfinite(matched[attr]).all(), attr
        np.testing.assert_allclose(matched[attr], rerun[attr], rtol=0, atol=1e-9, err_msg=attr)


def test_an_output_that_is_an_inputs_side_file_is_refused(rig, tmp_path, capsys):
    """A log's side file (run.meta.json) is an input too and is never replaced."""
    _, log, _, _ = rig
    path = write_log(tmp_path / "run.csv", log, meta={"robot": "paper_rig"})
    meta = path.with_name("run.meta.json")
    before = meta.read_bytes()
    args = ["estimate", "paper_rig", str(path), "--quiet", "--out"]
    assert main([*args, str(meta)]) == 2
    assert "would replace the input" in capsys.readouterr().err
    assert meta.read_bytes() == before


def test_a_log_named_like_its_config_is_not_an_input(tmp_path):
    """A YAML config has no side file: ``simulate arm.yaml --out arm.csv`` in the config's
    directory was refused because arm.meta.json counted as the config's. A log's own side
    file still counts."""
    from sea_multilink.cli.guards import check_outputs
    from sea_multilink.errors import OutputError

    cfg = tmp_path / "arm.yaml"
    cfg.write_text("name: arm\n")
    check_outputs([("--out", tmp_path / "arm.csv")], [cfg], force=False)
    log = tmp_path / "run.csv"
    log.write_text("t\n")
    with pytest.raises(OutputError, match="would replace the input"):
        check_outputs([("--out", tmp_path / "run.meta.json")], [log], force=True)


def test_simulate_duration_of_a_fixed_length_scenario_is_refused(tmp_path, capsys):
    """seven-stage has the paper's stage times: --duration used to end in a TypeError."""
    out = tmp_path / "x.csv"
    assert main(["simulate", "paper_rig", "--duration", "0.5", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--duration 0.5: the seven-stage scenario sets its own length" in err
    assert "excitation, calibration-arm" in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("kind", ["arm", "arm-dynamics"])
def test_an_encoder_outage_in_a_fast_swing_does_not_restart_the_filters(arm3_seven_stage, kind):
    """Every link encoder silent (NaN) for 0.5 s from just before arm3's fastest moment: θ is
    not gated against the stale q (the spring-torque bound widens with the time since), so
    nothing restarts; the arm filters, which keep reading the accelerometers, carry q̇ through
    the outage (the kinematic filter within 0.02 rad/s of the truth, measured 0.004; the
    model-based one within 0.2, measured 0.093 on the elbow, whose τ_ext random walk is slow)
    and are within 0.02 rad/s after it (measured 0.004 / 0.006). Before, θ was gated against
    the stale q: the filters restarted with q̇ = 0 (0.019 after) and the model-based filter
    lost its motor-angle input during the outage (0.66)."""
    log = arm3_seven_stage.log
    robot = SeaRobot.from_yaml("arm3", calibrated=False)
    speed = np.abs(np.gradient(log.q, log.t, axis=0)).max(axis=1)
    k0 = int(np.argmax(speed)) - 100
    at = measurements_of(log)
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter=kind))
    err = np.empty((k0 + 400, robot.n))
    for k in range(k0 + 400):
        m = at(k)
        if k0 <= k < k0 + 250:
            m.q[:] = np.nan
        out = est.step(m)
        err[k] = np.abs(out.dq - log.truth.dq[k])
    assert est.restarts == 0
    assert est.gate.counts.sum() == 0
    during = {"arm": 0.02, "arm-dynamics": 0.2}[kind]
    assert err[k0 : k0 + 250].max() < during, err[k0 : k0 + 250].max(axis=0)
    assert err[k0 + 250 :].max() < 0.02, err[k0 + 250 :].max(axis=0)


def test_a_dead_accelerometer_is_gated_as_stuck_not_believed(rig, tmp_path, capsys):
    """A new user's case: the rig's accelerometer reading 0, 0, 0 from t = 1.5 s on gave DE
    errors of 5 N·m with "0 inputs left out" and exit 0. A live sensor whose noise is at
    least its step cannot repeat its whole sample N times in a row (N = 2 for the rig's
    σ = 100 r): from the N-th repeat on its samples are gated (the filter falls back to the
    encoders, as with no samples at all), the estimate says so and exits 1; calibration
    refuses the log; the clean log has no stuck sample."""
    robot, log, _, clean = rig
    N = _stuck_ticks(0.02, 0.000196133, 500.0, 0.002)
    assert N == 2 and GateLimits.from_robot(robot).acc_stuck.tolist() == [N]
    k0 = 750
    acc, missing = log.acc.copy(), log.acc.copy()
    acc[k0:], missing[k0:] = 0.0, np.nan
    dead = dataclasses.replace(log, acc=acc)
    est = estimate_log(robot, dead)
    n_stuck = log.n_ticks - k0 - N
    assert [est.gated[f"acc.acc.{ax}"] for ax in "xyz"] == [n_stuck] * 3
    assert sum(clean.gated.values()) == 0 and not screen_log(robot, log).total
    # as if the sensor had given nothing from then on, once the N believed zeros are forgotten
    gone = estimate_log(robot, dataclasses.replace(log, acc=missing))
    late = slice(k0 + 200, None)
    np.testing.assert_allclose(est["tau_de"][late], gone["tau_de"][late], atol=1e-6)
    report = screen_log(robot, dead)
    assert report.counts["acc.acc.x"] == n_stuck and "stuck" in report.first["acc.acc.x"][2]
    path = write_log(tmp_path / "dead.csv", dead)
    assert main(["estimate", "paper_rig", str(path), "--out", str(tmp_path / "e.csv")]) == 1
    assert "gated acc.acc.x" in capsys.readouterr().out
    # at σ = r a live sensor repeats more often: more repeats are needed; quieter: unchecked
    assert _stuck_ticks(1e-3, 1e-3, None, 0.002) == 8
    assert _stuck_ticks(1e-5, 1e-3, None, 0.002) == 0
    assert _stuck_ticks(0.02, 2e-4, 250.0, 0.002) == 2 * N  # a logger holding each sample


# ----------------------------------------------- link-encoder glitches (the glitch rule)
@pytest.fixture(scope="module")
def arm3_swing() -> tuple[SeaRobot, SeaLog]:
    """arm3 moving (2 s of excitation, 1000 ticks): every joint in motion."""
    robot = SeaRobot.from_yaml("arm3")
    return robot, run_scenario(robot, excitation(robot, duration=2.0), seed=3).log


def _glitched(log: SeaLog, ticks: range | list[int], j: int, dq: float) -> SeaLog:
    q = log.q.copy()
    q[list(ticks), j] += dq
    return dataclasses.replace(log, q=q)


def _rule_off():  # type: ignore[no-untyped-def]
    from unittest import mock

    from sea_multilink.inputs import gating

    return mock.patch.object(gating, "GLITCH_COUNTS", np.inf)


@pytest.mark.parametrize("kind", ["joint", "arm", "arm-dynamics"])
def test_a_link_encoder_glitch_under_the_speed_bound_is_gated_for_every_filter(arm3_swing, kind):
    """0.005 rad on one shoulder sample (104 counts, inside the speed rule's bound) moved DE by
    over 0.5 N·m for tens of ms; the glitch rule gates it (counted), DE stays within 0.01 N·m
    of the clean run's, and nothing in the clean swing is gated."""
    robot, log = arm3_swing
    s = EstimatorSettings.from_config(robot, filter=kind)
    clean = estimate_log(robot, log, s)
    assert sum(clean.gated.values()) == 0
    bad = _glitched(log, [600], 1, 0.005)
    with _rule_off():
        off = estimate_log(robot, bad, s)
    assert off.gated["q.shoulder"] == 0
    assert np.max(np.abs(off["tau_de"] - clean["tau_de"])) > 0.5
    on = estimate_log(robot, bad, s)
    assert on.gated["q.shoulder"] == 1 and sum(on.gated.values()) == 1
    assert on["gated"][600, 1] == 1
    assert np.max(np.abs(on["tau_de"] - clean["tau_de"])) < 0.01


def test_a_burst_of_two_is_gated_and_a_glitch_under_the_threshold_is_believed(arm3_swing):
    """Two glitching samples in a row: both gated (the second against the extrapolation two
    ticks ahead). 10 counts (under GLITCH_COUNTS): believed, and the good samples after it,
    which an extrapolation through it would put 30 counts off, are not gated either."""
    robot, log = arm3_swing
    step = robot.link_encoder_step[1]
    est = estimate_log(robot, _glitched(log, range(600, 602), 1, 0.005))
    assert est.gated["q.shoulder"] == 2
    clean = estimate_log(robot, log)
    assert np.max(np.abs(est["tau_de"] - clean["tau_de"])) < 0.01
    small = estimate_log(robot, _glitched(log, [600], 1, 10 * step))
    assert sum(small.gated.values()) == 0


def test_a_lasting_jump_of_the_encoder_is_taken_from_its_third_sample(arm3_swing):
    """A re-homed encoder (+0.01 rad from tick 600 on) is not a glitch: two samples gated,
    then the readings are taken and q̂ follows them within 20 ms; the rule resumes after."""
    robot, log = arm3_swing
    q = log.q.copy()
    q[600:, 1] += 0.01
    est = estimate_log(robot, dataclasses.replace(log, q=q))
    assert est.gated["q.shoulder"] == 2 and est["gated"][600:602, 1].all()
    assert np.all(np.abs(est["q"][610:, 1] - q[610:, 1]) < 2e-3)
    again = _glitched(dataclasses.replace(log, q=q), [800], 1, 0.005)
    assert estimate_log(robot, again).gated["q.shoulder"] == 3


def test_the_smoother_does_not_see_a_gated_glitch(arm3_swing):
    robot, log = arm3_swing
    s = EstimatorSettings.from_config(robot, filter="arm")
    clean = estimate_log(robot, log, s, smooth=True)
    on = estimate_log(robot, _glitched(log, [600], 1, 0.005), s, smooth=True)
    assert on.gated["q.shoulder"] == 1
    assert np.max(np.abs(on["tau_de"] - clean["tau_de"])) < 0.01
    assert np.max(np.abs(on["dq_smooth"] - clean["dq_smooth"])) < 0.01  # interpolated over


def _parabola_gate(robot: SeaRobot, live: bool, displaced: dict[int, float]) -> list[bool]:
    """Feed InputGate 12 ticks of q = 0.2 + 0.3 t − 4 t² [rad] (which the extrapolation
    3 q₁ − 3 q₂ + q₃ continues exactly), sample k displaced by displaced[k] encoder counts;
    returns which ticks it gated."""
    Ts, step = robot.config.Ts, float(robot.link_encoder_step[0])
    gate = InputGate(robot, live=live)
    hits = []
    for k in range(12):
        t = k * Ts
        q = 0.2 + 0.3 * t - 4.0 * t**2 + displaced.get(k, 0.0) * step
        gate.apply(
            Measurement(t, np.array([q]), np.array([q]), np.zeros((1, 3)), np.full(1, np.nan))
        )
        hits.append(bool(gate.q_gated[0]))
    return hits


def test_the_glitch_rule_against_an_exact_extrapolation(rig):
    """On a parabola the extrapolation is exact, so the rule's decision is the displacement
    against GLITCH_COUNTS: one sample 16.5 counts off is gated, 15.5 is not; two in a row
    are both gated (the second two ticks ahead); one 0.9 × GLITCH_COUNTS off is believed and
    does not make the rule gate the exact samples after it (an extrapolation through it is
    2.7 × GLITCH_COUNTS off them); without ``live`` nothing is gated."""
    from sea_multilink.inputs.gating import GLITCH_COUNTS

    robot = rig[0]
    G = GLITCH_COUNTS
    assert _parabola_gate(robot, True, {}) == [False] * 12
    assert _parabola_gate(robot, True, {6: G + 0.5}) == [k == 6 for k in range(12)]
    assert not any(_parabola_gate(robot, True, {6: G - 0.5}))
    assert _parabola_gate(robot, True, {6: G + 0.5, 7: G + 0.5}) == [k in (6, 7) for k in range(12)]
    assert not any(_parabola_gate(robot, True, {6: 0.9 * G}))
    assert not any(_parabola_gate(robot, False, {6: 10 * G}))


# ---------------------------------------------- motor-encoder glitches (the θ glitch rule)
def _motor_gate(
    robot: SeaRobot, displaced: dict[int, float], *, told: bool = True, missing: tuple = ()
) -> tuple[list[bool], list[float], InputGate, np.ndarray]:
    """Feed InputGate 16 ticks of a free motor driven by torque steps (J_m θ̈ = τ_m, τ_m held
    over each tick: θ is the commanded part exactly, which the motor model predicts exactly),
    sample k displaced by displaced[k] motor counts, the ticks ``missing`` NaN, the commands
    told (``told``). Returns which ticks it gated, the θ it passed on, the gate and the exact
    θ."""
    Ts, step = robot.config.Ts, float(robot.motor_encoder_step[0])
    J = float(robot.J_m[0])
    tau = np.where(np.arange(16) < 9, 2.0, -100.0)  # a torque step at tick 9
    tau[1] = 12.0
    theta, v = np.zeros(16), 0.0
    theta[0] = 0.3
    for k in range(1, 16):  # exact: constant acceleration τ/J over each tick
        a = tau[k - 1] / J
        theta[k] = theta[k - 1] + v * Ts + 0.5 * a * Ts**2
        v += a * Ts
    gate = InputGate(robot, live=True)
    hits, passed = [], []
    for k in range(16):
        th = theta[k] + displaced.get(k, 0.0) * step
        th = np.nan if k in missing else th
        q = theta[k] - 1e-3  # a spring torque well inside the bounds
        gate.apply(Measurement(k * Ts, np.array([q]), np.array([th]), np.zeros((1, 3)),
                               np.full(1, np.nan)))  # fmt: skip
        hits.append(bool(gate.counts[robot.n]))  # θ's column
        gate.counts[:] = 0
        passed.append(float(gate.out.theta[0]))
        if told:
            gate.command(np.array([tau[k]]))
    return hits, passed, gate, theta


def test_the_theta_glitch_rule_against_an_exact_motor_model(rig):
    """On a motor driven by torque steps the model's prediction is exact and the plain
    quadratic is not (the step at tick 9 puts it far beyond THETA_GLITCH_COUNTS off the good
    sample at tick 10): nothing is gated. A sample G + 0.5 counts off where the command was
    steady is gated and G − 0.5 is not; right after the step the distance grows by the
    model's correction (MOTOR_MODEL_MARGIN); a gated or missing sample is replaced by the
    prediction (exact here); without the commands, nothing is gated."""
    from sea_multilink.inputs.gating import MOTOR_MODEL_MARGIN, THETA_GLITCH_COUNTS

    robot = rig[0]
    G, step = THETA_GLITCH_COUNTS, float(robot.motor_encoder_step[0])
    Ts, J = robot.config.Ts, float(robot.J_m[0])
    hits, passed, _, theta = _motor_gate(robot, {})
    assert not any(hits)
    quadratic = 3 * theta[9] - 3 * theta[8] + theta[7]
    correction = abs(theta[10] - quadratic) / step  # = Ts²/(2 J) |τ_9 − τ_7| / step
    assert correction == pytest.approx(0.5 * Ts**2 / J * 102.0 / step, rel=1e-6)
    assert correction > 3 * G
    assert _motor_gate(robot, {7: G + 0.5})[0] == [k == 7 for k in range(16)]
    assert not any(_motor_gate(robot, {7: G - 0.5})[0])
    assert MOTOR_MODEL_MARGIN == 1.0
    assert not any(_motor_gate(robot, {10: G + 0.5})[0])
    assert _motor_gate(robot, {10: G + correction + 0.5})[0] == [k == 10 for k in range(16)]
    # gated twice in a row, then (four good ones later) one missing: each replaced by the
    # exact prediction
    hits, passed, _, theta = _motor_gate(robot, {7: 3 * G, 8: 3 * G}, missing=(14,))
    assert hits == [k in (7, 8) for k in range(16)]
    np.testing.assert_allclose(np.array(passed)[[7, 8, 14]], theta[[7, 8, 14]], rtol=0, atol=1e-12)
    assert not any(_motor_gate(robot, {7: 10 * G}, told=False)[0])


@pytest.fixture(scope="module")
def arm3_force_step() -> tuple[SeaRobot, SeaLog, int, int]:
    """arm3's force step with rr+comp (torque steps of up to 16 N·m per tick on the shoulder):
    the log, the force joint and the tick 2 after the step."""
    from sea_multilink.experiments.force_step import run_force_step

    robot = SeaRobot.from_yaml("arm3")
    fs = run_force_step(robot, seed=0)
    k = round(fs.scenario.t_step / robot.config.Ts) + 2
    return robot, fs.result.log, fs.scenario.joint, k


def test_no_theta_false_alarm_on_torque_steps_where_a_quadratic_would_gate(arm3_force_step):
    """The clean force step: the θ rule gates nothing; the same rule with the motor model
    taken out (J_m → ∞: the plain quadratic) gates good samples at the torque steps."""
    robot, log, _, _ = arm3_force_step
    clean = estimate_log(robot, log)
    assert sum(v for c, v in clean.gated.items() if c.startswith("theta.")) == 0
    plain = SeaRobot.from_yaml("arm3")
    plain.J_m = np.full(robot.n, 1e30)
    gate, at = InputGate(plain, live=True), measurements_of(log)
    for k in range(log.n_ticks):
        gate.apply(at(k))
        gate.command(log.tau_m[k])
    assert gate.counts[robot.n : 2 * robot.n].sum() > 0


@pytest.mark.parametrize("where", ["step", "swing"])
def test_a_motor_encoder_glitch_is_gated_and_predicted_through(arm3_force_step, arm3_swing, where):
    """2^8 motor counts on one θ sample (inside the speed and spring-torque bounds) moved DE by
    K·Δθ (1.47 N·m on arm3's shoulder) for that tick, and MOB/RTOB by 0.1 N·m; gated, and
    replaced by the motor model's prediction, DE stays within 0.05 N·m of the clean run's,
    while the force step's torque rises (the model carries the prediction) and in a swing."""
    from unittest import mock

    from sea_multilink.inputs import gating

    if where == "step":  # 60 ms after the torque step (the rule is blind for 2-10 ticks
        robot, log, j, k = arm3_force_step  # right after it: benchmarks/encoder_glitch.py)
        k += 28
    else:
        robot, log = arm3_swing
        j, k = 1, 600
    theta = log.theta.copy()
    theta[k, j] += 256 * robot.motor_encoder_step[j]
    bad = dataclasses.replace(log, theta=theta)
    clean = estimate_log(robot, log)
    with mock.patch.object(gating, "THETA_GLITCH_COUNTS", np.inf):
        off = estimate_log(robot, bad)
    assert np.max(np.abs(off["tau_de"] - clean["tau_de"])) > 1.0
    on = estimate_log(robot, bad)
    name = robot.joint_names[j]
    assert on.gated[f"theta.{name}"] == 1 and sum(on.gated.values()) == 1
    for key in ("tau_de", "tau_mob", "tau_rtob"):
        assert np.max(np.abs(on[key] - clean[key])) < 0.05, key


# ------------------------- a light link ringing on its spring (issue #12, a user's xArm7)
def _ringing_gate(
    robot: SeaRobot, amplitude: float, glitch_at: int | None = None, ticks: int = 60
) -> tuple[list[bool], float]:
    """Feed InputGate a link ringing on its spring with the motor held: q = 0.3 + A sin(ω t),
    θ = 0.3, ω = √(K / M) the rig's own locked-motor link mode (M constant: the rig's
    J_link), each sample rounded to the encoder's count; ``amplitude`` A in counts; one
    sample displaced by 2^8 counts at ``glitch_at``. Returns which ticks the gate gated and
    the largest departure of the clean samples from the extrapolation 3 q₁ − 3 q₂ + q₃
    [counts]."""
    Ts, step = robot.config.Ts, float(robot.link_encoder_step[0])
    w = math.sqrt(robot.K[0] / robot.mass_matrix(np.zeros(1))[0, 0])
    t = np.arange(ticks) * Ts
    counts = np.round((0.3 + amplitude * step * np.sin(w * t)) / step)
    if glitch_at is not None:
        counts[glitch_at] += 256
    q = counts * step
    gate, hits = InputGate(robot, live=True), []
    for k in range(ticks):
        gate.apply(Measurement(t[k], q[k : k + 1], np.array([0.3]), np.zeros((1, 3)),
                               np.full(1, np.nan)))  # fmt: skip
        hits.append(bool(gate.q_gated[0]))
    clean = np.round((0.3 + amplitude * step * np.sin(w * t)) / step)
    departure = np.abs(clean[3:] - 3 * clean[2:-1] + 3 * clean[1:-2] - clean[:-3]).max()
    return hits, float(departure)


def test_a_light_link_ringing_on_its_spring_is_not_a_glitch_but_a_glitch_on_it_is():
    """init's xArm7 joint7 (K = 50 N·m/rad on 1.4e-4 kg·m²) rings at ω·Ts ≈ 1.2 after the
    tip leaves the plate, and the plain quadratic extrapolation is then up to 22 counts off
    working samples: the rule gated 6 of a clean seven-stage log. The same physics on the
    rig, stiffened to ω·Ts = 1.2: a link ringing on its spring 24 counts off the
    extrapolation is not gated (it is without the springs' term: LINK_MODEL_MARGIN = 0), and
    a 2^8-count glitch on it is gated at a third of its ticks, never a good sample before."""
    from unittest import mock

    from sea_multilink.inputs import gating

    base = SeaRobot.from_yaml("paper_rig")
    Ts, M = base.config.Ts, float(base.mass_matrix(np.zeros(1))[0, 0])
    K = (1.2 / Ts) ** 2 * M  # 1.4e5 N·m/rad; the torque limit raised with it (the swing's
    joint = base.config.joints[0].model_copy(update={"stiffness": K, "torque_limit": 400.0})
    robot = SeaRobot(base.config.model_copy(update={"joints": [joint]}))
    A = 17.0  # counts: A (2 sin(ω Ts / 2))³ ≈ 24 counts of departure; K A: 230 N·m)
    hits, departure = _ringing_gate(robot, A)
    assert departure > 1.4 * gating.GLITCH_COUNTS
    assert not any(hits)
    with mock.patch.object(gating, "LINK_MODEL_MARGIN", 0.0):
        assert sum(_ringing_gate(robot, A)[0]) >= 3  # the plain rule's false alarms
    tested = 0
    for k in range(10, 50):
        glitched = _ringing_gate(robot, A, glitch_at=k)[0]
        assert not any(glitched[:k])
        tested += glitched[k]
    # 14 of 40: where the newest sample lies within a third of the distance of its own
    # extrapolation (what keeps a believed glitch from getting good samples gated)
    assert tested >= 12
    # at rest (θ − q constant) the springs' term is zero: the rule is as before
    assert _ringing_gate(robot, 0.0, glitch_at=30)[0] == [k == 30 for k in range(60)]


def test_the_springs_term_is_the_inverse_inertia_times_stiffness_over_the_workspace():
    """spring_gain: |M⁻¹|_ji K_i at its largest over the workspace, checked on arm3 against
    M(q)⁻¹ at a few of those poses and the rig's exactly (M = J_link constant)."""
    from sea_multilink.inputs.gating import spring_gain
    from sea_multilink.robot import workspace_poses

    rig = SeaRobot.from_yaml("paper_rig")
    J = float(rig.mass_matrix(np.zeros(1))[0, 0])
    assert spring_gain(rig)[0, 0] == pytest.approx(rig.K[0] / J, rel=1e-12)
    arm = SeaRobot.from_yaml("arm3")
    B = spring_gain(arm)
    for q in workspace_poses(arm.q_lower, arm.q_upper)[:5]:
        assert np.all(np.abs(np.linalg.inv(arm.mass_matrix(q))) * arm.K[None, :] <= B + 1e-9)
    poses = workspace_poses(arm.q_lower, arm.q_upper)
    largest_M = np.max([np.diag(arm.mass_matrix(q)) for q in poses], axis=0)
    assert np.all(np.diag(B) > arm.K / largest_M)  # (M⁻¹)_jj ≥ 1 / M_jj


def test_the_gated_lines_name_the_rule_the_column_the_count_and_the_first_ticks(rig):
    """estimate's summary line per column: how many, by which rule, the first ticks and times
    (it said only 'impossible for the robot or a glitch')."""
    from sea_multilink.cli.estimate import gated_lines

    robot, log, _, _ = rig
    step = float(robot.link_encoder_step[0])
    q = log.q.copy()
    q[[600, 900], 0] += 256 * step  # two glitches
    q[1200, 0] = 1e4  # an int32 wrap: far outside the limits
    est = estimate_log(robot, dataclasses.replace(log, q=q))
    assert est.gated_rules["q.joint"] == {gating_rule(2): 2, gating_rule(0): 1}
    assert est.gated_ticks["q.joint"] == (600, 900, 1200)
    (line,) = gated_lines(est)
    assert line.startswith("gated q.joint: 3 of 1500 samples (0.2 %), 2 by the link-encoder "
                           "glitch rule")  # fmt: skip
    assert "1 by far outside the URDF limits" in line
    assert "the first at ticks 600, 900, 1200 (t = 1.2000, 1.8000, 2.4000 s)" in line


def gating_rule(code: int) -> str:
    from sea_multilink.inputs.gating import RULES

    return RULES[code]


def test_init_s_xarm7_clean_log_gates_nothing_and_its_glitches_are_gated(tmp_path):
    """The new user's trial: example-robot-data's xArm7 configured by ``init``, its clean
    seven-stage log. The plain quadratic rule gated 6 samples of q.joint7 where the light
    wrist rings after the tip leaves the plate (t = 4.27-4.30 s); with the springs' term none.
    A 2^8-count glitch every 25 ticks of joint7 (the ringing included) and of joint4 (the
    press joint) is gated at 99 % of them or more (joint7: 2 of 220 believed in the ringing,
    where the plain rule believed 5 and gated 10 good samples), and no good sample is gated
    but the one after a glitch believed."""
    from sea_multilink.experiments.scenarios import seven_stage
    from sea_multilink.scaffold import init_robot

    res = init_robot("xarm7", "example-robot-data:xarm_description/urdf/xarm7.urdf", tmp_path)
    robot = SeaRobot.from_yaml(res.config)
    log = run_scenario(robot, seven_stage(robot), seed=0).log

    def gated(lg: SeaLog) -> np.ndarray:
        gate, at, out = InputGate(robot, live=True), measurements_of(lg), []
        for k in range(lg.n_ticks):
            gate.apply(at(k))
            gate.command(lg.tau_m[k])
            out.append(gate.q_gated.copy())
        return np.array(out)

    assert not gated(log).any()
    ticks = np.arange(20, log.n_ticks, 25)
    for j in (3, 6):
        hit = gated(_glitched(log, list(ticks), j, 256 * float(robot.link_encoder_step[j])))
        missed = ticks[~hit[ticks, j]]
        good_gated = np.setdiff1d(np.flatnonzero(hit[:, j]), ticks)
        # (the speed rule may gate the sample after a glitch believed: the step back)
        assert set(good_gated) <= set(missed + 1)
        assert len(missed) <= 0.01 * len(ticks)
