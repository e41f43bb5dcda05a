"""The accelerometer calibration's filter goes after the model, as it does on the readings.

Found on a user's iiwa14 (tests/data/arms/iiwa_sea.yaml: init's placeholders, joint 1's
spring at 910 N·m/rad, modes of 2-15 Hz): the whole-arm calibration of the exact config's
simulated run failed the fit-quality guard on links 3-7 (up to 7.4 x the spec). The model was
exact (1e-14 m/s² against Pinocchio) but evaluated on zero-phase *filtered* states, while the
readings were the filtered model: filter(h(x)) != h(filter(x)) for the nonlinear h (ω × (ω ×
p), R(q)ᵀ g) wherever x carries content near the 10 Hz cutoff, the springs' ringing. The
model is now evaluated on the unfiltered states and its terms (A, L) go through the readings'
filter (docs/identification.md, "The filter goes after the model")."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sea_multilink.estimation.offsets import OffsetPropagator
from sea_multilink.identification import accel_calibration as ac
from sea_multilink.identification.states import zero_phase_segments
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot
from sea_multilink.sensors.accel_model import SensorGeometry, affine_in_mount, mount_jacobian
from sea_multilink.sensors.lowpass import discrete_lowpass, filter_settled
from tests.pinocchio_reference import specific_force

ARMS = Path(__file__).parent / "data" / "arms"


@pytest.fixture(scope="module")
def ringing() -> tuple[SeaRobot, SeaLog, np.ndarray]:
    """The iiwa swinging every joint (0.3-0.4 Hz, up to 1.3 rad/s) with a 12 Hz ringing of
    3 mrad on top (an elastic mode near the filter's cutoff); ideal readings from Pinocchio
    (no noise, no quantisation) through each sensor's own low-pass; 4 s at 2 ms."""
    robot = SeaRobot.from_yaml(ARMS / "iiwa_sea.yaml", calibrated=False)
    Ts, n = robot.config.Ts, robot.n
    t = np.arange(2000) * Ts
    f = 0.3 + 0.1 * np.arange(n) / n
    w = 2 * np.pi * f
    ring = np.outer(t, np.full(n, 2 * np.pi * 12.0)) + np.arange(n)  # the 12 Hz mode
    slow = np.outer(t, w) + np.arange(n)
    wr = 2 * np.pi * 12.0
    q = 0.5 * np.sin(slow) + 0.003 * np.sin(ring)
    dq = 0.5 * w * np.cos(slow) + 0.003 * wr * np.cos(ring)
    ddq = -0.5 * w**2 * np.sin(slow) - 0.003 * wr**2 * np.sin(ring)
    acc = np.array([specific_force(robot, q[i], dq[i], ddq[i]) for i in range(len(t))])
    for k, a in enumerate(robot.config.accelerometers):
        acc[:, k] = filter_settled(acc[:, k], discrete_lowpass(a.bandwidth, a.filter_order, Ts))
    log = SeaLog(t, robot.joint_names, robot.sensor_names, q, q.copy(), np.zeros_like(q), acc)
    return robot, log, np.stack([q, dq, ddq], axis=2)


def _model_on_filtered_states(robot: SeaRobot, log: SeaLog, k: int) -> np.ndarray:
    """The former prediction: the model evaluated on the 10 Hz zero-phase states (the filtered
    angles and their central differences)."""
    geom = SensorGeometry.from_robot(robot)
    q = zero_phase_segments(log.q, log.t, log.Ts, 10.0)
    dq = np.gradient(q, log.Ts, axis=0)
    ddq = np.gradient(dq, log.Ts, axis=0)
    X = np.stack([q, dq, ddq], axis=2)
    prop = OffsetPropagator(robot, geom, "model")
    N, n = X.shape[:2]
    wP, dwP, aP = (np.empty((N, n, 3)) for _ in range(3))
    for i in range(N):
        prop.update_from_states(X[i], None)
        wP[i], dwP[i], aP[i] = prop.w_P, prop.dw_P, prop.a_P
    A, L = affine_in_mount(int(geom.joint[k]), geom.axis[k], X, wP, dwP, aP)
    lp = discrete_lowpass(robot.config.accelerometers[k].bandwidth, 1, log.Ts)
    h, _, _ = mount_jacobian(filter_settled(A, lp), filter_settled(L, lp), geom.p0[k], geom.R0[k])
    return h


@pytest.mark.parametrize("k", [3, 5])
def test_filter_after_the_model_matches_ideal_readings(ringing, k: int) -> None:
    """At the true mount, the filtered readings of an ideal sensor and the prediction agree to
    1 % of the spec's residual (0.2 % measured; with the model on filtered states, as before,
    19 and 43 x the spec apart on the worst axis, asserted below)."""
    robot, log, _ = ringing
    geom = SensorGeometry.from_robot(robot)
    rec = ac.SensorRecord(robot, log, k, 0.05, geom, 10.0)
    r = rec.predict(geom.p0[k], geom.R0[k], geom.bias[k]) - rec.y
    rms = np.sqrt(np.mean(r**2, axis=0))
    assert np.all(rms < 0.01 * rec.spec), (rms, rec.spec)
    # the former way, on the same samples: far above the spec
    ti = np.rint((rec.t - log.t[0]) / log.Ts).astype(int)
    old = _model_on_filtered_states(robot, log, k)[ti] - rec.y
    assert np.max(np.sqrt(np.mean(old**2, axis=0))) > 10.0 * rec.spec
