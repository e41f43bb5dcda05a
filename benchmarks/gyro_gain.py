"""What gyroscopes buy the arm filter (#12.5): q̇, q̈ and DE errors per joint with and without
a MEMS gyro beside every accelerometer.

    python benchmarks/gyro_gain.py [--robots arm3 panda tilt3] [--seconds 4]
                                   [--density 0.005] [--bias 0.01] [--link-bits 12]

Each robot's every IMU gets a gyro of noise density ``--density`` [rad/s/√Hz] through its
accelerometer's first-order low-pass (std per sample D √(π f_c / 2)), a bias of ``--bias``
rad/s per axis (random signs, fixed seed), ±35 rad/s range and the accelerometer's rate;
``--link-bits`` gives every link encoder that resolution instead of the bundled 16-17 bits
(a coarser, e.g. magnetic, encoder). A free excitation (no contact: DE's output is false
torque) is simulated once and estimated by the arm filter three ways: without the gyro
columns; with them and the true gyro biases (a calibrated gyro, ``calibrate``); with them
and biases believed 0 (uncalibrated). Prints, per joint, the RMS error of q̇ [rad/s],
q̈ [rad/s²] and DE [N·m] and DE's largest error after the first 0.4 s, the mean NIS per
joint, and the CPU time per tick. Not a test: nothing is asserted (tests/test_gyro_filter.py
asserts the gain where it exists).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from sea_multilink import SeaRobot
from sea_multilink.config import load_config, with_gyros
from sea_multilink.estimation.estimator import EstimatorSettings, estimate_log
from sea_multilink.experiments.scenarios import excitation, run_scenario


def _rms(a: np.ndarray, b: np.ndarray, skip: int) -> np.ndarray:
    return np.asarray(np.sqrt(np.mean((a[skip:] - b[skip:]) ** 2, axis=0)))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--robots", nargs="+", default=["arm3", "panda", "tilt3"])
    p.add_argument("--seconds", type=float, default=4.0)
    p.add_argument("--density", type=float, default=0.005, help="[rad/s/√Hz]")
    p.add_argument("--bias", type=float, default=0.01, help="[rad/s] per axis")
    p.add_argument("--link-bits", type=int, default=None, help="link encoders' bits")
    args = p.parse_args()
    for name in args.robots:
        cfg = load_config(name)
        if args.link_bits is not None:
            joints = [
                j.model_copy(update={"link_encoder_bits": args.link_bits}) for j in cfg.joints
            ]
            cfg = cfg.model_copy(update={"joints": joints})
        fc = cfg.accelerometers[0].bandwidth
        std = args.density * math.sqrt(math.pi * fc / 2.0)
        m = len(cfg.accelerometers)
        signs = np.random.default_rng(0).choice([-1.0, 1.0], (m, 3))
        spec = {"noise": std, "range": 35.0}
        plant = SeaRobot(with_gyros(cfg, spec, bias=args.bias * signs))
        believed_zero = SeaRobot(with_gyros(cfg, spec))
        log = run_scenario(plant, excitation(plant, duration=args.seconds), seed=1).log
        truth = log.truth
        assert truth is not None
        skip = round(0.4 / cfg.Ts)
        print(
            f"\n{name}: {m} IMUs, gyro std {std:.3f} rad/s per sample ({args.density:g} "
            f"rad/s/√Hz, {fc:g} Hz), bias ±{args.bias:g} rad/s, link encoders "
            f"{sorted({j.link_encoder_bits for j in cfg.joints})} bits, {args.seconds:g} s free "
            f"excitation at {1 / cfg.Ts:g} Hz, arm filter"
        )
        print(
            f"{'joint':14s} {'gyro':>12s} {'dq rms':>9s} {'ddq rms':>8s} {'DE rms':>8s} "
            f"{'DE max':>8s} {'NIS':>6s}"
        )
        runs = (
            ("none", plant, dataclasses.replace(log, gyro=None)),
            ("calibrated", plant, log),
            ("bias 0", believed_zero, log),
        )
        rows: dict[str, list[str]] = {j: [] for j in plant.joint_names}
        cost = []
        for label, robot, lg in runs:
            settings = EstimatorSettings.from_config(robot, filter="arm")
            estimate_log(robot, lg.ticks(0, 50), settings)  # compile outside the timing
            t0 = time.process_time()
            s = estimate_log(robot, lg, settings)
            cost.append(f"{label} {1e6 * (time.process_time() - t0) / log.n_ticks:.0f} µs")

            e_dq, e_ddq = _rms(s["dq"], truth.dq, skip), _rms(s["ddq"], truth.ddq, skip)
            e_de = _rms(s["tau_de"], truth.tau_ext, skip)
            de_max = np.max(np.abs(s["tau_de"] - truth.tau_ext)[skip:], axis=0)
            nis = s["nis"][skip:].mean(axis=0)
            for j, jn in enumerate(plant.joint_names):
                rows[jn].append(
                    f"{jn:14s} {label:>12s} {e_dq[j]:9.5f} {e_ddq[j]:8.4f} {e_de[j]:8.4f} "
                    f"{de_max[j]:8.3f} {nis[j]:6.2f}"
                )
        for jn in plant.joint_names:
            print("\n".join(rows[jn]))
        print("CPU time per tick (whole estimator step): " + ", ".join(cost))


if __name__ == "__main__":
    main()
