"""The paper's figures from a run (matplotlib, PNG and PDF).

- :func:`plot_link_state`: Figure 15, link angle, velocity and acceleration by the EKF,
  differentiation + filtering and offline smoothing, against the truth, stages shaded.
- :func:`plot_external_torque`: Figures 16-17, τ_ext by DE, MOB and RTOB against the
  reference sensor and the truth, stages shaded, with zooms on stage 3 (press) and stage 6
  (free vibration).

Every function returns the matplotlib Figure (its axes and lines carry labels, so tests and
users can inspect them); :func:`save_figure` writes it as PNG and PDF atomically.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no display needed, and no GUI backend in CI

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from sea_multilink.errors import InputError
from sea_multilink.estimation.estimator import EstimateSeries
from sea_multilink.estimation.torque_estimators import (
    TORQUE_ESTIMATORS,
    torque_estimator,
    torque_keys,
)
from sea_multilink.io_utils import atomic_path
from sea_multilink.log import SeaLog

Stages = Sequence[Sequence[float]]

_STAGE_COLOURS = ("#f2f2f2", "#e3ecf7")
#: label, colour, line style of each τ_ext estimator (the registry, torque_estimators.py)
_METHOD_STYLE = {e.key: (e.label, e.color, "--" if e.dashed else "-") for e in TORQUE_ESTIMATORS}


_LABEL_GAP = 0.035  # [fraction of the axes' width] closest two stage numbers in one row
_LABEL_ROW = 0.045  # [fraction of the axes' height] between rows of stage numbers


def _shade_stages(ax: Axes, stages: Stages | None) -> None:
    """Alternate grey bands for the stages."""
    for i, (t0, t1) in enumerate(stages or ()):
        ax.axvspan(t0, t1, color=_STAGE_COLOURS[i % 2], zorder=0, lw=0)


def _label_stages(ax: Axes, stages: Stages | None) -> int:
    """Number the stages above the axes (call after the x limits are final): a number too
    close to the previous one in its row (a short stage) goes to the next row up, so no two
    collide. Returns the number of rows used (the title goes above them)."""
    if not stages:
        return 0
    lo, hi = ax.get_xlim()
    last: list[float] = []  # per row, the x (axes fraction) of its last number
    for i, (t0, t1) in enumerate(stages):
        x = (0.5 * (t0 + t1) - lo) / (hi - lo)
        row = next((r for r, x_last in enumerate(last) if x - x_last >= _LABEL_GAP), len(last))
        if row == len(last):
            last.append(x)
        last[row] = x
        ax.text(x, 1.0 + 0.01 + row * _LABEL_ROW, str(i + 1), transform=ax.transAxes,
                ha="center", va="bottom", fontsize=8)  # fmt: skip
    ax.text(0.0, 1.01, "stage", transform=ax.transAxes, ha="right", va="bottom", fontsize=8,
            color="0.4")  # fmt: skip
    return len(last)


_NEAR = 0.01  # two curves closer than this fraction of their range look like one


def _difference(a: np.ndarray, b: np.ndarray) -> float | None:
    """max |a - b| [same unit] over the samples where both are finite, as a fraction of a's
    range; None if their NaN patterns differ or a has no finite sample."""
    ok_a, ok_b = np.isfinite(a), np.isfinite(b)
    if not ok_a.any() or not np.array_equal(ok_a, ok_b):
        return None
    scale = max(float(np.ptp(a[ok_a])), 1e-12)
    return float(np.max(np.abs(a[ok_a] - b[ok_b]))) / scale


def _joint(log: SeaLog, joint: str | None) -> int:
    if joint is None:
        return 0
    if joint not in log.joint_names:
        raise InputError(
            f"joint '{joint}' is not in the log; its joints are {list(log.joint_names)}"
        )
    return log.joint_names.index(joint)


def plot_link_state(
    log: SeaLog, est: EstimateSeries, stages: Stages | None = None, joint: str | None = None
) -> Figure:
    """Figure 15: q, q̇, q̈ of one joint (default: the first) by each method, with the truth;
    the whole run on the left and, when the stages are known, stage 3 (press) zoomed on the
    right, where the methods' delays show."""
    j = _joint(log, joint)
    zoom = bool(stages) and len(stages or ()) >= 3
    fig, axes = plt.subplots(
        3, 2 if zoom else 1, sharex="col", figsize=(12 if zoom else 9, 7.5), layout="constrained",
        squeeze=False, width_ratios=[2, 1] if zoom else None,
    )  # fmt: skip
    t = log.t
    truth = log.truth
    rows = (
        ("q", "link angle q [rad]", [("EKF", est["q"]), ("encoder", log.q)]),
        (
            "dq",
            "link velocity q̇ [rad/s]",
            [("EKF", est["dq"]), ("differentiation + filtering", est["dq_diff"]),
             ("offline smooth", est["dq_smooth"])],
        ),
        (
            "ddq",
            "link acceleration q̈ [rad/s²]",
            [("EKF", est["ddq"]), ("differentiation + filtering", est["ddq_diff"]),
             ("offline smooth", est["ddq_smooth"])],
        ),
    )  # fmt: skip
    for r, (name, ylabel, series) in enumerate(rows):
        for c in range(axes.shape[1]):
            ax = axes[r, c]
            _shade_stages(ax, stages)
            if truth is not None:
                ax.plot(t, getattr(truth, name)[:, j], color="k", lw=1.0, label="truth")
            for i, (label, values) in enumerate(series):
                ax.plot(t, values[:, j], lw=0.9, color=f"C{i}", label=label)
            ax.grid(alpha=0.3)
            if c == 0:
                ax.set_ylabel(ylabel)
                ax.legend(loc="upper right", fontsize=8)
            else:
                assert stages is not None
                t0, t1 = stages[2]
                ax.set_xlim(t0 - 0.05, t1)
                inside = (t >= t0 - 0.05) & (t <= t1)
                vals = np.concatenate([v[inside, j] for _, v in series])
                vals = vals[np.isfinite(vals)]
                if vals.size:
                    pad = 0.1 * max(np.ptp(vals), 1e-6)
                    ax.set_ylim(vals.min() - pad, vals.max() + pad)
    axes[-1, 0].set_xlabel("time t [s]")
    _label_stages(axes[0, 0], stages)
    if zoom:
        axes[0, 1].set_title("stage 3: press", fontsize=10)
        axes[-1, 1].set_xlabel("time t [s]")
    fig.suptitle(f"Link state, joint '{log.joint_names[j]}' (Figure 15)")
    return fig


def plot_external_torque(
    log: SeaLog,
    est: EstimateSeries,
    stages: Stages | None = None,
    joint: str | None = None,
    methods: Sequence[str] = torque_keys(),
) -> Figure:
    """Figures 16-17: τ_ext by each method against the reference sensor and the truth; the
    whole run on top, stage 3 (press) and stage 6 (free vibration) zoomed below."""
    j = _joint(log, joint)
    unknown = [m for m in methods if m not in _METHOD_STYLE]
    if unknown:
        raise InputError(f"unknown methods {unknown}; choose among {list(_METHOD_STYLE)}")
    fig = plt.figure(figsize=(10, 7), layout="constrained")
    grid = fig.add_gridspec(2, 2)
    ax_all = fig.add_subplot(grid[0, :])
    zooms = [fig.add_subplot(grid[1, 0]), fig.add_subplot(grid[1, 1])]
    t = log.t
    windows: list[tuple[Sequence[float] | None, Axes]] = [(None, ax_all)]
    if stages and len(stages) >= 6:
        windows += [(stages[2], zooms[0]), (stages[5], zooms[1])]
    shown = _distinct_methods(est, methods, j)
    for window, ax in windows:
        _shade_stages(ax, stages)
        if log.truth is not None:
            ax.plot(t, log.truth.tau_ext[:, j], color="k", lw=1.2, label="truth")
        if log.tau_ext_ref is not None and np.isfinite(log.tau_ext_ref[:, j]).any():
            ok = np.isfinite(log.tau_ext_ref[:, j])
            ax.plot(t[ok], log.tau_ext_ref[ok, j], ".", ms=2.5, color="0.45",
                    label="force sensor")  # fmt: skip
        for m, label in shown:
            _, colour, style = _METHOD_STYLE[m]
            ax.plot(t, est[torque_estimator(m).field][:, j], style, lw=0.9, color=colour,
                    label=label)  # fmt: skip
        ax.set_ylabel("external torque τ_ext [N·m]")
        ax.set_xlabel("time t [s]")
        ax.grid(alpha=0.3)
        if window is not None:
            t0, t1 = window
            margin = 0.05 * (t1 - t0)
            ax.set_xlim(t0 - margin, t1 + margin)
            inside = (t >= t0) & (t <= t1)
            values = [est[torque_estimator(m).field][inside, j] for m in methods]
            if log.truth is not None:
                values.append(log.truth.tau_ext[inside, j])
            lo, hi = (
                float(np.nanmin(np.concatenate(values))),
                float(np.nanmax(np.concatenate(values))),
            )
            pad = 0.1 * max(hi - lo, 1e-3)
            ax.set_ylim(lo - pad, hi + pad)
    ax_all.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0)
    rows = _label_stages(ax_all, stages)
    if len(windows) == 3:
        zooms[0].set_title("stage 3: press (Figure 17a)", fontsize=10)
        zooms[1].set_title("stage 6: free vibration, no contact (Figure 17b)", fontsize=10)
    else:
        for ax in zooms:
            ax.set_visible(False)
    ax_all.set_title(
        f"External torque, joint '{log.joint_names[j]}' (Figure 16)",
        pad=4 + 12 * rows,  # [pt] above the rows of stage numbers
    )
    return fig


def _distinct_methods(est: EstimateSeries, methods: Sequence[str], j: int) -> list[tuple[str, str]]:
    """(method, legend label) of the curves to draw at joint j. A method whose τ_ext series
    equals an earlier one's (to 1e-9 of its range) is not drawn again and the earlier one's
    label says so, "MOB = RTOB (equal gains)": the two observers are one filter when their
    gains are equal and they use the same velocity (a known result); one within 1 % of the
    range (on a multi-joint arm the two differ by their Coriolis terms) is not drawn either,
    the label giving the largest difference, "MOB ≈ RTOB (max |Δ| 0.0066 N·m)"."""
    shown: list[tuple[str, str]] = []
    for m in methods:
        tau = est[torque_estimator(m).field][:, j]
        for k, (o, label) in enumerate(shown):
            tau_o = est[torque_estimator(o).field][:, j]
            rel = _difference(tau_o, tau)
            if rel is None or rel > _NEAR:
                continue
            name = _METHOD_STYLE[m][0]
            if rel <= 1e-9:
                why = " (equal gains)" if {o, m} == {"mob", "rtob"} else " (identical)"
                shown[k] = (o, f"{label} = {name}{why}")
            else:
                delta = float(np.nanmax(np.abs(tau_o - tau)))
                shown[k] = (o, f"{label} ≈ {name} (max |Δ| {delta:.2g} N·m)")
            break
        else:
            shown.append((m, _METHOD_STYLE[m][0]))
    return shown


def save_figure(fig: Figure, stem: str | Path) -> list[Path]:
    """Write ``fig`` as ``stem.png`` (150 dpi) and ``stem.pdf``, each atomically; close it."""
    paths = []
    for suffix in (".png", ".pdf"):
        target = Path(stem).with_suffix(suffix)
        with atomic_path(target) as tmp:
            fig.savefig(tmp, dpi=150, format=suffix[1:])
        paths.append(target)
    plt.close(fig)
    return paths


def plot_torque_validation(
    t: np.ndarray,
    measured: np.ndarray,
    predicted: np.ndarray,
    joint_names: Sequence[str],
    side: str = "link",
) -> Figure:
    """Figure 14: identified model's torque against the measured one on a validation run,
    one row per joint, with the error below each (``side``: "link" or "motor")."""
    measured, predicted = np.atleast_2d(measured.T).T, np.atleast_2d(predicted.T).T
    if measured.shape != predicted.shape or measured.shape[0] != len(t):
        raise InputError(
            f"measured {measured.shape} and predicted {predicted.shape} must both be "
            f"({len(t)}, n_joints)"
        )
    n = measured.shape[1]
    fig, axes = plt.subplots(
        2 * n, 1, sharex=True, figsize=(9, 2.6 * n + 1), layout="constrained", squeeze=False,
        height_ratios=[3, 1] * n,
    )  # fmt: skip
    for j, name in enumerate(joint_names):
        ax, ax_err = axes[2 * j, 0], axes[2 * j + 1, 0]
        ax.plot(t, measured[:, j], color="k", lw=1.0, label="measured")
        ax.plot(t, predicted[:, j], color="C3", lw=0.9, label="model")
        ax.set_ylabel(f"{name} τ [N·m]")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
        err = predicted[:, j] - measured[:, j]
        rms = float(np.sqrt(np.mean(err**2)))
        ax_err.plot(t, err, color="C3", lw=0.7, label=f"error (RMS {rms:.3g} N·m)")
        ax_err.set_ylabel("error [N·m]")
        ax_err.legend(loc="upper right", fontsize=8)
        ax_err.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time t [s]")
    fig.suptitle(f"Identified {side}-side dynamics on a validation trajectory (Figure 14)")
    return fig


def plot_force_steps(
    t: np.ndarray, runs: dict[str, np.ndarray], reference: np.ndarray, joint_name: str
) -> Figure:
    """Figure 18: the output torque of each controller (``runs``: name -> (N,) [N·m]) against
    the force reference (N,) [N·m]."""
    fig, ax = plt.subplots(figsize=(9, 4.5), layout="constrained")
    ax.plot(t, reference, "k--", lw=1.0, label="reference")
    for i, (name, tau) in enumerate(runs.items()):
        ax.plot(t, tau, lw=1.0, color=f"C{i}", label=name)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(f"{joint_name}: output torque τ_ext [N·m]")
    ax.legend(loc="center right", fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title("Force control steps (Figure 18)")
    return fig


def plot_calibration_residuals(
    t: np.ndarray, residuals: np.ndarray, sensor: str, used: np.ndarray | None = None
) -> Figure:
    """Accelerometer calibration residuals (measured - model) per axis [m/s²] over time,
    with their histogram; ``used`` marks the samples the fit used (others greyed)."""
    residuals = np.asarray(residuals, float)
    if residuals.shape != (len(t), 3):
        raise InputError(f"residuals must have shape ({len(t)}, 3), got {residuals.shape}")
    used = np.ones(len(t), bool) if used is None else np.asarray(used, bool)
    fig, axes = plt.subplots(3, 2, figsize=(10, 6), layout="constrained", width_ratios=[3, 1])
    for a, axis in enumerate("xyz"):
        ax, hist = axes[a, 0], axes[a, 1]
        ax.plot(t[used], residuals[used, a], ".", ms=1.5, color=f"C{a}", label=f"{axis} (used)")
        if (~used).any():
            ax.plot(t[~used], residuals[~used, a], ".", ms=1.5, color="0.7", label="left out")
        ax.set_ylabel(f"residual {axis} [m/s²]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
        r = residuals[used, a]
        hist.hist(r[np.isfinite(r)], bins=40, color=f"C{a}")
        hist.set_xlabel(f"{axis} [m/s²]")
    axes[-1, 0].set_xlabel("time t [s]")
    fig.suptitle(f"Accelerometer '{sensor}': calibration residuals")
    return fig
