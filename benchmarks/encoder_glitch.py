"""One glitching link- or motor-encoder sample in an estimated log, with and without the
glitch rules.

    python benchmarks/encoder_glitch.py [ROBOT ...] [--filters arm joint] [--seed 0]
                                        [--encoder q theta] (default: every bundled robot, both)
    python benchmarks/encoder_glitch.py [ROBOT ...] --every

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
any joint against the clean estimate, and for how long it exceeds 0.01 N·m [ms].

``--every``: instead, per robot (a bundled name or a config path: ``init``'s xArm7), the link
encoders' gate alone over the clean seven-stage and excitation runs: the q samples gated (false
alarms), then one sample displaced by 2^5 and 2^8 counts every 25 ticks of one joint at a time
(every joint): the share of them believed (missed) per joint, and the good samples gated.

The motor encoder (``--encoder theta``): the departures of working motor encoders, in motor
encoder counts, from the plain quadratic extrapolation and from the motor model's prediction
(inputs/gating.py: the commanded torque's double integral Ts²/(2 J_m) Σ τ_m added, the rest
extrapolated), one and two ticks ahead, over the seven-stage, excitation and force-step
(rr+comp: torque steps) runs, and the model's with J_m off by ±20 % (an identified J_m);
with the θ samples the rule gates in those clean runs (false alarms). Then the seven-stage
run with one θ sample of the same joint displaced at 8.0 s, and the force step with one of
the force joint's displaced 2 ticks after the torque step (where the motor model carries the
prediction), by 10, 2^5, 2^8 counts and 0.9 times the smaller of the speed and spring-torque
bounds, rule off (THETA_GLITCH_COUNTS = inf) and on, with the config's filter (DE reads θ
directly: the filter hardly matters): per row the largest change of DE, MOB and RTOB [N·m]
on any joint against the clean estimate, and for how long DE's exceeds 0.01 N·m. Last, the
ticks after the force step's torque step at which the θ rule misses a 2^8-count glitch (its
distance grows with the model's correction: what it gives up to have no false alarm where
the motor model is wrong). Not a test: nothing is asserted (tests/test_gating.py asserts
it).
"""

from __future__ import annotations

import argparse
import copy
from dataclasses import replace
from unittest import mock

import numpy as np

from sea_multilink import SeaRobot, bundled_names, load_config
from sea_multilink.control.force import ForceControlSettings
from sea_multilink.estimation.estimator import (
    EstimateSeries,
    EstimatorSettings,
    estimate_log,
    measurements_of,
)
from sea_multilink.experiments.force_step import ForceStepRun, run_force_step
from sea_multilink.experiments.scenarios import excitation, run_scenario, seven_stage
from sea_multilink.inputs import gating

GLITCH_T = 8.0  # [s]: the seven-stage run's free vibration
THRESHOLD = 0.01  # [N·m]


def _effect(
    a: EstimateSeries, b: EstimateSeries, Ts: float, key: str = "tau_de"
) -> tuple[float, float]:
    d = np.nan_to_num(np.abs(a[key] - b[key]), nan=np.inf).max(axis=1)
    above = np.flatnonzero(d > THRESHOLD)
    span = (above[-1] - above[0] + 1) * Ts * 1e3 if above.size else 0.0
    return float(d.max()), float(span)


def departures(q: np.ndarray, step: np.ndarray) -> tuple[float, float]:
    """Largest |q_k − extrapolation| [counts] one tick ahead (3, −3, 1) and two (6, −8, 3)."""
    one = q[3:] - (3 * q[2:-1] - 3 * q[1:-2] + q[:-3])
    two = q[4:] - (6 * q[2:-2] - 8 * q[1:-3] + 3 * q[:-4])
    return float(np.max(np.abs(one) / step)), float(np.max(np.abs(two) / step))


def motor_departures(
    theta: np.ndarray, tau_m: np.ndarray, J_m: np.ndarray, Ts: float, step: np.ndarray
) -> tuple[float, ...]:
    """[motor counts], one and two ticks ahead each: the largest |θ_k − prediction| of the
    plain quadratic a, of the motor model's b (the quadratic of θ − ψ, ψ the double integral
    of τ_m / J_m with τ_m held over each tick: ψ_k − 2ψ_(k−1) + ψ_(k−2) = Ts²/(2 J_m) (τ_(k−1)
    + τ_(k−2))), and of what the θ glitch rule compares with THETA_GLITCH_COUNTS: |b| minus
    MOTOR_MODEL_MARGIN times the model's correction |a − b|."""
    psi = np.zeros_like(theta)
    g = 0.5 * Ts**2 / J_m
    for k in range(2, len(theta)):
        psi[k] = 2 * psi[k - 1] - psi[k - 2] + g * (tau_m[k - 1] + tau_m[k - 2])
    out = []
    for ahead in (1, 2):
        a, b = _extrapolation_error(theta, ahead), _extrapolation_error(theta - psi, ahead)
        rule = np.abs(b) - gating.MOTOR_MODEL_MARGIN * np.abs(a - b)
        out += [np.max(np.abs(a) / step), np.max(np.abs(b) / step), np.max(rule / step)]
    return tuple(float(x) for x in out)


def _extrapolation_error(x: np.ndarray, ahead: int) -> np.ndarray:
    """x_k minus the quadratic through the three samples ``ahead`` (1, 2) ticks before."""
    if ahead == 1:
        return x[3:] - (3 * x[2:-1] - 3 * x[1:-2] + x[:-3])
    return x[4:] - (6 * x[2:-2] - 8 * x[1:-3] + 3 * x[:-4])


def estimate(  # type: ignore[no-untyped-def]
    robot: SeaRobot, log, settings: EstimatorSettings, rule: bool, constant: str = "GLITCH_COUNTS"
) -> EstimateSeries:
    if rule:
        return estimate_log(robot, log, settings)
    with mock.patch.object(gating, constant, np.inf):
        return estimate_log(robot, log, settings)


def theta_tables(names: list[str], seed: int) -> None:
    """The motor-encoder tables (module docstring)."""
    print("| robot | run | quadratic: one tick ahead / two [counts] | motor model | the rule's "
          "distance | the rule's, J_m ±20 % | θ gated, clean |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    logs = {}
    for name in names:
        robot = SeaRobot(load_config(name))
        Ts, step = robot.config.Ts, robot.motor_encoder_step
        runs = {
            "seven-stage": run_scenario(robot, seven_stage(robot), seed=seed).log,
            "excitation": run_scenario(robot, excitation(robot, duration=10.0), seed=seed).log,
            "force step rr+comp": run_force_step(
                robot, settings=ForceControlSettings(kind="rr+comp"), seed=seed
            ).result.log,
        }
        for run, lg in runs.items():
            d = motor_departures(lg.theta, lg.tau_m, robot.J_m, Ts, step)
            off = [
                motor_departures(lg.theta, lg.tau_m, f * robot.J_m, Ts, step) for f in (0.8, 1.25)
            ]
            est = estimate_log(robot, lg)
            gated = sum(est.gated.get(f"theta.{j}", 0) for j in robot.joint_names)
            print(f"| {name} | {run} | {d[0]:.1f} / {d[3]:.1f} | {d[1]:.1f} / {d[4]:.1f} | "
                  f"{d[2]:.1f} / {d[5]:.1f} | {max(o[2] for o in off):.1f} / "
                  f"{max(o[5] for o in off):.1f} | {gated} |", flush=True)  # fmt: skip
        fs = run_force_step(robot, settings=ForceControlSettings(kind="rr+comp"), seed=seed)
        logs[name] = (robot, runs["seven-stage"], fs)
    print()
    print("| robot | where (joint, θ̇ [rad/s]) | θ rule | 10 counts: DE / MOB / RTOB [N·m], DE > "
          "0.01 [ms] | 2^5 counts | 2^8 counts | 0.9 × the bound |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for name, (robot, log, fs) in logs.items():
        places = [
            ("8.0 s of the seven-stage", log, min(1, robot.n - 1), round(GLITCH_T / log.Ts)),
            ("the force step's rise", fs.result.log, fs.scenario.joint,
             round(fs.scenario.t_step / log.Ts) + 2),
            ("60 ms after the step", fs.result.log, fs.scenario.joint,
             round(fs.scenario.t_step / log.Ts) + 30),
        ]  # fmt: skip
        lim = gating.GateLimits.from_robot(robot)
        for where, lg, j, k in places:
            step = float(robot.motor_encoder_step[j])
            bound = 0.9 * min(lim.speed[j] * lg.Ts, lim.torque[j] / lim.K[j])
            speed = (lg.theta[k + 1, j] - lg.theta[k - 1, j]) / (2 * lg.Ts)
            glitched = []
            for size in (10 * step, 32 * step, 256 * step, bound):
                g = copy.deepcopy(lg)
                g.theta[k, j] += size
                glitched.append(g)
            s = EstimatorSettings.from_config(robot)
            clean = estimate(robot, lg, s, True)
            for rule in (False, True):
                cells = []
                for g in glitched:
                    e = estimate(robot, g, s, rule, "THETA_GLITCH_COUNTS")
                    m = [
                        _effect(e, clean, lg.Ts, key)[0]
                        for key in ("tau_de", "tau_mob", "tau_rtob")
                    ]
                    span = _effect(e, clean, lg.Ts)[1]
                    cells.append(f"{m[0]:.3f} / {m[1]:.3f} / {m[2]:.3f}, {span:.0f} ms")
                head = f"| {name} | {where} ({robot.joint_names[j]}, {speed:.3f}) | "
                print(head + ("on" if rule else "off") + " | " + " | ".join(cells) + " |",
                      flush=True)  # fmt: skip
    print()
    print("| robot | force joint | ticks 0-60 after the torque step at which 2^8 counts are "
          "not gated |")  # fmt: skip
    print("|---|---|---|")
    for name, (robot, _, fs) in logs.items():
        blind = blind_after_the_step(robot, fs)
        print(f"| {name} | {robot.joint_names[fs.scenario.joint]} | {len(blind)}: {blind} |")


def blind_after_the_step(robot: SeaRobot, fs: ForceStepRun, ahead: int = 60) -> list[int]:
    """The ticks 0 ... ``ahead`` after the force step's torque step at which one θ sample of
    the force joint displaced by 2^8 counts is not gated (the rule's distance grown by the
    model's correction, or the newest sample's check failed: inputs/gating.py)."""
    log, j = fs.result.log, fs.scenario.joint
    first = round(fs.scenario.t_step / log.Ts)
    blind = []
    for off in range(ahead + 1):
        k = first + off
        theta = log.theta.copy()
        theta[k, j] += 256 * robot.motor_encoder_step[j]
        gate, at = gating.InputGate(robot, live=True), measurements_of(replace(log, theta=theta))
        for i in range(k + 1):
            gate.apply(at(i))
            gate.command(log.tau_m[i])
        if gate.counts[robot.n + j] == 0:
            blind.append(off)
    return blind


def every_tables(names: list[str], seed: int, spacing: int = 25) -> None:
    """The ``--every`` table (module docstring): the gate alone, as ``estimate`` runs it."""

    def gated(robot: SeaRobot, lg, term: list | None = None) -> np.ndarray:  # type: ignore[no-untyped-def]
        gate, at, out = gating.InputGate(robot, live=True), measurements_of(lg), []
        for k in range(lg.n_ticks):
            gate.apply(at(k))
            gate.command(lg.tau_m[k])
            out.append(gate.q_gated.copy())
            if term is not None:
                term.append(gate._spring / robot.link_encoder_step)  # this tick's [counts]
        return np.array(out)

    print("| robot | run | largest departure one tick ahead: plain / beyond the springs' term, "
          "largest term [counts] | q gated, clean | 2^5 counts: believed per joint [%], good "
          "gated | 2^8 counts |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for name in names:
        robot = SeaRobot(load_config(name))
        runs = {
            "seven-stage": run_scenario(robot, seven_stage(robot), seed=seed).log,
            "excitation": run_scenario(robot, excitation(robot, duration=10.0), seed=seed).log,
        }
        for run, lg in runs.items():
            cells = []
            ticks = np.arange(20, lg.n_ticks, spacing)
            for counts in (32, 256):
                missed, good = [], 0
                for j in range(robot.n):
                    g = copy.deepcopy(lg)
                    g.q[ticks, j] += counts * robot.link_encoder_step[j]
                    hit = gated(robot, g)[:, j]
                    missed.append(100 * float(np.mean(~hit[ticks])))
                    good += int(np.delete(hit, ticks).sum())
                cells.append(" ".join(f"{m:.2f}" for m in missed) + f", {good}")
            term: list[np.ndarray] = []
            clean = int(gated(robot, lg, term).sum())
            spring = np.array(term)[3:]
            plain = np.abs(_extrapolation_error(lg.q, 1)) / robot.link_encoder_step
            label = name.rsplit("/", 1)[-1]
            print(f"| {label} | {run} | {plain.max():.1f} / {(plain - spring).max():.1f}, "
                  f"{spring.max():.1f} | {clean} | " + " | ".join(cells) + " |",
                  flush=True)  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("robots", nargs="*")
    p.add_argument("--filters", nargs="+", default=["arm", "joint"])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--encoder", nargs="+", choices=("q", "theta"), default=["q", "theta"])
    p.add_argument("--every", action="store_true", help="the gate alone: a glitch every 25 ticks")
    args = p.parse_args()
    names = args.robots or list(bundled_names())
    if args.every:
        every_tables(names, args.seed)
        return
    if "q" in args.encoder:
        link_tables(names, args.filters, args.seed)
    if "theta" in args.encoder:
        print()
        theta_tables(names, args.seed)


def link_tables(names: list[str], filters: list[str], seed: int) -> None:
    """The link-encoder tables (module docstring)."""
    print("| robot | departure one tick ahead [counts] | two ticks ahead [counts] |")
    print("|---|---|---|")
    logs = {}
    for name in names:
        robot = SeaRobot(load_config(name))
        log = run_scenario(robot, seven_stage(robot), seed=seed).log
        exc = run_scenario(robot, excitation(robot, duration=10.0), seed=seed).log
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
        for kind in filters:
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
