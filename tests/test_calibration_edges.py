"""Calibration on recordings as users bring them (issue 11): logs that start and stop
mid-swing, a 0.3 s dropout, a URDF with a rotation in every joint origin and a tilted axis
(the bundled tilt3), the fit-quality guard, structural observability, whole-arm runs."""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from sea_multilink.config import bundled_config_path, load_config
from sea_multilink.errors import IdentificationError
from sea_multilink.experiments.identification_runs import mid_swing, uncalibrated
from sea_multilink.experiments.scenarios import calibration, calibration_arm, run_scenario
from sea_multilink.identification import accel_calibration as ac
from sea_multilink.identification import edges
from sea_multilink.identification.edges import settling_time, usable_samples
from sea_multilink.log import SeaLog, write_log
from sea_multilink.robot import SeaRobot
from sea_multilink.sensors.accel_model import SensorGeometry

TILT3 = "tilt3"  # a rotation in every joint origin, a tilted elbow axis


def _errors(true: SeaRobot, est: ac.MountEstimate, k: int) -> tuple[float, float, float]:
    """Position error off the joint axis [m], orientation error [deg], bias error [m/s²]."""
    gt = SensorGeometry.from_robot(true)
    u = gt.axis[k]
    dp = est.p0 - gt.p0[k]
    c = (np.trace(est.R0.T @ gt.R0[k]) - 1) / 2
    ang = math.degrees(math.acos(min(1.0, max(-1.0, c))))
    return (
        float(np.linalg.norm(dp - u * (u @ dp))),
        ang,
        float(np.max(np.abs(est.bias - gt.bias[k]))),
    )


def _mid_swing(log: SeaLog, j: int) -> SeaLog:
    """The log cut at the fastest tick of joint j in its first and last quarter
    (identification_runs.mid_swing): it starts and stops in motion."""
    cut = mid_swing(log, j)
    v = np.abs(np.gradient(log.q[:, j], log.Ts))
    i0, i1 = np.searchsorted(log.t, [cut.t[0], cut.t[-1]])
    assert v[i0] > 0.3 and v[i1] > 0.3  # rad/s: in motion at both ends
    return cut


@pytest.fixture(scope="session")
def rotated() -> tuple[SeaRobot, SeaRobot, SeaLog]:
    """tilt3 (truth), its uncalibrated config, and a shoulder swing cut mid-swing."""
    true = SeaRobot.from_yaml(TILT3, calibrated=False)
    nominal = SeaRobot(uncalibrated(load_config(TILT3)))
    log = run_scenario(true, calibration(true, joint="shoulder", seconds_per_joint=14.0), seed=1)
    return true, nominal, _mid_swing(log.log, 1)


def test_usable_samples_counts_edges_gaps_and_saturation() -> None:
    Ts = 0.002
    t = np.concatenate([np.arange(2000), np.arange(2150, 5000)]) * Ts  # 0.3 s of rows gone
    missing = np.zeros(len(t), bool)
    missing[3000:3100] = True  # a dropout of the sensor
    missing[3500] = True  # one missing sample: interpolated, not a dropout
    sat = np.zeros(len(t), bool)
    sat[4000:4003] = True
    settle = settling_time(10.0, 4)
    assert settle == pytest.approx(math.log(1e5) / (2 * math.pi * 10 * math.sin(math.pi / 8)))
    k = math.ceil(settle / Ts)
    u = usable_samples(t, Ts, settle, missing=missing, saturated=sat)
    assert u.n_segments == 2
    assert u.n_edge == 4 * k  # both ends of both segments
    assert u.n_missing == 101 and u.n_saturated == 3
    assert u.n_near_gap == 2 * k and u.n_near_saturation == 2 * k
    assert int(u.use.sum()) + sum(u.counts().values()) == len(t)
    assert not u.use[3100 + k - 1] and u.use[3100 + k + 1] and u.use[3501]


def test_mid_swing_edges_reproduce_the_failure(rotated, monkeypatch) -> None:
    """At the true mount, the samples near the ends of a log that stops in motion are far
    off (the issue's failure: the filters ring there); the edge rule leaves them out."""
    true, _, log = rotated
    geom = SensorGeometry.from_robot(true)
    k = 1

    def rms_at_truth() -> tuple[float, float]:
        m = ac.SensorRecord(true, log, k, 0.05, geom, 10.0)
        r = m.predict(geom.p0[k], geom.R0[k], geom.bias[k]) - m.y
        return float(np.max(np.sqrt(np.mean(r**2, axis=0)))), m.spec

    kept, spec = rms_at_truth()
    assert kept < 1.5 * spec
    monkeypatch.setattr(ac, "settling_time", lambda *a, **kw: 0.0)
    with_edges, _ = rms_at_truth()
    assert with_edges > 10 * spec, (with_edges, spec)


@pytest.mark.parametrize("dropout", ["none", "rows", "sensor"])
def test_rotated_origins_mid_swing_and_dropout(rotated, dropout: str) -> None:
    true, nominal, log = rotated
    k = 1  # acc_link2, on the shoulder whose origin is rotated by rpy (0.107, 0.334, 0.318)
    mid = log.n_ticks // 2
    if dropout == "rows":  # 0.3 s of the recording lost: t jumps
        keep = np.r_[0:mid, mid + 150 : log.n_ticks]
        log = SeaLog(
            log.t[keep], log.joint_names, log.sensor_names, log.q[keep], log.theta[keep],
            log.tau_m[keep], log.acc[keep],
        )  # fmt: skip
    elif dropout == "sensor":  # the accelerometer silent for 0.3 s
        acc = log.acc.copy()
        acc[mid : mid + 150] = np.nan
        log = replace(log, acc=acc)
    est = ac.calibrate_accelerometer(nominal, log, "acc_link2")
    dp, ang, db = _errors(true, est, k)
    assert dp < 0.5e-3 and ang < 0.05 and db < 0.005, (dp, ang, db)
    assert np.all(est.spec_ratio < 1.5), est.spec_ratio
    left = est.extra["left_out"]
    if dropout == "rows":
        assert left["edge"] == 4 * math.ceil(est.extra["settle_s"] / log.Ts)  # type: ignore[index, operator]
    if dropout == "sensor":
        assert left["missing"] == 150 and left["near_gap"] > 0  # type: ignore[index]


def _smooth_fast(n: int, Ts: float = 1e-3) -> np.ndarray:
    """A signal faster than any the bundled runs record: 5 at 3 Hz plus 2 at 40 Hz."""
    t = np.arange(n) * Ts
    return 5.0 * np.sin(2 * np.pi * 3 * t) + 2.0 * np.sin(2 * np.pi * 40 * t)


def test_spikes_found_exactly_steps_left_in() -> None:
    """One-, two- and three-sample spikes are found exactly (not their neighbours, which a
    spike pulls: the greedy worst-first choice took the neighbour of a two-sample spike),
    a 10-sample step is left in (a feature, not a spike), and fast smooth motion with
    white noise at the spec gives no spike in 400 000 samples."""
    rng = np.random.default_rng(0)
    x = _smooth_fast(400_000) + rng.normal(0.0, 0.01, 400_000)
    assert not edges.find_spikes(x, noise=0.01).any()
    y = x.copy()
    y[5000] += 30.0
    y[9000] += 0.2  # 20 sigma
    y[12000:12002] += 1.0
    y[20000:20003] -= 0.5
    y[15000:15010] += 3.0  # a step of 10 samples: a feature
    found = np.nonzero(edges.find_spikes(y, noise=0.01))[0].tolist()
    assert found == [5000, 9000, 12000, 12001, 20000, 20001, 20002]


def test_spike_false_alarm_rate_is_the_gaussian_one(monkeypatch) -> None:
    """The threshold is the two-sided Gaussian quantile of SPIKE_FALSE_ALARM on the
    prediction's noise (1 + w·w times a sample's): at 1e-3 on white noise of the spec's
    level the rate is within [p/3, p]; with a spec 2x too low the local noise takes over,
    within 2p. A wrong gain (or quantile) moves it by orders of magnitude."""
    monkeypatch.setattr(edges, "SPIKE_FALSE_ALARM", 1e-3)
    x = np.random.default_rng(1).normal(0.0, 1.0, 1_000_000)
    assert 1e-3 / 3 < edges.find_spikes(x, noise=1.0).mean() <= 1e-3
    assert edges.find_spikes(x, noise=0.5).mean() < 2e-3


def test_no_spikes_in_quantised_or_slow_sensors() -> None:
    """A quantised encoder (17 bits) moving fast and at rest, and a sensor at a quarter of
    the tick rate (NaN between its samples) with a dropout: no false spike; a 3-count
    glitch of the encoder is found, and a spike of the slow sensor at its own tick."""
    step = 2 * np.pi / 2**17
    n = 100_000
    t = np.arange(n) * 1e-3
    stop = np.clip((t - 50.0) / 2.0, 0.0, 1.0)  # comes to rest smoothly from 50 s to 52 s
    q = (0.5 * np.sin(2 * np.pi * t) + np.sin(2 * np.pi * 7 * t)) * 0.5 * (1 + np.cos(np.pi * stop))
    q = np.round(q / step) * step
    assert not edges.find_spikes(q, noise=0.0, resolution=step).any()
    q[30_000] += 0.05
    q[70_000] += 3 * step
    assert np.nonzero(edges.find_spikes(q, noise=0.0, resolution=step))[0].tolist() == [
        30_000,
        70_000,
    ]
    acc = np.full((n, 3), np.nan)
    rng = np.random.default_rng(2)
    t4 = t[::4]
    slow = 5.0 * np.sin(2 * np.pi * 3 * t4) + 0.5 * np.sin(2 * np.pi * 15 * t4)
    acc[::4] = slow[:, None] + rng.normal(0.0, 0.01, (n // 4, 3))
    acc[40_000:40_400] = np.nan  # a dropout
    assert not edges.spikes_in_log(t, acc, 1e-3, noise=0.01, per_sample=4).any()
    acc[20_004, 1] += 5.0
    found = edges.spikes_in_log(t, acc, 1e-3, noise=0.01, per_sample=4)
    assert np.nonzero(found)[0].tolist() == [20_004]


@pytest.mark.parametrize("glitch", ["accelerometer", "encoder"])
def test_one_spike_moves_nothing(rotated, glitch: str) -> None:
    """One +30 m/s² accelerometer sample (within the range) or one 0.05 rad encoder glitch
    in the middle of the mid-swing log: the fit equals the clean one (within a tenth of
    each standard error), the residual stays at the spec (before: 18.6x and 10.9x, 130 and 148
    outlier samples, a failed guard) and the spike is counted."""
    _, nominal, log = rotated
    clean = ac.calibrate_accelerometer(nominal, log, "acc_link2")
    i = log.n_ticks // 2
    if glitch == "accelerometer":
        i = int(np.nonzero(np.isfinite(log.acc[i:, 1, 0]))[0][0]) + i
        acc = log.acc.copy()
        acc[i, 1, 0] += 30.0
        log = replace(log, acc=acc)
    else:
        q = log.q.copy()
        q[i, 1] += 0.05
        log = replace(log, q=q)
    est = ac.calibrate_accelerometer(nominal, log, "acc_link2")
    assert est.extra["left_out"]["spike"] == 1  # type: ignore[index]
    assert est.extra["n_outliers"] == 0
    assert np.all(est.spec_ratio < 1.5), est.spec_ratio
    # one sample of 6000 out: each parameter moves by a small part of its standard error
    moved = np.abs(est.value - clean.value) / clean.std_error
    assert np.all(moved[clean.observable] < 0.1), dict(zip(est.names, moved, strict=True))


def test_horizontal_axis_rig_bias_recovered() -> None:
    """The issue's single-joint rig case: gravity turns through the sensor frame, so the
    bias is observable and recovered from a mid-swing log; d_S (fixed axis) is not."""
    true = SeaRobot.from_yaml("paper_rig", calibrated=False)
    nominal = SeaRobot(uncalibrated(load_config("paper_rig")))
    log = run_scenario(true, calibration(true, seconds_per_joint=12.0), seed=2).log
    est = ac.calibrate_accelerometer(nominal, _mid_swing(log, 0), "acc")
    obs = dict(zip(est.names, est.observable, strict=True))
    assert not obs["d_S"] and all(obs[n] for n in est.names if n != "d_S")
    cfg = true.config.accelerometers[0]
    np.testing.assert_allclose(est.bias, cfg.bias, atol=0.002)
    assert abs(math.degrees(est.value[0] - cfg.mount.theta_S)) < 0.05  # type: ignore[union-attr]
    assert np.all(est.spec_ratio < 1.5)


def _cli(argv: list[str]) -> int:
    from sea_multilink.cli.identification import register

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return int(args.func(args))


@pytest.fixture(scope="session")
def arm_run(tmp_path_factory) -> tuple[Path, Path]:
    """A whole-arm run of tilt3 (calibration-arm, cut mid-move) and its nominal config."""
    d = tmp_path_factory.mktemp("arm")
    true = SeaRobot.from_yaml(TILT3, calibrated=False)
    log = run_scenario(true, calibration_arm(true, duration=16.0), seed=3).log
    log = log.window(1.9, log.t[-1] - 1.3)
    write_log(d / "arm.csv", log)
    path = bundled_config_path(TILT3)
    raw = yaml.safe_load(path.read_text())
    raw["urdf"] = str((path.parent / raw["urdf"]).resolve())
    nominal = uncalibrated(load_config(TILT3))
    for a, acc in zip(raw["accelerometers"], nominal.accelerometers, strict=True):
        m = acc.mount
        a["mount"] = m.model_dump()
        a["bias"] = [0.0, 0.0, 0.0]
    (d / "nominal.yaml").write_text(yaml.safe_dump(raw))
    return d / "nominal.yaml", d / "arm.csv"


def test_whole_arm_calibration_all_sensors(arm_run, tmp_path, capsys) -> None:
    from sea_multilink.robot.calibration import read_result

    cfg, log = arm_run
    out = tmp_path / "cal"
    assert _cli(["calibrate", str(cfg), str(log), "--sensor", "all", "--out", str(out)]) == 0
    true = SeaRobot.from_yaml(TILT3, calibrated=False)
    gt = SensorGeometry.from_robot(true)
    # the written files, applied as a config's `calibration:` (what every command then uses)
    raw = yaml.safe_load(cfg.read_text())
    raw["calibration"] = str(out)
    (tmp_path / "calibrated.yaml").write_text(yaml.safe_dump(raw))
    applied = SensorGeometry.from_robot(SeaRobot.from_yaml(tmp_path / "calibrated.yaml"))
    for k, s in enumerate(true.sensor_names):
        data = read_result(out / f"{s}.yaml")
        assert data["fit_quality"]["passed"] is True
        assert max(data["fit_quality"]["ratio"]) < 1.5
        if k > 0:  # an upstream joint tilts the axis: the position along it is recovered
            assert data["unobservable"] == []
            assert np.max(np.abs(applied.p0[k] - gt.p0[k])) < 1e-3
    # acc_link1, 1.5 cm from the vertical base axis: its tilt and biases stay weakly
    # determined in 12.8 s; the file records, and the console prints, how long to record
    need = read_result(out / "acc_link1.yaml")["needed_duration_s"]
    assert set(need) >= {"alpha_S", "b_y"} and min(need.values()) > 20.0, need
    printed = capsys.readouterr().out
    assert "accelerometer acc_link3" in printed
    # 2.01e3 s of the same motion: more than the practical 10 min, so the guidance says to
    # record a different motion rather than a longer one (it once said "record ... 4.29e+05 s")
    longest = max(need.values())
    assert longest > 600.0
    assert f"the same motion would need about {longest:.3g} s" in printed
    assert "record a different motion rather than a longer one" in printed


def test_fit_quality_guard_wrong_link(arm_run, tmp_path, capsys) -> None:
    """acc_link3 sits on the forearm; the config says the upper arm (link2, shoulder)."""
    from sea_multilink.robot.calibration import read_result

    cfg, log = arm_run
    raw = yaml.safe_load(cfg.read_text())
    raw["accelerometers"][2].update(link="link2", joint="shoulder")
    bad = tmp_path / "wrong_link.yaml"
    bad.write_text(yaml.safe_dump(raw))
    out = tmp_path / "acc_link3.yaml"
    argv = ["calibrate", str(bad), str(log), "--sensor", "acc_link3", "--out", str(out)]
    with pytest.raises(IdentificationError, match="fit-quality guard"):
        _cli(argv)
    err = capsys.readouterr().err
    assert "wrong `link` or `joint`" in err and "latency" in err
    data = read_result(out)  # written either way, with the ratio
    assert data["fit_quality"]["passed"] is False and max(data["fit_quality"]["ratio"]) > 3
    assert _cli([*argv, "--force"]) == 0
