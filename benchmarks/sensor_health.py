"""The NIS check of ``estimate`` (estimation/health.py): what working sensors and faults produce.

    python benchmarks/sensor_health.py healthy [ROBOT ...]     (default: every bundled robot)
    python benchmarks/sensor_health.py faults [ROBOT ...] [--sensor K]   (default: arm3 panda)

``healthy``: the seven-stage and the excitation run (seed 1) of each robot, estimated with the
per-joint bank and with the arm filter; prints each joint's largest 1 s median NIS (what the
check compares with its limit, 1000) and the largest single NIS.

``faults``: the seven-stage run with sensor K (default: the second, or the only one) replaced
by a fault, estimated with the arm filter: dead (its noise around zero), read in g instead of
m/s², x and y swapped, the next link's sensor's readings (a sensor on the wrong link), and a
fault the check should *not* call one: noise 2x the spec. Prints the largest NIS median over
the joints, whether the check trips, and DE's RMS error per joint: clean, with the fault,
and with the sensor dropped (what ``estimate --drop-sensor`` does). Not a test: nothing is
asserted (tests/test_health.py).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from sea_multilink import SeaRobot
from sea_multilink.config import bundled_names
from sea_multilink.estimation.estimator import EstimatorSettings, estimate_log
from sea_multilink.estimation.health import (
    HEALTH_WINDOW_S,
    NIS_FAULT_LIMIT,
    block_medians,
    inconsistent_stretches,
)
from sea_multilink.experiments.scenarios import excitation, run_scenario, seven_stage
from sea_multilink.log import SeaLog


def _block_medians(est) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Each joint's largest median NIS over blocks of HEALTH_WINDOW_S (the check's blocks)."""
    meds, _ = block_medians(est.t, est["nis"])
    return np.max(meds, axis=0)


def healthy(robots: list[str]) -> None:
    limit = f"the check's limit: {NIS_FAULT_LIMIT:g}"
    print(f"largest {HEALTH_WINDOW_S:g} s median NIS per joint ({limit})")
    worst = {"joint": 0.0, "arm": 0.0}
    for name in robots:
        r = SeaRobot.from_yaml(name)
        for tag, sc in (("seven-stage", seven_stage(r)), ("excitation", excitation(r))):
            log = run_scenario(r, sc, seed=1).log
            for filt in ("joint", "arm"):
                est = estimate_log(r, log, EstimatorSettings.from_config(r, filter=filt))
                med = _block_medians(est)
                worst[filt] = max(worst[filt], float(med.max()))
                print(
                    f"{name:10s} {tag:12s} {filt:6s} medians {np.array2string(med, precision=1)}"
                    f"  largest NIS {est['nis'].max():.0f}",
                    flush=True,
                )
    print(f"largest over all: bank {worst['joint']:.1f}, arm filter {worst['arm']:.1f}")


def _faulty(r: SeaRobot, log: SeaLog, k: int, kind: str, rng: np.random.Generator) -> SeaLog:
    acc = log.acc.copy()
    fin = np.isfinite(acc[:, k, 0])
    spec = r.config.accelerometers[k]
    if kind == "dead":
        acc[fin, k] = rng.normal(0.0, spec.noise, (int(fin.sum()), 3))
    elif kind == "in g":
        acc[:, k] /= 9.80665
    elif kind == "x, y swapped":
        acc[:, k] = acc[:, k][:, [1, 0, 2]]
    elif kind == "wrong link":
        other = (k + 1) % len(r.sensor_names)
        acc[:, k] = log.acc[:, other]
    elif kind == "noise 2x":
        acc[fin, k] += rng.normal(0.0, spec.noise * np.sqrt(3.0), (int(fin.sum()), 3))
    else:
        raise ValueError(kind)
    return replace(log, acc=acc)


def _row(r: SeaRobot, st: EstimatorSettings, lg: SeaLog, truth, k: int, tag: str) -> None:
    est = estimate_log(r, lg, st)
    err = np.sqrt(np.mean((est["tau_de"] - truth.tau_ext) ** 2, axis=0))
    med = _block_medians(est)
    trips = bool(inconsistent_stretches(est.t, est["nis"], r.joint_names))
    print(
        f"{r.config.name:8s} {r.sensor_names[k]:10s} {tag:18s} NIS median {med.max():10.3g}  "
        f"{'FAULT' if trips else 'ok':5s}  DE RMS {np.array2string(err, precision=3)}",
        flush=True,
    )


def faults(robots: list[str], k_arg: int | None) -> None:
    rng = np.random.default_rng(0)
    for name in robots:
        r = SeaRobot.from_yaml(name)
        k = k_arg if k_arg is not None else min(1, len(r.sensor_names) - 1)
        log = run_scenario(r, seven_stage(r), seed=1).log
        truth = log.truth
        assert truth is not None
        st = EstimatorSettings.from_config(r, filter="arm")

        _row(r, st, log, truth, k, "clean")
        for kind in ("dead", "in g", "x, y swapped", "wrong link", "noise 2x"):
            faulty = _faulty(r, log, k, kind, rng)
            _row(r, st, faulty, truth, k, kind)
            if kind != "noise 2x":
                acc = faulty.acc.copy()
                acc[:, k] = np.nan
                _row(r, st, replace(faulty, acc=acc), truth, k, f"{kind}, dropped")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("what", choices=("healthy", "faults"))
    p.add_argument("robots", nargs="*")
    p.add_argument("--sensor", type=int, default=None, help="faults: the sensor's index")
    a = p.parse_args()
    if a.what == "healthy":
        healthy(a.robots or list(bundled_names()))
    else:
        faults(a.robots or ["arm3", "panda"], a.sensor)


if __name__ == "__main__":
    main()
