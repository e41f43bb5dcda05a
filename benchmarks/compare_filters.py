"""Per-joint bank, arm filter, model-based arm filter and RTS smoother on the seven-stage run
of each robot.

    python benchmarks/compare_filters.py [ROBOT ...] [--jerk-psd Q] [--jerk-psd-window W]
                                         [--gyro-density D] [--inertia-error E]
                                         (default: every bundled arm)

Prints, per robot, the table of docs/estimation.md (DE RMS / max, lag while pressing, false
torque in free vibration, mean NIS against its 95 % band, wall time per tick) and the targets
of the whole-arm estimation issue that the arm filter misses; exit code 1 if it misses any.
``--jerk-psd`` replaces the config's ``estimation.jerk_psd`` [rad²/s⁷] for every joint;
``--jerk-psd-window`` its ``estimation.jerk_psd_window`` [s] (0: fixed jerk densities);
``--tau-ext-psd`` and ``--model-torque-psd`` the arm-dynamics filter's densities.
``--gyro-density`` puts a gyro of that noise density [rad/s/√Hz] beside every accelerometer
(std per sample D √(π f_c / 2) through its filter, bias ±``--gyro-bias`` rad/s per axis with
random signs, seed 0; ±35 rad/s; the accelerometer's rate): the bank ignores it, the arm
filters and the smoother read it. ``--inertia-error E``: the estimators believe every link
(1 + E) times as heavy as the simulated plant (``SeaRobot.with_scaled_links``).
``--decompose``: then, per joint, where the arm filter's free-swing false torque peaks (ms after
stage 6 starts, the release) and what carries it: DE's error τ̂ - τ at that tick split into
the motor angle's part (DE on the true q, q̇, q̈ and the measured θ) and the parts of the
filter's q̂, q̇̂, q̈̂ (each put alone into DE on the truth; what is left is their interaction),
with the joint's NIS over the 20 ms around the peak.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from sea_multilink import SeaRobot, bundled_names, load_config
from sea_multilink.config import with_gyros
from sea_multilink.estimation.estimator import EstimatorSettings, estimate_log
from sea_multilink.estimation.observers import direct_estimate_batch
from sea_multilink.experiments.filter_comparison import compare_filters, format_rows, shortfalls
from sea_multilink.experiments.scenarios import run_scenario, seven_stage


def robot_of(
    name: str,
    jerk_psd: float | None,
    gyro_density: float | None = None,
    gyro_bias: float = 0.01,
    **estimation: float | None,
) -> SeaRobot:
    cfg = load_config(name)
    update = {k: v for k, v in {"jerk_psd": jerk_psd, **estimation}.items() if v is not None}
    if update:
        est = cfg.estimation.model_copy(update=update)
        cfg = cfg.model_copy(update={"estimation": est})
    if gyro_density is not None and cfg.accelerometers:
        std = gyro_density * math.sqrt(math.pi * cfg.accelerometers[0].bandwidth / 2.0)
        signs = np.random.default_rng(0).choice([-1.0, 1.0], (len(cfg.accelerometers), 3))
        cfg = with_gyros(cfg, {"noise": std, "range": 35.0}, bias=gyro_bias * signs)
    return SeaRobot(cfg)  # nominal: no calibration applied


def decompose(plant: SeaRobot, robot: SeaRobot) -> str:
    """The free-swing decomposition of ``--decompose`` (module docstring) of the seven stages
    simulated on ``plant`` and estimated believing ``robot``, a markdown table."""
    result = run_scenario(plant, seven_stage(plant), seed=0)
    log, truth = result.log, result.log.truth
    assert truth is not None
    est = estimate_log(robot, log, EstimatorSettings.from_config(robot, filter="arm"))
    theta = log.theta.copy()  # the last good sample held, as the estimator does
    for k in range(1, len(theta)):
        theta[k] = np.where(np.isfinite(theta[k]), theta[k], theta[k - 1])
    theta = np.where(np.isfinite(theta), theta, truth.theta)
    true = (truth.q, truth.dq, truth.ddq)
    base = direct_estimate_batch(robot, *true, theta)
    part = {}
    for i, name in enumerate(("q", "dq", "ddq")):
        x = list(true)
        x[i] = est[name]
        part[name] = direct_estimate_batch(robot, *x, theta) - base
    err = est["tau_de"] - truth.tau_ext
    t0, t1 = result.meta["stages"][5]  # type: ignore[index]
    free = np.nonzero((log.t >= t0) & (log.t < t1))[0]
    lines = [
        "| joint | false τ [N·m] | at [ms] | θ part | q̂ part | q̇̂ part | q̈̂ part | rest "
        "| NIS ±10 ms |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for j, joint in enumerate(robot.joint_names):
        k = free[np.argmax(np.abs(est["tau_de"][free, j]))]
        near = np.abs(log.t - log.t[k]) <= 0.010
        terms = [base[k, j] - truth.tau_ext[k, j]] + [part[n][k, j] for n in ("q", "dq", "ddq")]
        rest = err[k, j] - sum(terms)
        lines.append(
            f"| {joint} | {abs(est['tau_de'][k, j]):.3f} | {(log.t[k] - t0) * 1e3:.0f} | "
            + " | ".join(f"{v:+.3f}" for v in [*terms, rest])
            + f" | {np.mean(est['nis'][near, j]):.1f} |"
        )
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("robots", nargs="*", help="bundled names or YAML files")
    p.add_argument("--jerk-psd", type=float, default=None)
    p.add_argument("--jerk-psd-window", type=float, default=None, help="[s]; 0: fixed")
    p.add_argument("--gyro-density", type=float, default=None, help="[rad/s/√Hz]")
    p.add_argument("--gyro-bias", type=float, default=0.01, help="[rad/s] per axis")
    p.add_argument("--inertia-error", type=float, default=0.0, help="believed links' π / true - 1")
    p.add_argument("--tau-ext-psd", type=float, default=None, help="arm-dynamics [N²m²/s]")
    p.add_argument("--model-torque-psd", type=float, default=None, help="arm-dynamics [N²m²·s]")
    p.add_argument("--decompose", action="store_true", help="what carries the false torque")
    args = p.parse_args(argv)
    arms = [n for n in bundled_names() if len(load_config(n).joints) > 1]  # not the rig
    missed = []
    for name in args.robots or arms:
        plant = robot_of(
            name, args.jerk_psd, args.gyro_density, args.gyro_bias,
            tau_ext_psd=args.tau_ext_psd, model_torque_psd=args.model_torque_psd,
            jerk_psd_window=args.jerk_psd_window,
        )  # fmt: skip
        believed = plant.with_scaled_links(1.0 + args.inertia_error) if args.inertia_error else None
        rows = compare_filters(plant, believed=believed)
        psd = "" if args.jerk_psd is None else f", jerk_psd {args.jerk_psd:g}"
        if args.jerk_psd_window is not None:
            psd += f", jerk_psd_window {args.jerk_psd_window:g} s"
        if args.inertia_error:
            psd += f", links believed {args.inertia_error:+.0%} heavy"
        if args.gyro_density is not None:
            psd += f", gyros {args.gyro_density:g} rad/s/√Hz, bias ±{args.gyro_bias:g} rad/s"
        print(f"#### {name}, seven-stage, seed 0{psd}\n")
        print(format_rows(rows))
        short = shortfalls(rows)
        print("\narm filters against the targets: " + ("all met" if not short else ""))
        for line in short:
            print(f"- {line}")
        print()
        if args.decompose:
            print("arm filter, free swing (stage 6): what carries the false torque\n")
            print(decompose(plant, believed or plant) + "\n")
        missed += short
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
