"""Accelerometer calibration on recordings as users bring them (issue 11), docs/identification.md.

Per bundled robot (``sea_multilink.bundled_names()``: the rig, arm3, the Panda, tilt3 with a
rotation in every joint origin, a tilted axis and a sensor 1.5 cm from the base axis), nominal
mounts off by 1-2 cm and 2-3° and zero bias (``uncalibrated``), simulated with the true
ones: for each sensor a one-joint swing cut so that it starts and stops mid-swing, the same
with 0.3 s of rows lost in the middle (a dropout), and the whole-arm runs
(``calibration-arm``, cut mid-move) for every sensor at once: the path designed for
calibration information (16 s, also with the dropout, and ``--long`` s), and the random one
it replaced (16 s). Prints,
per run, the largest error of the parameters it determines (standard error within the
target) against the targets (0.5 mm, 0.05°, 0.002 m/s²), the residual against 1.5 x what
the spec explains, which parameters it leaves unobservable (structurally), and the weakly
determined ones (observable, standard error above the target: warned by ``calibrate``)
with their errors, standard errors and the recording length of the same motion that
``calibrate`` says would bring them within the target. Exit 1 when anything misses.

Run: python benchmarks/bench_calibration.py [robot ...] [--detail]   (default: every bundled
robot; a few minutes on one core; ``--detail``: each parameter's error and standard error,
SI units, under each row)

``--true-mount``: instead, the residual at the simulator's true mount and bias (no fit) of
every sensor on the designed whole-arm run (16 s, cut mid-move), with the configured
accelerometer and with a noiseless, unquantised one (the same motion), the model evaluated
on the encoders' states (as ``calibrate`` does), on the exact angles through the same
five-point differences, on the exact states (q, the velocity the true q moves with, q̇ +
dt/2 q̈, which the simulated sensors read, and q̈), and on the exact states with the
integrator's state velocity q̇ (what the sensors read before 2026-12-17: dt/2 q̈ behind):
per axis RMS [mm/s²] against ``spec_residual`` (docs/identification.md, "Residual at the
true mount").
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.spatial.transform import Rotation

from sea_multilink import bundled_names
from sea_multilink.config import DhMount, load_config
from sea_multilink.experiments.identification_runs import mid_swing, uncalibrated
from sea_multilink.experiments.scenarios import calibration, calibration_arm, run_scenario
from sea_multilink.identification.accel_calibration import (
    TARGET_ANGLE,
    TARGET_BIAS,
    TARGET_POSITION,
    MountParameters,
    SensorRecord,
    calibrate_accelerometer,
)
from sea_multilink.identification.states import DEFAULT_CUTOFF_HZ, wideband_states
from sea_multilink.log import SeaLog
from sea_multilink.robot import SeaRobot
from sea_multilink.sensors.accel_model import SensorGeometry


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


def _kind(name: str) -> str:
    if name.startswith("b_"):
        return "bias"
    return "ang" if name in ("theta_S", "alpha_S") or name.startswith("phi") else "pos"


def _row(robot: str, sensor: str, run: str, est, truth: np.ndarray) -> tuple[str, bool, bool, bool]:
    """One table row; (row, determined ones within the targets and residual within 1.5 x
    spec, every weakly determined one within 3 standard errors of the truth, the ones
    determined to half the target within it)."""
    worst = {"pos": 0.0, "ang": 0.0, "bias": 0.0}
    target = {"pos": TARGET_POSITION, "ang": TARGET_ANGLE, "bias": TARGET_BIAS}
    weak, honest, sure = [], True, True
    for i, n in enumerate(est.names):
        if not est.observable[i]:
            continue
        e, kind = abs(est.value[i] - truth[i]), _kind(n)
        if est.std_error[i] <= target[kind]:
            worst[kind] = max(worst[kind], e)
            if est.std_error[i] <= target[kind] / 2:
                sure &= e <= target[kind]
        else:  # weakly determined (warned): error against its own standard error
            honest &= e <= 3 * est.std_error[i]
            unit = {"pos": 1e3, "ang": 180 / np.pi, "bias": 1.0}[kind]
            need = est.extra.get("needed_duration_s", {}).get(n)
            weak.append(
                f"{n} {unit * e:.3g} (se {unit * est.std_error[i]:.2g}"
                + (f"; {need:.3g} s" if need is not None else "")
                + ")"
            )
    ok = {k: worst[k] <= target[k] for k in worst}
    ratio = float(np.max(est.spec_ratio))
    ok_r = ratio <= 1.5
    unobs = ", ".join(n for i, n in enumerate(est.names) if not est.observable[i]) or "–"

    def mark(good: bool) -> str:
        return "" if good else " ✗"

    line = (
        f"| {robot} | {sensor} | {run} | {1e3 * worst['pos']:.3f}{mark(ok['pos'])} | "
        f"{np.degrees(worst['ang']):.4f}{mark(ok['ang'])} | {worst['bias']:.4f}"
        f"{mark(ok['bias'])} | {ratio:.2f}{mark(ok_r)} | {unobs} | "
        f"{'; '.join(weak) or '–'}{mark(honest)} |"
    )
    return line, all(ok.values()) and ok_r, honest, sure


def bench(name: str, detail: bool = False, long: float = 64.0) -> list[tuple[bool, bool, bool]]:
    true = SeaRobot.from_yaml(name, calibrated=False)
    nominal = SeaRobot(uncalibrated(load_config(name)))
    oks = []
    arm = []
    worst: dict[str, list[str]] = {}
    if true.n > 1:
        for design, duration in (("information", 16.0), ("random", 16.0), ("information", long)):
            sc = calibration_arm(true, design=design, duration=duration)
            log = run_scenario(true, sc, seed=7).log
            cut = log.window(1.9, log.t[-1] - 1.3)
            label = "designed" if design == "information" else "random"
            label += f" {duration:g} s" if duration != 16.0 else ""
            arm.append((f"whole arm, {label}, mid-move", cut))
            worst[f"whole arm, {label}, mid-move"] = []
            if design == "information" and duration == 16.0:
                arm.append((f"whole arm, {label}, 0.3 s dropout", _dropout(cut)))
    for k, s in enumerate(true.sensor_names):
        j = true.sensor_joint_index[k]
        sc = calibration(true, joint=true.joint_names[j], seconds_per_joint=14.0)
        one = mid_swing(run_scenario(true, sc, seed=k).log, j)
        runs = [("one joint, mid-swing", one), ("one joint, 0.3 s dropout", _dropout(one))]
        runs += arm
        for run, log in runs:
            est = calibrate_accelerometer(nominal, log, s)
            truth = _truth(true, nominal, k, est.mode)
            line, ok, honest, sure = _row(name, s, run, est, truth)
            print(line, flush=True)
            if detail:  # every parameter: error, standard error [SI units]
                print(
                    "    "
                    + "; ".join(
                        f"{n} {v - t:+.3g} (se {se:.2g})"
                        for n, v, t, se in zip(
                            est.names, est.value, truth, est.std_error, strict=True
                        )
                    )
                )
            oks.append((ok, honest, sure))
            if run.startswith("whole arm") and "dropout" not in run:
                par = MountParameters.of(nominal, k, est.mode)
                ratio = est.std_error / par.target
                worst[run].append(f"{s} {np.nanmax(np.where(est.observable, ratio, np.nan)):.2f}")
    for run, items in worst.items():
        print(f"{name}, {run}: worst standard error / target per sensor: {', '.join(items)}")
    return oks


def true_mount(name: str) -> None:
    """Print the residual at the true mount on the designed whole-arm run, by the states the
    model is evaluated on (module docstring, ``--true-mount``)."""
    cfg = load_config(name)
    quiet = [a.model_copy(update={"noise": 0.0, "resolution": 0.0}) for a in cfg.accelerometers]
    logs = {}
    for label, c in (
        ("as configured", cfg),
        ("noiseless", cfg.model_copy(update={"accelerometers": quiet})),
    ):
        robot = SeaRobot(c)
        res = run_scenario(
            robot, calibration_arm(robot, design="information", duration=16.0), seed=7
        )
        i = (res.log.t >= 1.9) & (res.log.t < res.log.t[-1] - 1.3)
        logs[label] = (robot, res.log.window(1.9, res.log.t[-1] - 1.3), i, res)
    same = np.array_equal(logs["as configured"][1].q, logs["noiseless"][1].q)
    print(f"{name}: the noiseless run's encoders equal the configured run's: {same}")
    for k, s in enumerate(logs["noiseless"][0].sensor_names):
        for label, (robot, log, i, res) in logs.items():
            tr = res.log.truth
            assert tr is not None
            dt = robot.config.Ts / int(res.meta["substeps"])  # type: ignore[call-overload]
            q, dq, ddq = tr.q[i], tr.dq[i], tr.ddq[i]
            _, dq5, ddq5 = wideband_states(q, log.t, log.Ts)
            states = {
                "encoders (calibrate)": None,
                "exact q, five-point differences": (q, dq5, ddq5),
                "exact q, q̇ + dt/2 q̈, q̈ (the sensors')": (q, dq + 0.5 * dt * ddq, ddq),
                "exact q, state q̇ (dt/2 q̈ behind), q̈": (q, dq, ddq),
            }
            geom = SensorGeometry.from_robot(robot)
            for what, st in states.items():
                rec = SensorRecord(robot, log, k, 0.05, geom, DEFAULT_CUTOFF_HZ, states=st)
                r = rec.predict(geom.p0[k], geom.R0[k], geom.bias[k]) - rec.y
                rms = np.sqrt(np.mean(r**2, axis=0))
                print(
                    f"| {name} | {s} | {label} | {what} | "
                    + " / ".join(f"{1e3 * v:.2f}" for v in rms)
                    + f" | {1e3 * rec.spec:.2f} | "
                    + " / ".join(f"{v:.2f}" for v in rms / rec.spec)
                    + " |",
                    flush=True,
                )


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("robots", nargs="*", help="bundled names (default: all)")
    p.add_argument(
        "--detail", action="store_true", help="each parameter's error and standard error"
    )
    p.add_argument(
        "--long", type=float, default=64.0, help="length of the long designed whole-arm run [s]"
    )
    p.add_argument(
        "--true-mount",
        action="store_true",
        help="the residual at the true mount by model states (no fit; module docstring)",
    )
    args = p.parse_args()
    names = args.robots or bundled_names()
    if args.true_mount:
        print(
            "| robot | sensor | accelerometer | model states | residual RMS x / y / z [mm/s²] "
            "| spec [mm/s²] | residual / spec |"
        )
        print("|---|---|---|---|---|---|---|")
        for n in names:
            true_mount(n)
        return 0
    print(
        "| robot | sensor | run | position error [mm] (≤ 0.5) | angle error [°] (≤ 0.05) | "
        "bias error [m/s²] (≤ 0.002) | residual / spec (≤ 1.5) | unobservable | "
        "weakly determined: error (standard error; recording length that would determine it) "
        "[mm, °, m/s², s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    t0 = time.perf_counter()
    res = [r for n in names for r in bench(n, args.detail, args.long)]
    n_ok = sum(r[0] for r in res)
    n_honest = sum(r[1] for r in res)
    n_sure = sum(r[2] for r in res)
    print(
        f"\n{n_ok} of {len(res)} calibrations meet every target on the parameters they "
        f"determine (standard error within the target) and the residual (✗: misses it); "
        f"in {n_honest} of {len(res)} every weakly determined parameter is within 3 standard "
        f"errors of the truth; in {n_sure} of {len(res)} every parameter determined to half "
        f"its target (standard error within target / 2) is within the target; "
        f"{time.perf_counter() - t0:.0f} s"
    )
    return 0 if n_ok == len(res) and n_honest == len(res) else 1


if __name__ == "__main__":
    raise SystemExit(main())
