"""Accelerometer calibration on recordings as users bring them (issue 11), docs/identification.md.

Per robot (the rig, arm3, the Panda, rotated3: a rotation in every joint origin and a tilted
axis), nominal mounts off by 1-2 cm and 2-3° and zero bias (``uncalibrated``), simulated with
the true ones: for each sensor a one-joint swing cut so that it starts and stops mid-swing,
the same with 0.3 s of rows lost in the middle (a dropout), and one whole-arm run
(``calibration-arm``, cut mid-move) for every sensor at once. Prints every observable
parameter's error against the targets (0.5 mm, 0.05°, 0.002 m/s²), the residual against
1.5 x what the spec explains, and which directions each run leaves unobservable.

Run: python benchmarks/bench_calibration.py [robot ...]   (a few minutes on one core)
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from sea_multilink.config import DhMount, load_config
from sea_multilink.estimation.accel_model import SensorGeometry
from sea_multilink.experiments.identification_runs import uncalibrated
from sea_multilink.experiments.scenarios import calibration, calibration_arm, run_scenario
from sea_multilink.identification.accel_calibration import (
    TARGET_ANGLE,
    TARGET_BIAS,
    TARGET_POSITION,
    calibrate_accelerometer,
)
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot

ROBOTS = {
    "paper_rig": "paper_rig",
    "arm3": "arm3",
    "panda": "panda",
    "rotated3": str(Path(__file__).parents[1] / "tests" / "data" / "rotated3.yaml"),
}


def _mid_swing(log: SeaLog, j: int) -> SeaLog:
    """Cut at the fastest tick of joint j in the first and the last quarter."""
    v = np.abs(np.gradient(log.q[:, j], log.Ts))
    n = log.n_ticks
    i0 = int(np.argmax(v[n // 8 : n // 3])) + n // 8
    i1 = int(np.argmax(v[2 * n // 3 : 7 * n // 8])) + 2 * n // 3
    return log.ticks(i0, i1 + 1)


def _dropout(log: SeaLog, seconds: float = 0.3) -> SeaLog:
    """The rows of ``seconds`` in the middle removed (t jumps)."""
    mid, k = log.n_ticks // 2, round(seconds / log.Ts)
    keep = np.r_[0:mid, mid + k : log.n_ticks]
    return SeaLog(
        log.t[keep], log.joint_names, log.sensor_names, log.q[keep], log.theta[keep],
        log.tau_m[keep], log.acc[keep],
    )  # fmt: skip


def _truth(true: SeaRobot, nominal: SeaRobot, k: int, mode: str) -> np.ndarray:
    cfg = true.config.accelerometers[k]
    gt, gn = SensorGeometry.from_robot(true), SensorGeometry.from_robot(nominal)
    if mode == "dh":
        m = cfg.mount
        assert isinstance(m, DhMount)
        return np.array([m.theta_S, m.d_S, m.r_S, m.alpha_S, *cfg.bias])
    phi = Rotation.from_matrix(gn.R0[k].T @ gt.R0[k]).as_rotvec()
    return np.concatenate([gt.p0[k], phi, cfg.bias])


def _row(robot: str, sensor: str, run: str, est, truth: np.ndarray) -> tuple[str, bool]:
    worst = {"pos": 0.0, "ang": 0.0, "bias": 0.0}
    for i, n in enumerate(est.names):
        if not est.observable[i]:
            continue
        e = abs(est.value[i] - truth[i])
        kind = (
            "bias"
            if n.startswith("b_")
            else ("ang" if n in ("theta_S", "alpha_S") or n.startswith("phi") else "pos")
        )
        worst[kind] = max(worst[kind], e)
    ok_p = worst["pos"] <= TARGET_POSITION
    ok_a = worst["ang"] <= TARGET_ANGLE
    ok_b = worst["bias"] <= TARGET_BIAS
    ratio = float(np.max(est.spec_ratio))
    ok_r = ratio <= 1.5
    unobs = ", ".join(n for i, n in enumerate(est.names) if not est.observable[i]) or "–"
    mark = lambda ok: "" if ok else " ✗"  # noqa: E731
    line = (
        f"| {robot} | {sensor} | {run} | {1e3 * worst['pos']:.3f}{mark(ok_p)} | "
        f"{np.degrees(worst['ang']):.4f}{mark(ok_a)} | {worst['bias']:.4f}{mark(ok_b)} | "
        f"{ratio:.2f}{mark(ok_r)} | {unobs} |"
    )
    return line, ok_p and ok_a and ok_b and ok_r


def bench(name: str) -> list[bool]:
    path = ROBOTS[name]
    true = SeaRobot.from_yaml(path)
    nominal = SeaRobot(uncalibrated(load_config(path)))
    oks = []
    arm = None
    if true.n > 1:
        log = run_scenario(true, calibration_arm(true), seed=7).log
        arm = log.window(1.9, log.t[-1] - 1.3)
    for k, s in enumerate(true.sensor_names):
        j = true.sensor_joint_index[k]
        sc = calibration(true, joint=true.joint_names[j], seconds_per_joint=14.0)
        one = _mid_swing(run_scenario(true, sc, seed=k).log, j)
        runs = [("one joint, mid-swing", one), ("one joint, 0.3 s dropout", _dropout(one))]
        if arm is not None:
            runs.append(("whole arm, mid-move", arm))
        for run, log in runs:
            est = calibrate_accelerometer(nominal, log, s)
            line, ok = _row(name, s, run, est, _truth(true, nominal, k, est.mode))
            print(line, flush=True)
            oks.append(ok)
    return oks


def main() -> int:
    names = sys.argv[1:] or list(ROBOTS)
    print(
        "| robot | sensor | run | position error [mm] (≤ 0.5) | angle error [°] (≤ 0.05) | "
        "bias error [m/s²] (≤ 0.002) | residual / spec (≤ 1.5) | unobservable |"
    )
    print("|---|---|---|---|---|---|---|---|")
    t0 = time.perf_counter()
    oks = [ok for n in names for ok in bench(n)]
    print(
        f"\n{sum(oks)} of {len(oks)} calibrations meet every target (✗: misses it); "
        f"{time.perf_counter() - t0:.0f} s"
    )
    return 0 if all(oks) else 1


if __name__ == "__main__":
    raise SystemExit(main())
