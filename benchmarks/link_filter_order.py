"""The link regressor before or after the filter (docs/identification.md, "The link regressor
after the filter"; issue 11).

    PYTHONPATH=. python benchmarks/link_filter_order.py [NAME ...]
        (default: paper_rig arm3 panda iiwa_workspace_sea; a few minutes on one core)

Per robot: an optimised excitation (seed 0) and a second one for validation (seed 1),
simulated with the config's noise (seeds 1, 2); ``identify_dynamics`` with the link regressor
Y(q, q̇, q̈) evaluated on the zero-phase *filtered* states ("filtered", version 0.1) and on
the unfiltered five-point-difference states with its columns filtered afterwards like the
torque ("wideband"). Per joint, on the validation log's true states (``true.q/dq/ddq``,
0.48 s at each end left out): the RMS of the identified model's link torque minus the true
model's (the config's parameters), as a share of the true torque's RMS ("parameter error");
and the validation error against the true spring torque (``link_vs_truth``). The same
with the encoders' true angles (no quantisation) and the config's K ("exact encoders"): what
is left of the parameter error there is the filter's order alone. The time of each
``identify_dynamics`` call beside a Pinocchio anchor (``computeJointTorqueRegressor`` at every
tick of the training log) timed in the same run. Not a test: nothing is asserted.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from sea_multilink.experiments.identification_runs import run_excitation
from sea_multilink.identification import link_dynamics as ld
from sea_multilink.identification.excitation import optimize_excitation
from sea_multilink.identification.pipeline import identify_dynamics
from sea_multilink.identification.states import id_states
from sea_multilink.robot import SeaRobot

ARMS = Path(__file__).resolve().parents[1] / "tests" / "data" / "arms"
ROBOTS = ("paper_rig", "arm3", "panda", "iiwa_workspace_sea")


def config(name: str) -> str | Path:
    path = ARMS / f"{name}.yaml"
    return path if path.exists() else name


def table(name: str, maxiter: int = 5) -> None:
    robot = SeaRobot.from_yaml(config(name), calibrated=False)
    e1 = optimize_excitation(robot, maxiter=maxiter, seed=0)
    e2 = optimize_excitation(robot, maxiter=maxiter, seed=1)
    L1 = run_excitation(robot, e1.scenario(), seed=1).log
    L2 = run_excitation(robot, e2.scenario(), seed=2).log
    T = L2.truth
    assert T is not None
    edge = round(0.48 / L2.Ts)
    keep = slice(edge, -edge)
    true_tau = ld.predict_link_torque(robot, ld.nominal_parameters(robot), T.q, T.dq, T.ddq)[keep]
    rms_true = np.sqrt(np.mean(true_tau**2, axis=0))
    data = robot.new_data()
    t0 = time.perf_counter()
    for k in range(L1.n_ticks):
        pin.computeJointTorqueRegressor(robot.model, data, L1.q[k], L1.q[k], L1.q[k])
    anchor = time.perf_counter() - t0
    # the states alone: the filtered states, and with the wideband regressor's columns filtered
    steps = (robot.link_encoder_step, robot.motor_encoder_step)
    t0 = time.perf_counter()
    id_states(L1, encoder_steps=steps)
    t_states = time.perf_counter() - t0
    t0 = time.perf_counter()
    S = id_states(L1, encoder_steps=steps, link_regressor=ld.regressor_function(robot))
    t_wide = time.perf_counter() - t0
    assert S.Y_link is not None
    n_cols = int(np.count_nonzero(np.any(S.Y_link != 0.0, axis=0)))
    # the encoders' true angles (no quantisation) and the config's K: what is left of the
    # parameter error is the filter's order alone
    exact = (
        replace(L1, q=L1.truth.q, theta=L1.truth.theta),  # type: ignore[union-attr]
        replace(L2, q=T.q, theta=T.theta),
    )
    out = {}
    for data_kind, (A, B), kw in (
        ("encoders", (L1, L2), {}),
        ("exact", exact, {"dynamic_stiffness": False}),
    ):
        for states in ("filtered", "wideband"):
            t0 = time.perf_counter()
            res = identify_dynamics(robot, A, validate=B, link_states=states, **kw)
            dt = time.perf_counter() - t0
            x = np.asarray(res.link_parameters)
            tau = ld.predict_link_torque(robot, x, T.q, T.dq, T.ddq)[keep]
            err = np.sqrt(np.mean((tau - true_tau) ** 2, axis=0)) / rms_true
            vt = [res.validation[j]["link_vs_truth"]["relative_rms"] for j in robot.joint_names]
            out[data_kind, states] = (err, np.array(vt), dt)
    print(
        f"\n{name}: {L1.duration:.0f} s training, {L2.duration:.0f} s validation; identify "
        f"{out['encoders', 'filtered'][2]:.2f} s (filtered), "
        f"{out['encoders', 'wideband'][2]:.2f} s (wideband); anchor: Pinocchio's regressor "
        f"at the {L1.n_ticks} training ticks {anchor:.2f} s; id_states {t_states:.2f} s, with "
        f"the wideband regressor ({n_cols} nonzero columns filtered) {t_wide:.2f} s"
    )
    print(
        "| joint | true torque RMS [N·m] | parameter error, filtered | wideband | "
        "validation vs true τ_sp, filtered | wideband | exact encoders: parameter error, "
        "filtered | wideband |"
    )
    print("|---|---|---|---|---|---|---|---|")
    f, w = out["encoders", "filtered"], out["encoders", "wideband"]
    fe, we = out["exact", "filtered"], out["exact", "wideband"]
    for j, jn in enumerate(robot.joint_names):
        print(
            f"| {jn} | {rms_true[j]:.3g} | {100 * f[0][j]:.3f} % | {100 * w[0][j]:.3f} % | "
            f"{100 * f[1][j]:.3f} % | {100 * w[1][j]:.3f} % | {100 * fe[0][j]:.4f} % | "
            f"{100 * we[0][j]:.4f} % |"
        )


if __name__ == "__main__":
    start = time.perf_counter()
    for name in sys.argv[1:] or ROBOTS:
        table(name)
    print(f"\n({time.perf_counter() - start:.0f} s)")
