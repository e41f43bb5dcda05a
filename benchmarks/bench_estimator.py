"""Cost per tick of the whole online estimator (the joint filters: the bank, the arm filter or
the model-based arm filter; DE, MOB, RTOB and the differentiation baseline) for the bundled
robots (``bundled_names()``), and
of the arm filter alone on each, split into prediction, kinematics + Jacobian and update,
beside a Pinocchio pass (computeForwardKinematicsDerivatives, RNEA) timed in the same run as
the anchor.

    python benchmarks/bench_estimator.py [ROBOT ...] [--ticks 5000]   (default: every robot)
    python benchmarks/bench_estimator.py [ROBOT ...] --gate            (the last table only)

Each robot runs its excitation scenario (all joints moving, all sensors); the estimator's
``step`` is timed over the log's ticks after a warm-up (numba compilation excluded). Prints
µs per tick (median of 5 repetitions), the real-time factor at the robot's rate, and the
offset mode. The arm filter's split also times its online path, ``ArmEKF.tick`` (the three
parts in one compiled call), from the same prior. Times are the thread's CPU time
(``time.thread_time``): on a shared machine the time the process waits for a core is not
counted, while the anchors, timed with the same clock in the same loop, still carry what
sharing the caches costs. Last, the per-tick cost of the input gate with the live-data rules
(stuck sensors, the q and θ glitch rules, told each command) and without, and of the rig's
online sensor-health monitor (estimation/health.py, ``OnlineHealth.update``), beside a
Pinocchio RNEA timed in the same loop. Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin

from sea_multilink import SeaRobot, bundled_names
from sea_multilink.estimation.estimator import EstimatorSettings, OnlineEstimator, measurements_of
from sea_multilink.estimation.health import OnlineHealth
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.inputs.gating import InputGate


def bench(name: str, ticks: int, offset: str, kind: str = "joint") -> tuple[float, int]:
    robot = SeaRobot.from_yaml(name, calibrated=False)
    log = run_scenario(robot, excitation(robot, duration=ticks * robot.config.Ts)).log
    at = measurements_of(log)
    settings = EstimatorSettings.from_config(robot, offset=offset, filter=kind)
    est = OnlineEstimator(robot, settings)
    for k in range(200):  # warm-up (compilation, caches)
        est.step(at(k))
    runs = []
    for _ in range(5):
        est = OnlineEstimator(robot, settings)
        start = time.thread_time()
        for k in range(log.n_ticks):
            est.step(at(k))
        runs.append((time.thread_time() - start) / log.n_ticks)
    return statistics.median(runs) * 1e6, robot.n


def bench_arm_split(name: str, ticks: int) -> dict[str, float]:
    """The arm filter's parts [µs per tick, median over ticks] and the Pinocchio anchors."""
    robot = SeaRobot.from_yaml(name, calibrated=False)
    log = run_scenario(robot, excitation(robot, duration=ticks * robot.config.Ts)).log
    at = measurements_of(log)
    est = OnlineEstimator(robot, EstimatorSettings.from_config(robot, filter="arm"))
    arm = est.arm
    assert arm is not None
    parts: dict[str, list[float]] = {k: [] for k in ("predict", "kinematics", "update", "tick")}
    anchors: dict[str, list[float]] = {"fk_derivatives": [], "rnea": []}
    model, data = robot.model, robot.model.createData()
    clock = time.thread_time
    est.step(at(0))
    for k in range(1, log.n_ticks):
        est._measurements(at(k))
        x_prior, P_prior = arm.x.copy(), arm.P.copy()
        ta = clock()
        arm.tick(est._z, est._used)
        tb = clock()
        arm.x[:], arm.P[:] = x_prior, P_prior
        t0 = clock()
        arm.predict()
        t1 = clock()
        arm.measurement()
        t2 = clock()
        x, P = arm.update(est._z, est._used)
        t3 = clock()
        arm.commit(x, P)
        q, dq, ddq = (np.ascontiguousarray(arm.x[:, c]) for c in range(3))
        t4 = clock()
        pin.computeForwardKinematicsDerivatives(model, data, q, dq, ddq)
        t5 = clock()
        pin.rnea(model, data, q, dq, ddq)
        t6 = clock()
        if k > 200:  # warm-up excluded
            parts["predict"].append(t1 - t0)
            parts["kinematics"].append(t2 - t1)
            parts["update"].append(t3 - t2)
            parts["tick"].append(tb - ta)
            anchors["fk_derivatives"].append(t5 - t4)
            anchors["rnea"].append(t6 - t5)
    return {k: statistics.median(v) * 1e6 for k, v in {**parts, **anchors}.items()}


def bench_gate_and_health(name: str, ticks: int) -> dict[str, float]:
    """µs per tick (median over the ticks): the gate live and not, the health monitor, and
    a Pinocchio RNEA, each tick in the same loop."""
    robot = SeaRobot.from_yaml(name, calibrated=False)
    log = run_scenario(robot, excitation(robot, duration=ticks * robot.config.Ts)).log
    at = measurements_of(log)
    live, plain = InputGate(robot, live=True), InputGate(robot)
    health = OnlineHealth(robot.joint_names, robot.config.Ts)
    nis = np.random.default_rng(0).chisquare(4, (log.n_ticks, robot.n))
    model, data = robot.model, robot.model.createData()
    clock = time.thread_time
    out: dict[str, list[float]] = {"gate live": [], "gate": [], "health": [], "rnea": []}
    for k in range(log.n_ticks):
        m = at(k)
        t0 = clock()
        live.apply(m)
        live.command(log.tau_m[k])
        t1 = clock()
        plain.apply(m)
        t2 = clock()
        health.update(nis[k])
        t3 = clock()
        pin.rnea(model, data, log.q[k], log.q[k], log.q[k])
        t4 = clock()
        if k > 200:  # warm-up excluded
            for key, dt in zip(out, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
                out[key].append(dt)
    return {k: statistics.median(v) * 1e6 for k, v in out.items()}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("robots", nargs="*", help="bundled names (default: all)")
    p.add_argument("--ticks", type=int, default=2000)
    p.add_argument("--gate", action="store_true", help="the last table only (gate, health)")
    args = p.parse_args()
    robots = args.robots or bundled_names()
    if args.gate:
        gate_table(robots, args.ticks)
        return
    print("whole online estimator (filter, DE, MOB, RTOB, differentiation)")
    print(
        f"{'robot':<10} {'joints':>6} {'filter':>12} {'offset':>9} {'us/tick':>9} "
        f"{'x real time':>12}"
    )
    kinds = (("joint", "measured"), ("joint", "model"), ("arm", "model"), ("arm-dynamics", "model"))
    for name in robots:
        Ts = SeaRobot.from_yaml(name, calibrated=False).config.Ts
        for kind, offset in kinds:
            us, n = bench(name, args.ticks, offset, kind)
            print(f"{name:<10} {n:6d} {kind:>12} {offset:>9} {us:9.1f} {Ts * 1e6 / us:11.1f}x")
    print("\narm filter alone, µs per tick (median over the ticks), and Pinocchio anchors")
    head = ("predict", "kinematics", "update", "tick", "fk_derivatives", "rnea")
    print(f"{'robot':<10} " + " ".join(f"{h:>14}" for h in head) + f" {'sum of parts':>13}")
    for name in robots:
        r = bench_arm_split(name, args.ticks)
        total = r["predict"] + r["kinematics"] + r["update"]
        print(f"{name:<10} " + " ".join(f"{r[h]:14.1f}" for h in head) + f" {total:13.1f}")
    gate_table(robots, args.ticks)


def gate_table(robots: list[str], ticks: int) -> None:
    print("\ninput gate and online health monitor, µs per tick (median over the ticks)")
    head = ("gate live", "gate", "health", "rnea")
    print(f"{'robot':<10} " + " ".join(f"{h:>10}" for h in head))
    for name in robots:
        r = bench_gate_and_health(name, ticks)
        print(f"{name:<10} " + " ".join(f"{r[h]:10.2f}" for h in head))


if __name__ == "__main__":
    main()
