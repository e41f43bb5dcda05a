"""Gyroscope bias calibration with its accelerometer's mount rotation (#12.5): recovery of a
known bias from a simulated log that starts and stops mid-motion, the residual against the
spec, and the check that refuses a gyro whose axes are not its accelerometer's."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sea_multilink import SeaRobot
from sea_multilink.config import load_config, with_gyros
from sea_multilink.experiments.scenarios import calibration, run_scenario
from sea_multilink.identification.accel_calibration import calibrate_gyro
from sea_multilink.identification.pipeline import calibrate_sensor, gyro_fit_error
from sea_multilink.robot.calibration import apply_calibration

BIAS = np.array([[0.01, -0.02, 0.005], [0.012, 0.015, -0.01], [-0.01, 0.0, 0.02]])
SPEC = {"noise": 0.09, "range": 35.0}  # 0.005 rad/s/√Hz through a 250 Hz first-order filter


@pytest.fixture(scope="module")
def swing():
    """arm3's shoulder swinging (the calibration scenario), with gyros of known bias, cut to
    a window that starts and ends in motion; and the nominal robot (zero gyro bias)."""
    true = SeaRobot(with_gyros(load_config("arm3"), SPEC, bias=BIAS))
    log = run_scenario(true, calibration(true, joint="shoulder", seconds_per_joint=6.0), seed=3).log
    window = log.window(1.5, 5.0)
    assert np.all(np.abs(window.truth.dq[[0, -1], 1]) > 0.3)  # mid-motion at both ends
    return SeaRobot(with_gyros(load_config("arm3"), SPEC)), window


@pytest.mark.parametrize("sensor", ["acc_link1", "acc_link2", "acc_link3"])
def test_gyro_bias_recovered_mid_motion(swing, sensor):
    """The bias of each gyro within 4 standard errors (plus 1 mrad/s) of the truth, the
    standard error itself at the level of noise/√(independent samples) (~2 mrad/s here),
    the residual at the spec's level (0.8-1.3 x), the edges of the log left out."""
    nominal, log = swing
    k = nominal.sensor_names.index(sensor)
    est = calibrate_gyro(nominal, log, sensor)
    err = np.abs(est.bias - BIAS[k])
    assert np.all(err < 4 * est.std_error + 1e-3), (err, est.std_error)
    assert np.all(est.std_error < 0.004)
    assert np.all((est.spec_ratio > 0.8) & (est.spec_ratio < 1.3)), est.spec_ratio
    assert est.left_out["edge"] > 0 and est.n_used > 1000
    assert gyro_fit_error(est) is None


def test_a_gyro_turned_against_its_accelerometer_is_refused(swing):
    """With the mount rotation 3° off (about an axis across the shoulder's, which the link
    turns about), the gyro's residual is several times its spec: the check names it; a turn
    about the shoulder axis itself is invisible to this motion, and the check passes."""
    nominal, log = swing
    k = 1
    R0 = np.array(nominal.model.frames[nominal.sensor_frame_ids[k]].placement.rotation)
    w = np.nanmean(np.abs(log.gyro[:, k]), axis=0)
    axis_seen = np.eye(3)[int(np.argmax(w))]  # the sensor axis the shoulder turns about
    across = np.cross(axis_seen, [1.0, 1.0, 1.0])
    across /= np.linalg.norm(across)
    bad = R0 @ Rotation.from_rotvec(np.radians(3.0) * across).as_matrix()
    est = calibrate_gyro(nominal, log, "acc_link2", R0=bad)
    assert np.max(est.spec_ratio) > 3.0
    msg = gyro_fit_error(est)
    assert msg is not None and "does not fit its accelerometer's mount" in msg
    about = R0 @ Rotation.from_rotvec(np.radians(3.0) * axis_seen).as_matrix()
    assert gyro_fit_error(calibrate_gyro(nominal, log, "acc_link2", R0=about)) is None


def test_gyro_bias_in_the_result_file_is_applied(swing, tmp_path):
    """calibrate_sensor fits the gyro with the accelerometer's calibrated rotation and writes
    its bias into the sensor's file; a config reading that directory applies it."""
    nominal, log = swing
    _, res, gyro = calibrate_sensor(nominal, log, "acc_link2")
    assert gyro is not None and res.gyro is not None
    assert res.gyro["fit_quality"]["passed"]
    np.testing.assert_allclose(res.gyro["bias"], BIAS[1], atol=0.01)
    res.write(tmp_path / "acc_link2.yaml")
    cfg = nominal.config.model_copy(update={"calibration": str(tmp_path)})
    applied, _, _ = apply_calibration(cfg)
    assert applied.accelerometers[1].gyro.bias == tuple(res.gyro["bias"])
    assert applied.accelerometers[0].gyro.bias == (0.0, 0.0, 0.0)  # no file for it


def test_cli_calibrate_prints_the_gyro_and_refuses_swapped_axes(swing, tmp_path, capsys):
    """`sea-multilink calibrate` on a config with gyros: prints the gyro bias and its
    residual against the spec, writes the gyro section; a log whose gyro axes are swapped
    (x and y: a gyro mounted otherwise than its accelerometer) fails the guard."""
    import argparse

    import yaml

    from sea_multilink.cli.identification import register
    from sea_multilink.config import bundled_config_path
    from sea_multilink.errors import IdentificationError
    from sea_multilink.log import write_log
    from sea_multilink.robot.calibration import read_result

    _, log = swing
    src = bundled_config_path("arm3")
    raw = yaml.safe_load(src.read_text())
    raw["urdf"] = str((src.parent / raw["urdf"]).resolve())
    raw.pop("calibration", None)
    for a in raw["accelerometers"]:
        a["gyro"] = dict(SPEC)
    cfg = tmp_path / "arm3_gyro.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command", required=True))
    good, bad = tmp_path / "good.csv", tmp_path / "bad.csv"
    write_log(good, log)
    g = log.gyro.copy()
    g[:, 1, [0, 1]] = g[:, 1, [1, 0]]
    write_log(
        bad, type(log)(**{**{f: getattr(log, f) for f in log.__dataclass_fields__}, "gyro": g})
    )
    out = tmp_path / "cal" / "acc_link2.yaml"
    args = parser.parse_args(
        ["calibrate", str(cfg), str(good), "--sensor", "acc_link2", "--out", str(out)]
    )
    assert args.func(args) == 0
    text = capsys.readouterr().out
    assert "gyro bias" in text and "x the spec's" in text and "rad/s" in text
    data = read_result(out)
    np.testing.assert_allclose(data["gyro"]["bias"], BIAS[1], atol=0.01)
    assert data["gyro"]["fit_quality"]["passed"] is True
    out2 = tmp_path / "cal2" / "acc_link2.yaml"
    args = parser.parse_args(
        ["calibrate", str(cfg), str(bad), "--sensor", "acc_link2", "--out", str(out2)]
    )
    with pytest.raises(IdentificationError, match="failed the fit-quality guard"):
        args.func(args)
    assert "gyro of 'acc_link2' does not fit its accelerometer's mount" in capsys.readouterr().err
    assert read_result(out2)["gyro"]["fit_quality"]["passed"] is False
