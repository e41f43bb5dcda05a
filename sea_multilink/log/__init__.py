"""The log format: the CSV every run produces and every tool reads (docs/log-format.md).

One row per control tick of period Ts, SI units, one column per signal::

    t                                    time [s], strictly increasing, spacing Ts
    q.<joint>                            link encoder [rad]
    theta.<joint>                        motor angle reflected to the link side [rad]
    tau_m.<joint>                        motor torque at the link side [N·m]
    acc.<sensor>.x / .y / .z             specific force in the sensor frame [m/s²]
    tau_ext_ref.<joint>                  reference sensor's external torque [N·m] (optional)
    tau_d.<joint>                        commanded torque on the environment [N·m] (optional;
                                         empty where the joint is not under force control)
    f_d.<contact>                        commanded normal force at a contact [N] (optional,
                                         last; empty where the contact is not force controlled)
    true.{q,dq,ddq,theta,tau_ext}.<joint>  ground truth of simulated runs (all or none)

An empty cell (NaN in memory) means that the sensor had no new sample in that tick (an encoder
too: a skipped frame, a tick whose measurement never arrived); ``t`` and ``true.*`` are never
empty, and a spacing of k whole ticks is read as k - 1 rows without a measurement
(:mod:`~sea_multilink.log.gaps` counts them). τ_ext is the torque the link
exerts on its environment (the paper's Eq. 1). Floats are written as Python's ``repr``, the
shortest text that reads back as the same float64.

:func:`write_log` is atomic (:mod:`sea_multilink.io_utils`) and can write a metadata sidecar
``<stem>.meta.json``; :func:`read_log` is vectorised (pandas' C parser, no Python loop over
rows) and checks the file against a :class:`~sea_multilink.robot.SeaRobot` when given one.
Reading and writing need no Pinocchio: the package never imports :mod:`sea_multilink.robot`.

Modules: :mod:`~sea_multilink.log.model` (SeaLog, TrueState), :mod:`~sea_multilink.log.schema`
(column names), :mod:`~sea_multilink.log.csv_reader`, :mod:`~sea_multilink.log.csv_writer`,
:mod:`~sea_multilink.log.meta` (the side file), :mod:`~sea_multilink.log.gaps` (empty
encoder cells and lost ticks, counted).
Problems in a file raise :class:`~sea_multilink.errors.LogFormatError` with the line number
(the header is line 1) and the column; a malformed in-memory :class:`SeaLog` raises
:class:`~sea_multilink.errors.InputError`.
"""

from sea_multilink.log.csv_reader import DEFAULT_TS_TOLERANCE, read_log
from sea_multilink.log.csv_writer import write_log
from sea_multilink.log.gaps import DEFAULT_MAX_GAP_S, GapReport, Stretch, gap_report
from sea_multilink.log.meta import META_SUFFIX, meta_path, read_meta, write_meta
from sea_multilink.log.model import SeaLog, TrueState
from sea_multilink.log.schema import AXES, TRUTH_GROUPS, columns_for

__all__ = [
    "AXES",
    "DEFAULT_MAX_GAP_S",
    "DEFAULT_TS_TOLERANCE",
    "META_SUFFIX",
    "TRUTH_GROUPS",
    "GapReport",
    "SeaLog",
    "Stretch",
    "TrueState",
    "columns_for",
    "gap_report",
    "meta_path",
    "read_log",
    "read_meta",
    "write_log",
    "write_meta",
]
