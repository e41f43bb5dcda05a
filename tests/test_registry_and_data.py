"""Two structural claims of docs/architecture.md, checked on behaviour.

- One registry of τ_ext estimators (estimation/torque_estimators.py) feeds the estimator, the
  estimates file, the metrics, the figures and the viewer: every entry appears in each.
- Each consumer that runs Pinocchio in a loop owns its Data: scribbling on ``robot.data``
  between the ticks of a closed loop (simulator, estimator and controller on ONE SeaRobot)
  changes nothing.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sea_multilink.errors import InputError
from sea_multilink.estimation.estimates_file import (
    estimate_columns,
    read_estimates,
    write_estimates,
)
from sea_multilink.estimation.estimator import (
    OnlineEstimator,
    estimate_log,
    measurements_of,
)
from sea_multilink.estimation.metrics import evaluate
from sea_multilink.estimation.torque_estimators import (
    TORQUE_ESTIMATORS,
    TorqueEstimatorInfo,
    TorqueInputs,
    torque_estimator,
    torque_keys,
)
from sea_multilink.experiments.force_step import build_force_step
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.robot import SeaRobot
from sea_multilink.sim.simulator import Simulator
from sea_multilink.viz import meshcat_viewer, plots


@pytest.fixture(scope="module")
def rig_run():
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    log = run_scenario(robot, excitation(robot, duration=0.5), seed=3).log
    return robot, log, estimate_log(robot, log)


def test_every_registered_estimator_reaches_every_consumer(rig_run, tmp_path):
    robot, log, est = rig_run
    fields = set(OnlineEstimator(robot).out.torque)
    cols = estimate_columns(robot.joint_names)
    back = read_estimates(write_estimates(tmp_path / "est.csv", est), robot.joint_names)
    methods = {r.method for r in evaluate(est, log)}
    for e in TORQUE_ESTIMATORS:
        assert e.field in fields, e
        assert f"{e.column}.{robot.joint_names[0]}" in cols, e
        np.testing.assert_array_equal(back[e.field], est[e.field])
        assert e.key in methods, e
        assert meshcat_viewer.METHODS[e.key] == e.field
        assert meshcat_viewer.COLORS[e.key] == e.color_int
    fig = plots.plot_external_torque(log, est)
    labels = {line.get_label() for ax in fig.axes for line in ax.get_lines()}
    assert all(any(e.label in lab for lab in labels) for e in TORQUE_ESTIMATORS), labels
    assert set(torque_keys()) == set(meshcat_viewer.METHODS)


class _StaticEstimator:
    """A τ_ext estimator written against the protocol only: the static balance
    K (θ - q_enc) - g(q_enc), exact at rest; counts its resets."""

    def __init__(self, robot: SeaRobot):
        self.robot, self.data, self.resets = robot, robot.new_data(), 0

    def update(self, inputs: TorqueInputs, out: np.ndarray) -> None:
        g = pin.computeGeneralizedGravity(self.robot.model, self.data, inputs.q_obs)
        out[:] = inputs.tau_sp - g

    def reset(self) -> None:
        self.resets += 1


def test_a_new_estimator_is_one_registry_entry():
    """An entry with its own ``make`` runs in the online estimator beside the three, fills
    its field every tick with what its formula gives on the inputs the estimator used, is
    reset on a restart, and leaves DE, MOB and RTOB bit-identical."""
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    log = run_scenario(robot, excitation(robot, duration=0.4), seed=4).log
    extra = TorqueEstimatorInfo(
        "static", "tau_static", "tau_ext.static", "static", "#000000", False,
        "K (θ - q) - g(q)", lambda r, s: _StaticEstimator(r), False,
    )  # fmt: skip
    plain = OnlineEstimator(robot)
    both = OnlineEstimator(robot, estimators=(*TORQUE_ESTIMATORS, extra))
    assert set(both.out.torque) == {e.field for e in TORQUE_ESTIMATORS} | {"tau_static"}
    data = robot.model.createData()
    at = measurements_of(log)
    for k in range(log.n_ticks):
        a = plain.step(at(k))
        b = both.step(at(k))
        for e in TORQUE_ESTIMATORS:
            np.testing.assert_array_equal(getattr(a, e.field), getattr(b, e.field))
        g = pin.computeGeneralizedGravity(robot.model, data, both.observer_q)
        expected = robot.K * (both.theta_held - both.observer_q) - g
        np.testing.assert_allclose(b.tau_static, expected, rtol=0, atol=1e-12)
    both.reset()
    assert both.estimators["static"].resets == 1
    with pytest.raises(AttributeError, match="tau_nothing"):
        b.tau_nothing  # noqa: B018


def test_an_unknown_estimator_names_the_allowed_ones():
    with pytest.raises(InputError, match=r"unknown torque estimator 'ekf'; allowed: \['de'"):
        torque_estimator("ekf")


def test_a_closed_loop_does_not_depend_on_robot_data():
    """Simulator, estimator and force controller built on one SeaRobot; a wrapper runs
    Pinocchio passes on ``robot.data`` at random states before every controller call. If any
    of them kept a result in ``robot.data`` from one call to the next, the log would differ."""
    robot = SeaRobot.from_yaml("arm3", calibrated=False)
    rng = np.random.default_rng(0)

    def run(scribble: bool):
        sc, controller, _ = build_force_step(robot, plant=robot)
        sim = Simulator(robot, seed=1)
        sim.reset(q0=sc.q_start)

        def ctrl(meas):
            if scribble:
                q = rng.normal(size=robot.n)
                robot.mass_matrix(q)
                robot.inverse_dynamics(q, q, q)
                robot.frame_placement(q, robot.sensor_frame_ids[0])
                robot.contact_jacobian(q, 0)
            return controller(meas)

        return sim.run(ctrl, 0.3).log

    clean, scribbled = run(False), run(True)
    for name in ("q", "theta", "tau_m", "acc"):
        np.testing.assert_array_equal(getattr(scribbled, name), getattr(clean, name), name)
