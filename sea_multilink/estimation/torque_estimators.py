"""The registry of external-torque estimators: one table every consumer reads, and the
small protocol each estimator implements.

Each estimator of τ_ext that the online estimator computes is described once here: its key
(``de``), the :class:`~sea_multilink.estimation.estimator.Estimate` field and estimates
series it fills (``tau_de``), its column prefix in an estimates file (``tau_ext.de``), how
plots, the viewer and reports draw it, and ``make``, which builds the per-tick computation
(:class:`TorqueEstimator`: ``update(inputs, out)`` and ``reset()``) for a robot and the
estimator's settings. The estimator (``OnlineEstimator.step`` calls every entry's ``update``
on one :class:`TorqueInputs`), the estimates file, the metrics, the figures, the viewer and
``view --methods`` take their lists from :data:`TORQUE_ESTIMATORS`, so a new estimator is
one entry here (tests/test_registry_and_data.py adds one and runs it through them).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from sea_multilink.errors import InputError
from sea_multilink.estimation import observer_kernels
from sea_multilink.estimation.observers import (
    MomentumObserver,
    ReactionTorqueObserver,
    link_model_terms,
)
from sea_multilink.robot import SeaRobot

if TYPE_CHECKING:
    from sea_multilink.estimation.estimator import EstimatorSettings

__all__ = [
    "TORQUE_ESTIMATORS",
    "TorqueEstimator",
    "TorqueEstimatorInfo",
    "TorqueInputs",
    "torque_estimator",
    "torque_keys",
]

FloatArray = NDArray[np.float64]


class TorqueInputs:
    """What a τ_ext estimator may read at a tick, (n,) arrays in joint order that the online
    estimator overwrites in place before calling the estimators (never replaced: keep views).

    Attributes:
        q, dq, ddq: the filter's link angle [rad], velocity [rad/s], acceleration [rad/s²].
        theta: the motor angle [rad], its last good sample held.
        q_obs: the link encoder [rad] (the filter's q̂ where it gave no good sample).
        dq_obs: the differentiation filter's velocity of q_obs [rad/s].
        tau_sp: the spring torque K (θ - q_obs) [N·m] (Eq. 3).
    """

    def __init__(self, robot: SeaRobot):
        n = robot.n
        self.q, self.dq, self.ddq = np.zeros(n), np.zeros(n), np.zeros(n)
        self.theta, self.q_obs, self.dq_obs = np.zeros(n), np.zeros(n), np.zeros(n)
        self.tau_sp = np.zeros(n)
        self._model, self._data = robot.model, robot.new_data()
        self._terms: tuple[FloatArray, FloatArray, FloatArray] | None = None

    def new_tick(self) -> None:
        """Forget the last tick's model terms (the online estimator calls it each tick)."""
        self._terms = None

    def link_terms(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """M(q_obs), C(q_obs, dq_obs), g(q_obs) (:func:`~.observers.link_model_terms`),
        computed once per tick however many estimators ask (MOB and RTOB share them)."""
        if self._terms is None:
            self._terms = link_model_terms(self._model, self._data, self.q_obs, self.dq_obs)
        return self._terms


class TorqueEstimator(Protocol):
    """One τ_ext estimator's per-tick computation."""

    def update(self, inputs: TorqueInputs, out: FloatArray) -> None:
        """Write this tick's τ̂_ext [N·m] (n,) into ``out``."""

    def reset(self) -> None:
        """Forget the state (the next update starts as the first)."""


class DirectEstimator:
    """DE, Eq. 9: K (θ - q̂) - RNEA(q̂, q̇̂, q̈̂) - C_link q̇̂ on the filter's states (stateless)."""

    def __init__(self, robot: SeaRobot):
        self._robot, self._data = robot, robot.new_data()

    def update(self, inputs: TorqueInputs, out: FloatArray) -> None:
        robot = self._robot
        tau_id = pin.rnea(robot.model, self._data, inputs.q, inputs.dq, inputs.ddq)
        observer_kernels.direct_estimate_tick(
            robot.K, robot.C_link, inputs.theta, inputs.q, inputs.dq, tau_id, out
        )

    def reset(self) -> None:
        """Nothing to forget: DE keeps no state from one tick to the next."""


class ObserverEstimator:
    """MOB or RTOB (:mod:`.observers`) on the encoder and the differentiation filter's
    velocity, from the tick's shared model terms."""

    def __init__(self, observer: MomentumObserver | ReactionTorqueObserver):
        self.observer = observer

    def update(self, inputs: TorqueInputs, out: FloatArray) -> None:
        M, C, g = inputs.link_terms()
        out[:] = self.observer.step_model(M, C, g, inputs.dq_obs, inputs.tau_sp)

    def reset(self) -> None:
        self.observer.reset()


def _make_de(robot: SeaRobot, settings: EstimatorSettings) -> TorqueEstimator:
    return DirectEstimator(robot)


def _make_mob(robot: SeaRobot, settings: EstimatorSettings) -> TorqueEstimator:
    return ObserverEstimator(MomentumObserver(robot, settings.mob_gain))


def _make_rtob(robot: SeaRobot, settings: EstimatorSettings) -> TorqueEstimator:
    return ObserverEstimator(ReactionTorqueObserver(robot, settings.rtob_cutoff))


@dataclass(frozen=True)
class TorqueEstimatorInfo:
    """How one τ_ext estimator is named, stored and drawn.

    Attributes:
        key: short name on the command line and in metrics (``de``).
        field: the Estimate / EstimateSeries field [N·m] (``tau_de``).
        column: the estimates file's column prefix, ``<column>.<joint>`` (``tau_ext.de``).
        label: legend label.
        color: line and arrow colour, ``#rrggbb``.
        dashed: drawn dashed (RTOB: on one joint it equals MOB and would hide it).
        description: one line for docs and help.
        make: builds the per-tick computation for a robot and the estimator's settings.
        reads_filter: it reads the filter's q̂, q̇̂, q̈̂, so ``estimate --smooth`` runs it
            again on the smoothed ones (the observers read the encoders only).
    """

    key: str
    field: str
    column: str
    label: str
    color: str
    dashed: bool
    description: str
    make: Callable[[SeaRobot, EstimatorSettings], TorqueEstimator]
    reads_filter: bool

    @property
    def color_int(self) -> int:
        """The colour as 0xRRGGBB (meshcat's form)."""
        return int(self.color[1:], 16)


#: Every τ_ext estimator, in the order of the estimates file's columns.
TORQUE_ESTIMATORS: tuple[TorqueEstimatorInfo, ...] = (
    TorqueEstimatorInfo(
        "de", "tau_de", "tau_ext.de", "DE (EKF)", "#d62728", False,
        "direct estimate, Eq. 9, from the filter's q, q̇, q̈ and the spring torque",
        _make_de, True,
    ),
    TorqueEstimatorInfo(
        "mob", "tau_mob", "tau_ext.mob", "MOB", "#1f77b4", False,
        "generalised-momentum observer (Figure 4a) on the encoders",
        _make_mob, False,
    ),
    TorqueEstimatorInfo(
        "rtob", "tau_rtob", "tau_ext.rtob", "RTOB", "#2ca02c", True,
        "reaction torque observer (Figure 4b) on the encoders",
        _make_rtob, False,
    ),
)  # fmt: skip


def torque_keys() -> tuple[str, ...]:
    """The estimators' keys, in registry order."""
    return tuple(e.key for e in TORQUE_ESTIMATORS)


def torque_estimator(key: str) -> TorqueEstimatorInfo:
    """The entry of ``key``; InputError naming the allowed keys otherwise."""
    for e in TORQUE_ESTIMATORS:
        if e.key == key:
            return e
    raise InputError(f"unknown torque estimator {key!r}; allowed: {list(torque_keys())}")
