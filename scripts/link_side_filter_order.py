"""The link side's regression with the filter before or after the model (docs/identification.md).

    PYTHONPATH=. python scripts/link_side_filter_order.py CONFIG LOG

On a simulated log's true states (no encoder noise) and the config's true parameters, per
joint: the RMS error of the link model (RNEA + C_link q̇) against the 10 Hz zero-phase
filtered spring torque K(θ − q), as a share of its RMS, with the model evaluated on the
filtered states (what ``identify`` did until 2026-12-17, ``link_states="filtered"``) and
with the model evaluated on the unfiltered states (five-point differences) and filtered
afterwards (what the accelerometer calibration does since 2026-12-16). The first is the
error the filter's order leaves in identification at the true parameters; 0.48 s at each end
left out. Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse

import numpy as np
import pinocchio as pin

from sea_multilink.identification.states import wideband_states, zero_phase
from sea_multilink.log import read_log
from sea_multilink.robot import SeaRobot


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("log", help="a simulated log (with the true.* columns)")
    args = ap.parse_args()
    robot = SeaRobot.from_yaml(args.config, calibrated=False)
    log = read_log(args.log, robot)
    if log.truth is None:
        raise SystemExit(f"{args.log}: no true.* columns (a simulated log is needed)")
    T, Ts = log.truth, log.Ts
    measured = zero_phase(robot.K * (T.theta - T.q), Ts, 10.0)
    data = robot.model.createData()

    def model(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        tau = [pin.rnea(robot.model, data, q[i], dq[i], ddq[i]) for i in range(len(q))]
        return np.array(tau) + robot.C_link * dq

    qf = zero_phase(T.q, Ts, 10.0)
    dqf = np.gradient(qf, Ts, axis=0)
    before = model(qf, dqf, np.gradient(dqf, Ts, axis=0))
    after = zero_phase(model(*wideband_states(T.q, log.t, Ts)), Ts, 10.0)
    edge = round(0.48 / Ts)
    keep = slice(edge, -edge)
    rms = np.sqrt(np.mean(measured[keep] ** 2, axis=0))
    print("| joint | torque RMS [N·m] | filtered states [% of RMS] | filter after the model [%] |")
    print("|---|---|---|---|")
    for j, name in enumerate(robot.joint_names):
        e1 = np.sqrt(np.mean((before - measured)[keep, j] ** 2)) / rms[j]
        e2 = np.sqrt(np.mean((after - measured)[keep, j] ** 2)) / rms[j]
        print(f"| {name} | {rms[j]:.3g} | {100 * e1:.3f} | {100 * e2:.3f} |")


if __name__ == "__main__":
    main()
