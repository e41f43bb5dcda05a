"""One glitching link-encoder sample in an estimated log, with and without the glitch rule.

    python benchmarks/encoder_glitch.py [ROBOT ...] [--filters arm joint] [--seed 0]
                                        (default: every bundled robot)

Per robot, first the departures of working encoders from the glitch rule's extrapolation
(inputs/gating.py: the quadratic through the last three samples, one and two ticks ahead), the
largest over every joint of the seven-stage and the excitation run (seed ``--seed``), in
encoder counts: what sets GLITCH_COUNTS. Then the seven-stage run estimated clean and with one
link-encoder sample of the second joint (the first on the rig) displaced at t = 8.0 s (free
vibration: the link moving) by 10 counts (below GLITCH_COUNTS: believed), 2^5 and 2^8 counts
(a flipped bit of the count) and 0.9 times the largest step the speed rule lets through (a
larger one is gated as impossible already), with the glitch rule and without it
(GLITCH_COUNTS = inf). Per row: the samples the rule gated in the clean log (false alarms)
and the largest change of DE they made [N·m]; per glitch the largest change of DE [N·m] on
any joint against the clean estimate, and for how long it exceeds 0.01 N·m [ms]. Not a test:
nothing is asserted (tests/test_gating.py asserts it).
"""

from __future__ import annotations

import argparse
import copy
from unittest import mock

import numpy as np

from sea_multilink import SeaRobot, bundled_names, load_config
from sea_multilink.estimation.estimator import EstimateSeries, EstimatorSettings, estimate_log
from sea_multilink.experiments.scenarios import excitation, run_scenario, seven_stage
from sea_multilink.inputs import gating

GLITCH_T = 8.0  # [s]: the seven-stage run's free vibration
THRESHOLD = 0.01  # [N·m]


def _effect(a: EstimateSeries, b: EstimateSeries, Ts: float) -> tuple[float, float]:
    d = np.abs(a["tau_de"] - b["tau_de"]).max(axis=1)
    above = np.flatnonzero(d > THRESHOLD)
    span = (above[-1] - above[0] + 1) * Ts * 1e3 if above.size else 0.0
    return float(d.max()), float(span)


def departures(q: np.ndarray, step: np.ndarray) -> tuple[float, float]:
    """Largest |q_k − extrapolation| [counts] one tick ahead (3, −3, 1) and two (6, −8, 3)."""
    one = q[3:] - (3 * q[2:-1] - 3 * q[1:-2] + q[:-3])
    two = q[4:] - (6 * q[2:-2] - 8 * q[1:-3] + 3 * q[:-4])
    return float(np.max(np.abs(one) / step)), float(np.max(np.abs(two) / step))


def estimate(robot: SeaRobot, log, settings: EstimatorSettings, rule: bool) -> EstimateSeries:  # type: ignore[no-untyped-def]
    if rule:
        return estimate_log(robot, log, settings)
    with mock.patch.object(gating, "GLITCH_COUNTS", np.inf):
        return estimate_log(robot, log, settings)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("robots", nargs="*")
    p.add_argument("--filters", nargs="+", default=["arm", "joint"])
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    names = args.robots or list(bundled_names())
    print("| robot | departure one tick ahead [counts] | two ticks ahead [counts] |")
    print("|---|---|---|")
    logs = {}
    for name in names:
        robot = SeaRobot(load_config(name))
        log = run_scenario(robot, seven_stage(robot), seed=args.seed).log
        exc = run_scenario(robot, excitation(robot, duration=10.0), seed=args.seed).log
        d = [departures(lg.q, robot.link_encoder_step) for lg in (log, exc)]
        print(f"| {name} | {max(a for a, _ in d):.1f} | {max(b for _, b in d):.1f} |", flush=True)
        logs[name] = (robot, log)
    print()
    print("| robot | filter | glitch rule | clean: gated, DE change [N·m] | 10 counts | "
          "2^5 counts | 2^8 counts | 0.9 × the speed rule's bound |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for name, (robot, log) in logs.items():
        j = min(1, robot.n - 1)
        k = round(GLITCH_T / log.Ts)
        step = float(robot.link_encoder_step[j])
        bound = 0.9 * gating.GateLimits.from_robot(robot).speed[j] * log.Ts
        sizes = {"10": 10 * step, "2^5": 32 * step, "2^8": 256 * step, "bound": bound}
        glitched = {}
        for label, size in sizes.items():
            g = copy.deepcopy(log)
            g.q[k, j] += size
            glitched[label] = g
        for kind in args.filters:
            s = EstimatorSettings.from_config(robot, filter=kind)
            off = estimate(robot, log, s, False)
            for rule in (False, True):
                clean = off if not rule else estimate(robot, log, s, True)
                left = sum(clean.gated.get(f"q.{q}", 0) for q in robot.joint_names)
                change, _ = _effect(clean, off, log.Ts)
                cells = []
                for g in glitched.values():
                    m, span = _effect(estimate(robot, g, s, rule), clean, log.Ts)
                    cells.append(f"{m:.3f} N·m, {span:.0f} ms")
                print(f"| {name} | {kind} | {'on' if rule else 'off'} | {left}, {change:.4f} | "
                      + " | ".join(cells) + " |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
