"""The force step within the joints' URDF velocity limits, and joints that leave their URDF
limits in the simulation (docs/control.md, "A step faster than the joints are rated").

The ASR two-DOF arm as `init` configures it (example-robot-data's TwoDofs.urdf, 1 rad/s on both
joints, the placeholder K = 50 N·m/rad on the held J2): at the paper's poles the linearised
loop is stable (-13.2 rad/s) but its step drives J2's link at 3.4 rad/s; beyond twice the limit
the estimator's input gate drops the encoder samples as impossible and the simulated loop runs
away (J1 spun by more than 100 rad, far past its ±3.14 rad limits).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from sea_multilink.control.force import ForceControlSettings
from sea_multilink.experiments.force_step import run_force_step, simulated_stable
from sea_multilink.experiments.loop_analysis import (
    design_poles,
    linearise_force_step,
    speed_limits,
    speed_ratio,
)
from sea_multilink.inputs.gating import RULES, SPEED_FACTOR
from sea_multilink.robot import SeaRobot
from sea_multilink.sim import describe_excursions, limit_excursions

ASR = "example-robot-data:asr_twodof_description/urdf/TwoDofs.urdf"


@pytest.fixture(scope="module")
def init_asr(tmp_path_factory: pytest.TempPathFactory) -> str:
    """The ASR two-DOF as `init` configures it: the config's path."""
    from sea_multilink.scaffold import init_robot

    return str(init_robot("asr", ASR, tmp_path_factory.mktemp("asr")).config)


def test_the_design_keeps_the_step_within_the_urdf_speeds_and_the_step_holds(init_asr):
    robot = SeaRobot.from_yaml(init_asr)
    limits = speed_limits(robot)
    assert limits == pytest.approx([1.0, 1.0])  # the URDF's velocity limits
    design = design_poles(robot)
    # the old design took the paper's poles, stable and without overshoot when linearised
    first = design.tried[0]
    assert first[0] == 1.0 and first[1] < -10.0 and first[3] < 0.5
    speeds = {p: r for p, r, _, _ in design.speeds}
    assert speeds[1.0] > SPEED_FACTOR  # beyond the input gate's bound
    assert design.poles is not None and design.poles[0] < 1.0
    assert speeds[design.poles[0]] <= 1.0
    assert "URDF velocity limit" in design.describe(robot.joint_names)
    # the designed step holds in the simulation, no encoder sample gated
    run = run_force_step(robot, settings=ForceControlSettings(poles=design.poles), seed=0)
    assert simulated_stable(run)
    assert run.metrics.overshoot <= 2.0 and run.metrics.steady_state_error <= 1.0
    assert run.controller.estimator.gate.counts.sum() == 0
    assert run.result.meta["joint_limits_left"] == []
    # the linearised peak speeds are those of the simulated step (within 25 %: friction and
    # the large-angle geometry are out of the linearisation)
    lin = linearise_force_step(robot, settings=ForceControlSettings(poles=design.poles))
    dq, _ = lin.peak_speeds(run.scenario.step)
    t, truth = run.result.log.t, run.result.log.truth
    assert truth is not None
    after = (t >= run.scenario.t_step) & (t < run.scenario.t_step + 1.0)
    simulated = np.abs(truth.dq[after]).max(axis=0)
    assert simulated == pytest.approx(dq, rel=0.25)


def test_at_the_paper_poles_the_gate_drops_the_encoders_and_the_joint_leaves_its_limits(
    init_asr, tmp_path
):
    from sea_multilink.cli import main

    out = tmp_path / "step.csv"
    args = ["control", init_asr, "--poles", "1", "1", "1", "1", "--out", str(out)]
    assert main(args) == 1
    meta = json.loads(out.with_suffix(".meta.json").read_text())
    left = {e["joint"]: e for e in meta["joint_limits_left"]}
    assert "J1" in left and left["J1"]["beyond"] > 10.0  # turns beyond ±3.14 rad
    assert left["J1"]["first_t"] > 1.5  # after the step
    assert meta["failed"] is True
    # the mechanism: the same run's input gate took real encoder samples for impossible
    robot = SeaRobot.from_yaml(init_asr)
    run = run_force_step(robot, settings=ForceControlSettings(poles=(1.0,) * 4), seed=0)
    gate = run.controller.estimator.gate
    assert gate.by_rule[:, RULES.index("a step beyond the joint's speed limit")].sum() > 0
    assert not simulated_stable(run)


def test_no_rung_within_the_speed_limit_is_refused_with_the_largest_step_that_keeps_it(init_asr):
    robot = SeaRobot.from_yaml(init_asr)
    plant = SeaRobot.from_yaml(init_asr)
    plant.model.velocityLimit[:] = 0.2  # rad/s: slower than any rung's step asks
    design = design_poles(robot, plant=plant)
    assert design.poles is None
    assert design.environment is not None
    assert "URDF velocity limit 0.2 rad/s" in design.environment
    # the speeds are proportional to the step: the step it names keeps the slowest rung
    # within the limit
    p, ratio, _, _ = design.speeds[-1]
    assert f"a step of at most {5.0 / ratio:.3g} N·m" in design.environment
    lin = linearise_force_step(robot, settings=ForceControlSettings(poles=(p,) * 4), plant=plant)
    assert speed_ratio(lin, speed_limits(plant), 5.0 / ratio)[0] == pytest.approx(1.0)


def test_limit_excursions_say_which_joint_left_when_and_how_far():
    robot = SeaRobot.from_yaml("arm3")
    t = np.arange(100) * 0.01
    q = np.zeros((100, robot.n))
    hi = float(robot.q_upper[1])
    q[40:60, 1] = hi + np.linspace(0.0, 0.5, 20)  # out from tick 41 on, 0.5 rad at tick 59
    left = limit_excursions(robot, t, q)
    assert [e["joint"] for e in left] == [robot.joint_names[1]]
    e = left[0]
    assert e["first_t"] == pytest.approx(0.41)
    assert e["beyond"] == pytest.approx(0.5) and e["worst_t"] == pytest.approx(0.59)
    assert e["outside_s"] == pytest.approx(0.19)
    assert "left its URDF limits" in describe_excursions(left)
    assert limit_excursions(robot, t, np.zeros((100, robot.n))) == []
