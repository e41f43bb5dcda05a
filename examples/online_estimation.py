"""Run the estimator inside a control loop, tick by tick, as a real-time controller would.

    python examples/online_estimation.py

The paper's rig presses into its spring plate (the seven-stage scenario); a controller wraps the
position PD and calls ``OnlineEstimator.step`` every tick with the same measurement it gets,
so the estimate is available to the control law in the same tick. Prints the largest error of
the direct estimate of τ_ext (Eq. 9) against the simulator's truth.
"""

from __future__ import annotations

import numpy as np

from sea_multilink import SeaRobot
from sea_multilink.control import MotorPositionPD
from sea_multilink.estimation.estimator import OnlineEstimator
from sea_multilink.experiments.scenarios import seven_stage
from sea_multilink.measurement import Measurement
from sea_multilink.sim import Simulator


def main() -> float:
    robot = SeaRobot.from_yaml("paper_rig")
    scenario = seven_stage(robot)
    estimator = OnlineEstimator(robot)
    position_loop = MotorPositionPD(robot, scenario.reference)
    tau_de = []

    def controller(meas: Measurement) -> np.ndarray:
        est = estimator.step(meas)  # q̂, q̇̂, q̈̂ and τ̂_ext by DE, MOB and RTOB, this tick
        tau_de.append(est.tau_de.copy())  # the arrays are reused: copy to keep
        return position_loop(meas)

    sim = Simulator(robot)
    sim.reset(q0=scenario.q0)
    result = sim.run(controller, scenario.duration)
    assert result.log.truth is not None
    error = np.abs(np.array(tau_de) - result.log.truth.tau_ext).max()
    print(f"{len(tau_de)} ticks; largest |DE - true tau_ext| = {error:.3f} N·m")
    return float(error)


if __name__ == "__main__":
    main()
