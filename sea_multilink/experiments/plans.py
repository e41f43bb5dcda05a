"""What an experiment runs, whatever runs it (the simulator or a rig through a driver):
its controller, start pose, whether the plates are in place, and its duration.

The controllers come from the same factories the simulator runs use
(:func:`~sea_multilink.experiments.scenarios.scenario_controller`,
:func:`~sea_multilink.experiments.force_step.force_step_controller`), so a rig run and a
simulated run of an experiment execute one implementation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from sea_multilink.control.force import ForceControlSettings
from sea_multilink.errors import InputError
from sea_multilink.estimation.estimator import OnlineEstimator
from sea_multilink.experiments.force_step import (
    force_step_controller,
    force_step_estimator,
    force_step_scenario,
)
from sea_multilink.experiments.loop_analysis import design_poles
from sea_multilink.experiments.scenarios import SCENARIOS, scenario_controller
from sea_multilink.measurement import Measurement
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]

#: Experiments a rig can run (``sea-multilink rig run --experiment``).
EXPERIMENTS = ("seven-stage", "force-step", "calibration", "excitation")

Controller = Callable[[Measurement], FloatArray]


class ControllerFactory(Protocol):
    """Makes a fresh controller (``Measurement -> τ_m`` [N·m]). A controller that reads an
    online estimator steps the one it is given (once per call), else builds its own; one
    that reads none ignores the argument."""

    def __call__(self, estimator: OnlineEstimator | None = None) -> Controller: ...


@dataclass(frozen=True)
class ExperimentPlan:
    """One experiment, ready to run.

    Attributes:
        name: one of :data:`EXPERIMENTS`.
        q0: start pose [rad] (n,): the rig must be there (at rest) when it starts.
        contacts: the plates are in place (False: remove them).
        duration: run time [s].
        make_controller: a fresh controller per run (:class:`ControllerFactory`).
        info: what the experiment planned (stage times, joint, ...), for the log's metadata.
        make_estimator: for a controller that reads an online estimator, the estimator it
            reads (None: the controller reads none). A runner that records estimates builds
            this one, gives it to ``make_controller`` and records it, so that one estimator
            runs per tick, not the controller's and the runner's.
        reference: the planned position reference q_d(t) [rad] over [0, duration] (the
            force step's: its standoff and press), what a collision check
            (:func:`sea_multilink.motion.collisions.check_plan`) reads.
    """

    name: str
    q0: FloatArray
    contacts: bool
    duration: float
    make_controller: ControllerFactory
    info: dict[str, object] = field(default_factory=dict)
    make_estimator: Callable[[], OnlineEstimator] | None = None
    reference: Callable[[float], FloatArray] | None = None


def plan(robot: SeaRobot, name: str, plant: SeaRobot | None = None, **kw: float) -> ExperimentPlan:
    """The plan of experiment ``name`` on ``robot`` (the controllers' model, calibrated;
    ``kw``: the scenario's keywords). ``plant``: the robot the force loop is designed
    against, when it is known to differ from ``robot`` (a simulated device runs the config's
    nominal values); None: ``robot`` itself, the best model of a real device."""
    if name == "force-step":
        sc = force_step_scenario(robot, **kw)  # type: ignore[arg-type]
        # the poles `control` and the main job design on the linearised sampled loop: a rig
        # must never run a force loop the design refuses (at the paper's poles, arm3's loop
        # was unstable and the iiwa's drove a joint into its limit)
        design = design_poles(robot, contact=int(kw.get("contact", 0)), plant=plant)
        against = (
            "against the simulated device (the config's nominal values)"
            if plant is not None
            else "against the controllers' model"
            + (" (calibrated)" if robot.calibration is not None and robot.calibration.files else "")
        )
        line = f"{against}: {design.describe(robot.joint_names)}"
        if design.poles is None:
            raise InputError(
                f"force-step on '{robot.config.name}': the pole design found {line}; a rig "
                "does not run a force loop the design refuses (`sea-multilink control "
                "CONFIG` prints the design; docs/control.md)"
            )
        settings = ForceControlSettings(poles=design.poles)

        def force_controller(estimator: OnlineEstimator | None = None) -> Controller:
            return force_step_controller(robot, sc, settings, estimator=estimator)

        return ExperimentPlan(
            name, sc.q_start.copy(), True, sc.duration, force_controller,
            {"joint": robot.joint_names[sc.joint], "preload": sc.preload, "step": sc.step,
             "t_switch": sc.t_switch, "t_step": sc.t_step, "t_release": sc.t_release,
             "poles": list(design.poles), "pole_design": line},
            lambda: force_step_estimator(robot, live=True),  # a rig's data: live rules on
            sc.q_ref(),
        )  # fmt: skip
    if name not in SCENARIOS:
        raise InputError(f"unknown experiment {name!r}; experiments are {list(EXPERIMENTS)}")
    scenario = SCENARIOS[name](robot, **kw)

    def position_controller(estimator: OnlineEstimator | None = None) -> Controller:
        return scenario_controller(robot, scenario)  # the motor PD reads no estimator

    return ExperimentPlan(
        name, scenario.q0.copy(), scenario.contacts, scenario.duration, position_controller,
        dict(scenario.info), reference=scenario.reference,
    )  # fmt: skip
