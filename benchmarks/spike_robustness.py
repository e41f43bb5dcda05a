"""One wrong sample in a calibration or identification log, with and without the spike search.

    python benchmarks/spike_robustness.py [--spike 30] [--glitch 0.05] [--seed 1]

Calibration: tilt3's shoulder swing (14 s, seed ``--seed``) cut to start and stop mid-swing,
acc_link2 calibrated from the nominal mount (as ``tests/test_calibration_edges.py``). Then the
same log with one accelerometer sample +``--spike`` m/s² on x (inside the range), and with
one link-encoder sample of the shoulder +``--glitch`` rad. Identification: rot3
(tests/data/arms/rot3_sea.yaml, an optimised excitation) clean, with one link-encoder and
with one motor-encoder glitch. Each row is run with the spike search of
``identification/edges.py`` (``find_spikes``) and without it (the search replaced by "no
spikes": what version 0.1 and the last session did), and prints the residual against the
spec, the outlier count, the spikes found, and how far each parameter moved from the clean
fit in its standard errors (the largest; and which). Not a test: nothing is asserted
(tests/test_calibration_edges.py, tests/test_identification_arms.py assert it).
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path
from unittest import mock

import numpy as np

from sea_multilink.config import load_config
from sea_multilink.experiments.identification_runs import mid_swing, run_excitation, uncalibrated
from sea_multilink.experiments.scenarios import calibration, run_scenario
from sea_multilink.identification import accel_calibration as ac
from sea_multilink.identification import edges
from sea_multilink.identification.excitation import optimize_excitation
from sea_multilink.identification.pipeline import identify_dynamics
from sea_multilink.robot import SeaRobot

ROT3 = Path(__file__).resolve().parents[1] / "tests" / "data" / "arms" / "rot3_sea.yaml"


def _no_spikes(t, x, Ts, **_):  # the search switched off
    return np.zeros(len(t), bool)


def _moved(names, value, clean_value, clean_se, observable) -> str:
    z = np.abs(np.asarray(value) - clean_value) / clean_se
    z = np.where(observable, z, 0.0)
    i = int(np.argmax(z))
    return f"{z[i]:8.2f} ({names[i]})"


def calibration_rows(args: argparse.Namespace) -> None:
    true = SeaRobot.from_yaml("tilt3", calibrated=False)
    nominal = SeaRobot(uncalibrated(load_config("tilt3")))
    run = run_scenario(
        true, calibration(true, joint="shoulder", seconds_per_joint=14.0), seed=args.seed
    )
    log = mid_swing(run.log, 1)
    i = log.n_ticks // 2
    i = int(np.nonzero(np.isfinite(log.acc[i:, 1, 0]))[0][0]) + i
    acc = log.acc.copy()
    acc[i, 1, 0] += args.spike
    q = log.q.copy()
    q[i, 1] += args.glitch
    logs = {
        "clean": log,
        f"acc +{args.spike:g} m/s²": replace(log, acc=acc),
        f"encoder +{args.glitch:g} rad": replace(log, q=q),
    }
    clean = ac.calibrate_accelerometer(nominal, log, "acc_link2")
    print(f"calibration: tilt3 acc_link2, shoulder swing cut mid-swing ({log.duration:.1f} s)")
    print(f"{'log':22s} {'search':6s} {'residual / spec':>22s} {'outliers':>8s} {'spikes':>6s}"
          f"  {'largest move [se]':>22s}")  # fmt: skip
    for tag, lg in logs.items():
        for search in (False, True):
            found = ac.spikes_in_log if search else _no_spikes
            with mock.patch.object(ac, "spikes_in_log", found):
                est = ac.calibrate_accelerometer(nominal, lg, "acc_link2")
            ratio = np.array2string(est.spec_ratio, precision=2)
            moved = _moved(est.names, est.value, clean.value, clean.std_error, clean.observable)
            n_out, n_spike = est.extra["n_outliers"], est.extra["left_out"]["spike"]  # type: ignore[index]
            on = "on" if search else "off"
            print(f"{tag:22s} {on:6s} {ratio:>22s} {n_out:8d} {n_spike:6d}  {moved:>22s}")


def identification_rows(args: argparse.Namespace) -> None:
    r = SeaRobot.from_yaml(ROT3)
    log = run_excitation(
        r, optimize_excitation(r, maxiter=2, seed=0).scenario(), seed=args.seed
    ).log
    i = log.n_ticks // 2
    q, th = log.q.copy(), log.theta.copy()
    q[i, 1] += args.glitch
    th[i, 0] += args.glitch
    logs = {
        "clean": log,
        f"link enc. +{args.glitch:g} rad": replace(log, q=q),
        f"motor enc. +{args.glitch:g} rad": replace(log, theta=th),
    }
    clean = identify_dynamics(r, log)
    ref = {(j.name, p): v for j in clean.joints for p, v in j.params.items()}
    print(f"\nidentification: rot3, optimised excitation ({log.duration:.0f} s)")
    print(f"{'log':22s} {'search':6s} {'spikes':>6s} {'left out':>8s}  largest move [se]")
    for tag, lg in logs.items():
        for search in (False, True):
            found = edges.spikes_in_log if search else _no_spikes
            with mock.patch.object(edges, "spikes_in_log", found):
                res = identify_dynamics(r, lg)
            worst, what = 0.0, "-"
            for j in res.joints:
                for p, v in j.params.items():
                    c = ref.get((j.name, p))
                    z = abs(v.value - c.value) / c.std_error if c is not None else np.inf
                    if z > worst:
                        worst, what = z, f"{j.name}.{p}"
            lost = [
                k for k in ref if k[1] not in next(j for j in res.joints if j.name == k[0]).params
            ]
            on = "on" if search else "off"
            note = f"; not identified: {lost}" if lost else ""
            n_spike = res.samples["training_spike"]
            print(f"{tag:22s} {on:6s} {n_spike:6d} {len(lost):8d}  {worst:.2f} ({what}){note}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--spike", type=float, default=30.0, help="accelerometer spike [m/s²]")
    p.add_argument("--glitch", type=float, default=0.05, help="encoder glitch [rad]")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args()
    calibration_rows(args)
    identification_rows(args)


if __name__ == "__main__":
    main()
