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

import numpy as np
from numpy.typing import NDArray

from sea_multilink.errors import InputError
from sea_multilink.experiments.force_step import force_step_controller, force_step_scenario
from sea_multilink.experiments.scenarios import SCENARIOS, scenario_controller
from sea_multilink.measurement import Measurement
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]

#: Experiments a rig can run (``sea-multilink rig run --experiment``).
EXPERIMENTS = ("seven-stage", "force-step", "calibration", "excitation")


@dataclass(frozen=True)
class ExperimentPlan:
    """One experiment, ready to run.

    Attributes:
        name: one of :data:`EXPERIMENTS`.
        q0: start pose [rad] (n,): the rig must be there (at rest) when it starts.
        contacts: the plates are in place (False: remove them).
        duration: run time [s].
        make_controller: a fresh controller (``Measurement -> τ_m`` [N·m]) per run.
        info: what the experiment planned (stage times, joint, ...), for the log's metadata.
    """

    name: str
    q0: FloatArray
    contacts: bool
    duration: float
    make_controller: Callable[[], Callable[[Measurement], FloatArray]]
    info: dict[str, object] = field(default_factory=dict)


def plan(robot: SeaRobot, name: str, **kw: float) -> ExperimentPlan:
    """The plan of experiment ``name`` on ``robot`` (``kw``: the scenario's keywords)."""
    if name == "force-step":
        sc = force_step_scenario(robot, **kw)  # type: ignore[arg-type]
        return ExperimentPlan(
            name, sc.q_start.copy(), True, sc.duration, lambda: force_step_controller(robot, sc),
            {"joint": robot.joint_names[sc.joint], "preload": sc.preload, "step": sc.step,
             "t_switch": sc.t_switch, "t_step": sc.t_step, "t_release": sc.t_release},
        )  # fmt: skip
    if name not in SCENARIOS:
        raise InputError(f"unknown experiment {name!r}; experiments are {list(EXPERIMENTS)}")
    scenario = SCENARIOS[name](robot, **kw)
    return ExperimentPlan(
        name, scenario.q0.copy(), scenario.contacts, scenario.duration,
        lambda: scenario_controller(robot, scenario), dict(scenario.info),
    )  # fmt: skip
