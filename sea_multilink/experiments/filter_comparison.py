"""The per-joint bank, the arm filter, the model-based arm filter and the arm filter's RTS
smoother on the same seven-stage log.

For each joint and filter: DE's RMS and max error against the true τ_ext, its lag while
pressing (stage 3), its largest |τ̂| in free vibration (stage 6, false torque), and the mean
NIS per tick against its two-sided 95 % band, with the targets of the whole-arm estimation
issue (docs/estimation.md). The smoother's NIS is that of its forward pass (not repeated).
The estimators may believe a robot other than the simulated plant (``believed``: a model
error of known size, e.g. :meth:`SeaRobot.with_scaled_links`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.stats

from sea_multilink.estimation.estimator import EstimateSeries, EstimatorSettings, estimate_log
from sea_multilink.estimation.metrics import evaluate
from sea_multilink.experiments.scenarios import run_scenario, seven_stage
from sea_multilink.robot import SeaRobot

#: Targets of the arm filter online [N·m, N·m, s, N·m]: RMS, max, |lag|, false torque.
TARGETS = {"rms": 0.05, "max": 0.4, "lag": 0.002, "false": 0.15}
FILTERS = ("bank", "arm", "arm-dynamics", "smoother")
#: The estimator setting of each row: (estimation.filter, smoothed)
_KIND = {"bank": "joint", "arm": "arm", "arm-dynamics": "arm-dynamics", "smoother": "arm"}
#: The online arm filters, held to the issue's targets
ONLINE_ARM = ("arm", "arm-dynamics")


@dataclass(frozen=True)
class FilterRow:
    """One joint under one filter (NaN where a figure does not apply)."""

    robot: str
    joint: str
    filter: str  # one of FILTERS
    rms: float  # DE error against the truth [N·m]
    max: float  # [N·m]
    lag: float  # stage 3 [s]
    false: float  # stage 6 [N·m]
    nis: float  # mean NIS per tick
    nis_band: tuple[float, float]  # its 95 % band (χ² with the entries used, over the ticks)
    wall_per_tick: float  # [s] of the estimator over the log


def _nis_band(est: EstimateSeries, n_used: np.ndarray, j: int) -> tuple[float, float]:
    dof = int(n_used[:, j].sum())
    N = len(est.t)
    lo, hi = scipy.stats.chi2.ppf([0.025, 0.975], dof)
    return float(lo / N), float(hi / N)


def compare_filters(
    robot: SeaRobot,
    *,
    seed: int = 0,
    believed: SeaRobot | None = None,
    filters: tuple[str, ...] = FILTERS,
) -> list[FilterRow]:
    """Seven stages simulated once on ``robot`` (``seed``), then estimated by each of
    ``filters`` believing ``believed`` (default: the plant itself)."""
    import time

    model = believed or robot
    result = run_scenario(robot, seven_stage(robot), seed=seed)
    log = result.log
    stages = result.meta.get("stages")
    stages = stages if isinstance(stages, list) else None
    rows: list[FilterRow] = []
    for name in filters:
        kind = _KIND[name]
        settings = EstimatorSettings.from_config(model, filter=kind)
        start = time.perf_counter()
        est = estimate_log(model, log, settings, smooth=name == "smoother")
        wall = (time.perf_counter() - start) / log.n_ticks
        # entries used per tick and joint (the NIS's degrees of freedom): the encoder and
        # every finite accelerometer (and, for the arm filter, gyro) axis of its sensors
        n_used = _entries_used(robot, log, gyros=kind != "joint")
        metrics = [r for r in evaluate(est, log, stages) if r.quantity == "tau_ext"]
        for j, joint in enumerate(robot.joint_names):
            r = next(m for m in metrics if m.joint == joint and m.method == "de")
            smoother = name == "smoother"
            rows.append(
                FilterRow(
                    robot.config.name,
                    joint,
                    name,
                    r.rms_truth,
                    r.max_truth,
                    r.lag_stage3,
                    r.false_stage6,
                    float("nan") if smoother else float(np.mean(est["nis"][:, j])),
                    (float("nan"), float("nan")) if smoother else _nis_band(est, n_used, j),
                    wall,
                )
            )
    return rows


def _entries_used(robot: SeaRobot, log, gyros: bool = False) -> np.ndarray:  # type: ignore[no-untyped-def]
    """(N, n): encoder + finite accelerometer axes of each joint's own sensors, per tick;
    with ``gyros``, their configured gyros' finite axes too (the arm filter reads them)."""
    used = np.isfinite(log.q).astype(np.int64)
    accs = robot.config.accelerometers
    for k, j in enumerate(robot.sensor_joint_index):
        used[:, j] += np.isfinite(log.acc[:, k, :]).sum(axis=1)
        if gyros and log.gyro is not None and accs[k].gyro is not None:
            used[:, j] += np.isfinite(log.gyro[:, k, :]).sum(axis=1)
    return used


def shortfalls(rows: list[FilterRow]) -> list[str]:
    """Where an online arm filter (:data:`ONLINE_ARM`) misses a target of the issue, one
    sentence each."""
    out = []
    by = {(r.joint, r.filter): r for r in rows}
    for r in rows:
        if r.filter not in ONLINE_ARM:
            continue
        bank = by.get((r.joint, "bank"))
        where = f"{r.robot} {r.joint} ({r.filter})"
        if r.rms > TARGETS["rms"]:
            out.append(f"{where}: RMS {r.rms:.3f} > {TARGETS['rms']} N·m")
        if r.max > TARGETS["max"]:
            out.append(f"{where}: max {r.max:.3f} > {TARGETS['max']} N·m")
        if np.isfinite(r.lag) and abs(r.lag) > TARGETS["lag"]:
            out.append(f"{where}: lag {r.lag * 1e3:.2f} ms beyond ±{TARGETS['lag'] * 1e3:.0f} ms")
        if r.false > TARGETS["false"]:
            out.append(f"{where}: false torque {r.false:.3f} > {TARGETS['false']} N·m")
        if not r.nis_band[0] <= r.nis <= r.nis_band[1]:
            out.append(
                f"{where}: mean NIS {r.nis:.2f} outside [{r.nis_band[0]:.2f}, {r.nis_band[1]:.2f}]"
            )
        for key in ("rms", "max"):
            if bank is not None and getattr(r, key) > 1.1 * getattr(bank, key):
                out.append(
                    f"{where}: {key} {getattr(r, key):.3f} more than 10 % above the bank's "
                    f"{getattr(bank, key):.3f}"
                )
    return out


def format_rows(rows: list[FilterRow]) -> str:
    """A markdown table, one line per joint and filter."""
    lines = [
        "| joint | filter | DE RMS [N·m] | DE max | lag stage 3 [ms] | false τ stage 6 | "
        "mean NIS | 95 % band | µs/tick |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    order = list(dict.fromkeys(r.joint for r in rows))
    for r in sorted(rows, key=lambda r: (order.index(r.joint), FILTERS.index(r.filter))):
        band = "–" if np.isnan(r.nis) else f"{r.nis_band[0]:.2f}–{r.nis_band[1]:.2f}"
        nis = "–" if np.isnan(r.nis) else f"{r.nis:.2f}"
        lines.append(
            f"| {r.joint} | {r.filter} | {r.rms:.4f} | {r.max:.3f} | {r.lag * 1e3:.2f} | "
            f"{r.false:.3f} | {nis} | {band} | {r.wall_per_tick * 1e6:.0f} |"
        )
    return "\n".join(lines)
