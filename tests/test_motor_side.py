"""Motor side (Eq. 7) on a motor that sticks: the known J_m, f_v, f_c recovered within their
standard errors over several noise seeds, and the rows the stick margin leaves out."""

from __future__ import annotations

import numpy as np
import pytest

from sea_multilink.experiments.identification_runs import run_excitation
from sea_multilink.identification import edges
from sea_multilink.identification.excitation import optimize_excitation
from sea_multilink.identification.motor_dynamics import (
    DEFAULT_MIN_SPEED,
    fit_motor,
    sliding_samples,
    stick_margin,
)
from sea_multilink.identification.states import id_states
from sea_multilink.robot import SeaRobot
from sea_multilink.sim.simulator import SimulationResult

SEEDS = (21, 22, 23, 24)


@pytest.fixture(scope="module")
def rig() -> SeaRobot:
    return SeaRobot.from_yaml("paper_rig", calibrated=False)


@pytest.fixture(scope="module")
def rig_runs(rig: SeaRobot) -> list[SimulationResult]:
    """One excitation, simulated with four seeds of the sensor noise (about 1 s each)."""
    exc = optimize_excitation(rig, maxiter=5, seed=0)
    return [run_excitation(rig, exc.scenario(), seed=s) for s in SEEDS]


def test_a_sticking_motor_is_recovered_within_two_standard_errors(
    rig: SeaRobot, rig_runs: list[SimulationResult]
) -> None:
    """The rig's motor (f_c = 3.6 N·m) sticks at its reversals: the simulator's implicit
    Coulomb law holds it at exactly zero speed. Without the stick margin (``stick_margin_s=
    0``) the filter carried the stuck friction into the neighbouring samples: on these four
    seeds J_m came out 1.2-1.4 % low, f_v 1.8-1.9 % high and f_c 1.1 % low (on the benchmark's
    excitation 3.5 and 4.2 standard errors for f_v and f_c on every seed;
    docs/identification.md, "Stuck motors")."""
    truth = np.array([rig.J_m[0], rig.f_v[0], rig.f_c[0]])
    z, err = [], []
    for r in rig_runs:
        stuck = np.mean(r.dtheta[:, 0] == 0.0)
        assert stuck > 0.01, stuck  # the case under test: the motor sticks
        S = id_states(r.log, encoder_steps=(rig.link_encoder_step, rig.motor_encoder_step))
        m = fit_motor(S, rig.K, 0, joint="joint", Ts=r.log.Ts)
        assert m.n_near_slow > 0 and m.stick_margin_s == pytest.approx(stick_margin(10.0))
        z.append((m.fit.value - truth) / m.fit.std_error)
        err.append(m.fit.value / truth - 1)
    z_all, err_all = np.array(z), np.array(err)
    assert np.all(np.abs(err_all) < 0.005), err_all  # before: f_v +2.3 %, f_c -1.5 %
    assert np.all(np.abs(z_all) < 3.0), z_all
    assert np.mean(np.abs(z_all) < 2.0) >= 0.75, z_all  # 2σ: 95 % of a calibrated SE


def test_the_stick_margin_leaves_out_the_rows_near_a_slow_tick(
    rig: SeaRobot, rig_runs: list[SimulationResult]
) -> None:
    """Brute force against :func:`sliding_samples`: a row is 'near' iff it is not slow and a
    tick of the log slower than min_speed lies within the margin, the filter's settling
    time to 1 % (0.19 s at 10 Hz); the log's ticks, those left out as edges too."""
    log = rig_runs[0].log
    S = id_states(log)
    margin = stick_margin(S.cutoff)
    assert margin == pytest.approx(edges.settling_time(10.0, 4, 1e-2))
    assert 0.18 < margin < 0.2
    slow, near = sliding_samples(S, 0, DEFAULT_MIN_SPEED)
    t_slow = log.t[np.abs(S.dtheta_log[:, 0]) < DEFAULT_MIN_SPEED]
    brute = np.array([np.any(np.abs(t_slow - t) <= margin + 1e-9) for t in S.t]) & ~slow
    np.testing.assert_array_equal(near, brute)
    assert np.array_equal(slow, np.abs(S.dtheta[:, 0]) < DEFAULT_MIN_SPEED)
    none_slow, none_near = sliding_samples(S, 0, 0.0)  # nothing slower than 0
    assert not none_slow.any() and not none_near.any()
