"""Session-wide fixtures: the expensive simulations and estimations, run once per test session.

Several test files need the same seven-stage run of the paper's rig or of arm3 (a simulation of
11 s at 2 ms with its sensors, 5-10 s of CPU each) and the rig's estimates over it. Each is
computed once here and shared. What is shared cannot be changed by a test: every array is made
read-only (numpy raises ``ValueError: assignment destination is read-only`` on a write), dicts
refuse changes and lists become tuples, so one test cannot contaminate another. A test that
needs to change a series takes a copy (``log.acc.copy()``, ``dataclasses.replace``).

The robots themselves are not shared: each test module builds its own (cheap), so a test that
changes a robot's model touches only its module.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from sea_multilink import SeaRobot
from sea_multilink.estimation.estimator import EstimateSeries, estimate_log
from sea_multilink.experiments.identification_runs import rig_truth
from sea_multilink.experiments.scenarios import run_scenario, seven_stage
from sea_multilink.sim.simulator import SimulationResult


class ReadOnlyDict(dict[str, Any]):
    """A dict that refuses every change (still a dict: JSON writes it, ``dict(d)`` copies it)."""

    def _refuse(self, *args: object, **kwargs: object) -> None:
        raise TypeError("a shared fixture's dict is read-only: copy it (dict(d)) to change it")

    __setitem__ = __delitem__ = update = pop = popitem = clear = setdefault = _refuse  # type: ignore[assignment]
    __ior__ = _refuse  # type: ignore[assignment]


def read_only(value: Any) -> Any:
    """``value`` with its arrays read-only, its lists as tuples and its dicts read-only
    (:class:`ReadOnlyDict`), through dataclasses (frozen or not) and nested containers."""
    if isinstance(value, np.ndarray):
        value.setflags(write=False)
        return value
    if isinstance(value, list | tuple):
        return tuple(read_only(v) for v in value)
    if isinstance(value, dict):
        return ReadOnlyDict({k: read_only(v) for k, v in value.items()})
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            v = getattr(value, f.name)
            frozen = read_only(v)
            if frozen is not v:
                object.__setattr__(value, f.name, frozen)
        return value
    return value


def _seven_stage(name: str) -> SimulationResult:
    """The seven-stage run of config ``name`` with the config's noise seed (as the CLI and
    every test that built it did: ``run_scenario(robot, seven_stage(robot))``)."""
    robot = SeaRobot.from_yaml(name, calibrated=False)
    return read_only(run_scenario(robot, seven_stage(robot)))  # type: ignore[no-any-return]


@pytest.fixture(scope="session")
def rig_seven_stage() -> SimulationResult:
    """The paper rig's seven-stage run (11 s), read-only."""
    return _seven_stage("paper_rig")


@pytest.fixture(scope="session")
def arm3_seven_stage() -> SimulationResult:
    """arm3's seven-stage run, read-only."""
    return _seven_stage("arm3")


@pytest.fixture(scope="session")
def rig_seven_stage_estimates(rig_seven_stage: SimulationResult) -> EstimateSeries:
    """The online estimator (config defaults) over the rig's seven-stage run, read-only."""
    robot = SeaRobot.from_yaml("paper_rig", calibrated=False)
    return read_only(estimate_log(robot, rig_seven_stage.log))  # type: ignore[no-any-return]


def rig_table4() -> dict[str, float]:
    """The paper's Table 4 (and K, section 5) as the bundled paper_rig config and URDF hold
    them, their one home (tests/test_robot.py checks that home against the paper's numbers)."""
    return rig_truth(SeaRobot.from_yaml("paper_rig", calibrated=False))


@pytest.fixture(scope="session")
def table4() -> dict[str, float]:
    """:func:`rig_table4`, read-only."""
    return ReadOnlyDict(rig_table4())
