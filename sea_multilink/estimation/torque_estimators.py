"""The registry of external-torque estimators: one table every consumer reads.

Each estimator of τ_ext that the online estimator computes is described once here: its key
(``de``), the :class:`~sea_multilink.estimation.estimator.Estimate` field and estimates
series it fills (``tau_de``), its column prefix in an estimates file (``tau_ext.de``), and
how plots, the viewer and reports draw it. The estimator, the estimates file, the metrics,
the figures, the viewer and ``view --methods`` take their lists from :data:`TORQUE_ESTIMATORS`,
so a new estimator is one entry here plus its computation in ``OnlineEstimator.step``.
"""

from __future__ import annotations

from dataclasses import dataclass

from sea_multilink.errors import InputError

__all__ = ["TORQUE_ESTIMATORS", "TorqueEstimatorInfo", "torque_estimator", "torque_keys"]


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
    """

    key: str
    field: str
    column: str
    label: str
    color: str
    dashed: bool
    description: str

    @property
    def color_int(self) -> int:
        """The colour as 0xRRGGBB (meshcat's form)."""
        return int(self.color[1:], 16)


#: Every τ_ext estimator, in the order of the estimates file's columns.
TORQUE_ESTIMATORS: tuple[TorqueEstimatorInfo, ...] = (
    TorqueEstimatorInfo(
        "de", "tau_de", "tau_ext.de", "DE (EKF)", "#d62728", False,
        "direct estimate, Eq. 9, from the filter's q, q̇, q̈ and the spring torque",
    ),
    TorqueEstimatorInfo(
        "mob", "tau_mob", "tau_ext.mob", "MOB", "#1f77b4", False,
        "generalised-momentum observer (Figure 4a) on the encoders",
    ),
    TorqueEstimatorInfo(
        "rtob", "tau_rtob", "tau_ext.rtob", "RTOB", "#2ca02c", True,
        "reaction torque observer (Figure 4b) on the encoders",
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
