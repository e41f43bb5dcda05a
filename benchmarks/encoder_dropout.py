"""How the estimators fare through a link-encoder dropout (empty q cells) mid-swing.

3 s of excitation (seed 1) of a bundled robot, every link encoder missing for N ticks from
t = 2 s (a bus error). Per filter and N, over the joints (the worst one): the largest q̂ error
inside the dropout [encoder steps] and DE's there (beside the clean run's over the same
ticks), and the largest DE and q̈̂ errors against the truth outside
it (from 0.1 s after the encoders are back), beside the clean run's. The figures behind
docs/log-format.md's "Encoders without a sample" and the default ``estimate --max-gap``::

    python benchmarks/encoder_dropout.py [--robot paper_rig] [--ticks 1 50 100 250 500]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from sea_multilink.estimation.estimator import EstimatorSettings, estimate_log
from sea_multilink.experiments.scenarios import excitation, run_scenario
from sea_multilink.robot import SeaRobot

START, SETTLE, WARM = 1000, 50, 200  # [ticks] dropout start, settling after it, log start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, nargs="+", default=[1, 50, 100, 250])
    parser.add_argument("--filters", nargs="+", default=["joint", "arm", "arm-dynamics"])
    parser.add_argument("--robot", default="paper_rig")
    args = parser.parse_args()
    robot = SeaRobot.from_yaml(args.robot)
    log = run_scenario(robot, excitation(robot, duration=3.0), seed=1).log
    truth = log.truth
    assert truth is not None
    step = robot.link_encoder_step
    print(
        f"{args.robot}, 3 s of excitation (seed 1), link encoder missing from t = "
        f"{log.t[START]:.3f} s; outside = from {log.t[WARM]:.1f} s, without the dropout and "
        f"the {SETTLE * robot.config.Ts:g} s after it"
    )
    print(
        f"{'filter':<13} {'ticks':>5} {'gap [s]':>7} {'q err inside [steps]':>21} {'joint':>12} "
        f"{'DE max inside':>14} {'clean':>7} "
        f"{'DE max outside [N·m]':>21} {'clean':>7} {'ddq max outside':>16} {'clean':>7}"
    )
    for kind in args.filters:
        settings = EstimatorSettings.from_config(robot, filter=kind)
        clean = estimate_log(robot, log, settings)
        for n in args.ticks:
            q = log.q.copy()
            q[START : START + n] = np.nan
            est = estimate_log(robot, dataclasses.replace(log, q=q), settings)
            outside = np.r_[WARM:START, min(START + n + SETTLE, log.n_ticks) : log.n_ticks]
            inside = slice(START, START + n)
            q_err = np.max(np.abs(est["q"] - truth.q)[inside] / step, axis=0)
            q_in, j = float(q_err.max()), int(np.argmax(q_err))

            def worst(e: object, attr: str, ref: np.ndarray, where: object = outside) -> float:
                return float(np.max(np.abs(e[attr] - ref)[where]))  # type: ignore[index]

            print(
                f"{kind:<13} {n:>5} {n * robot.config.Ts:>7.3f} {q_in:>21.1f} "
                f"{robot.joint_names[j]:>12} {worst(est, 'tau_de', truth.tau_ext, inside):>14.4f} "
                f"{worst(clean, 'tau_de', truth.tau_ext, inside):>7.4f} "
                f"{worst(est, 'tau_de', truth.tau_ext):>21.4f} "
                f"{worst(clean, 'tau_de', truth.tau_ext):>7.4f} "
                f"{worst(est, 'ddq', truth.ddq):>16.3f} {worst(clean, 'ddq', truth.ddq):>7.3f}"
            )


if __name__ == "__main__":
    main()
