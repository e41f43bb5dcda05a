"""Control: pole placement of the implemented loop, DOB robustness, closed-loop force steps
on the rig and arm3 with the simulated sensors, bump-free switching."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from conftest import rig_table4
from scipy import signal

from sea_multilink.control import resonance_ratio as rr
from sea_multilink.control.analysis import linear_loop, step_response
from sea_multilink.control.force import ForceController, ForceControlSettings
from sea_multilink.control.position import BumplessTransfer
from sea_multilink.errors import InputError
from sea_multilink.estimation.estimator import OnlineEstimator
from sea_multilink.experiments.force_step import ForceStepRun, held_deflections, run_force_step
from sea_multilink.robot import SeaRobot

_T4 = rig_table4()  # Table 4 from its one home, the paper_rig config and URDF
K, J_LINK = _T4["K"], _T4["J_link"]
#: the rig's loop: plate stiffness k r² (the config's plate, touched 0.5 m from the axis)
RIG = dict(K=K, J_link=J_LINK, J_m=_T4["J_m"], K_env=1120.0 * 0.5**2)


@functools.cache
def _rig() -> SeaRobot:
    return SeaRobot.from_yaml("paper_rig", calibrated=False)


@functools.cache
def _run(name: str = "paper_rig", friction: float = 1.0, **settings: object) -> ForceStepRun:
    robot = _rig() if name == "paper_rig" else SeaRobot.from_yaml(name, calibrated=False)
    s = ForceControlSettings(**settings)  # type: ignore[arg-type]
    return run_force_step(robot, settings=s, friction_scale=friction)


def test_paper_gains():
    g = rr.design([K], [J_LINK], [RIG["K_env"]])
    w = np.sqrt(K / J_LINK)
    np.testing.assert_allclose(g.omega_link, w)
    np.testing.assert_allclose(g.K_P, w**2 / K)
    np.testing.assert_allclose(g.K_D, 4 * w)
    np.testing.assert_allclose(g.K_r, 5 / J_LINK)
    np.testing.assert_allclose(g.K_q, 0.0, atol=1e-12)
    np.testing.assert_allclose(rr.characteristic_polynomial(K, J_LINK, g), np.poly([-w] * 4))


def _plant_poles(poles_design=rr.PAPER_POLES, Ts=2e-5):
    """Poles of the implemented loop (analysis.linear_loop steps the controller's functions).

    With the DOB left out (the paper's ideal torque source) and the design K_env exact,
    the filter states are decoupled from the plant (checked), so the loop's poles are the
    eigenvalues of the plant block."""
    loop = linear_loop(**RIG, Ts=Ts, poles=poles_design, dob=False)
    A = loop.A
    assert np.abs(A[:4, 4:6]).max() == 0.0  # the plant does not see the (unused) DOB
    assert np.abs(A[6, :4]).max() < 1e-12  # the filter of τ_dis's rest is not driven
    z = np.linalg.eigvals(A[:4, :4])
    return np.log(z.astype(complex)) / Ts, loop.omega_link


def test_implemented_loop_has_the_designed_poles():
    """The four poles of the loop as implemented equal -ω_link (Eq. 29).

    Tolerance: a 4-fold root is ill-conditioned; a relative perturbation ε of the
    polynomial's coefficients (here the discretisation, O(ω Ts)) moves the roots by about
    ω ε^(1/4). So the polynomial is compared coefficient by coefficient (error O(ε)), the
    roots' geometric mean and centroid (also O(ε)) tightly, each root loosely, and the
    error must shrink with Ts (convergence to Eq. 28, not a coincidence)."""
    p, w = _plant_poles()
    ref = np.poly([-w] * 4)
    coeff_err = np.abs(np.poly(p).real / ref - 1.0).max()
    assert coeff_err < 0.02
    assert abs(np.prod(np.abs(p)) ** 0.25 / w - 1.0) < 0.005
    assert abs(p.real.mean() / -w - 1.0) < 0.01
    assert np.abs(p + w).max() < w * (4 * coeff_err) ** 0.25 + 0.05 * w
    p10, _ = _plant_poles(Ts=2e-4)
    assert np.abs(np.poly(p10).real / ref - 1.0).max() > 2 * coeff_err


def test_other_pole_location():
    p, w = _plant_poles(poles_design=(0.7, 0.7, 0.7, 0.7))
    ref = np.poly([-0.7 * w] * 4)
    assert np.abs(np.poly(p).real / ref - 1.0).max() < 0.02
    g = rr.design([K], [J_LINK], [RIG["K_env"]], (0.7,) * 4)
    assert g.K_q[0] != 0.0  # the fourth gain (link velocity) is needed off -ω_link


def test_loop_at_the_rig_rate_responds_like_the_design():
    """At Ts = 2 ms with the DOB, the implemented loop's step response stays within 3 % of
    the step of (s + ω)⁴'s and does not overshoot."""
    loop = linear_loop(**RIG, Ts=0.002)
    y = step_response(loop, 750)
    w = loop.omega_link
    t = np.arange(y.size) * 0.002
    _, y_ref = signal.step(([w**4], np.poly([-w] * 4)), T=t)
    assert np.abs(y - y_ref).max() < 0.03
    assert y.max() < 1.005
    assert np.all(np.abs(loop.all_poles.real) > 0) and np.all(np.abs(np.exp(
        loop.all_poles * 0.002)) < 1)  # fmt: skip


def test_design_rejects_bad_input():
    with pytest.raises(InputError, match="poles"):
        rr.design([280.0], [0.39], [280.0], (1.0, 1.0, -1.0, 1.0))
    with pytest.raises(InputError, match="K_env"):
        rr.design([280.0], [0.39], [0.0])
    with pytest.raises(InputError, match="kind"):
        ForceControlSettings(kind="pid")
    robot, zero = _rig(), lambda t: np.zeros(1)
    with pytest.raises(InputError, match="tau_ref"):
        ForceController(
            robot,
            zero,
            lambda t: np.zeros(2),
            lambda t: np.ones(1, bool),
            [280.0],
            OnlineEstimator(robot),
        )


def test_rr_comp_meets_the_spec_on_the_rig():
    """Resonance ratio + compensation, simulated sensors, plate K_env = 280 N·m/rad:
    overshoot <= 2 %, steady-state error <= 1 % of the step, no sustained oscillation."""
    m = _run().metrics
    assert m.overshoot <= 2.0
    assert m.steady_state_error <= 1.0
    assert m.settling_time < 1.0
    assert m.oscillation < 0.005 * 5.0  # < 0.5 % of the step, half peak-to-peak
    assert m.switch_jump < 1.0  # bump-free: 5-tick means across the switches [N·m]


def test_plain_pd_overshoots_and_vibrates():
    pd, good = _run(kind="pd").metrics, _run().metrics
    assert pd.overshoot > 20.0
    assert pd.oscillation > 10 * good.oscillation
    assert pd.settling_time > 2 * good.settling_time


def _spring_tracking_rms(run: ForceStepRun, after: float) -> float:
    """RMS of K(θ - q) - g(q) (truth) minus τ_d from ``after`` [s] past the step to the end
    of the force phase [N·m]."""
    robot, sc, log = _rig(), run.scenario, run.result.log
    tr = log.truth
    assert tr is not None
    k = (log.t >= sc.t_step + after) & (log.t < sc.t_release)
    j = sc.joint
    g = np.array([robot.gravity_torque(q)[j] for q in tr.q[k]])
    e = robot.K[j] * (tr.theta[k, j] - tr.q[k, j]) - g - (sc.preload + sc.step)
    return float(np.sqrt(np.mean(e**2)))


def test_dob_makes_the_loop_insensitive_to_motor_friction():
    """A 50 % motor friction error changes the spring-torque tracking error, with the DOB,
    by less than 10 % of what it changes it by without (nominal friction feed-forward):
    over the whole step (transient included) and over the tracking after it (from 0.5 s)."""

    def change(after: float, **kw: object) -> float:
        return abs(
            _spring_tracking_rms(_run(friction=1.5, **kw), after)
            - _spring_tracking_rms(_run(**kw), after)
        )

    assert change(0.0) < 0.1 * change(0.0, dob=False)
    assert change(0.5) < 0.1 * change(0.5, dob=False)


def test_bumpless_transfer_is_continuous():
    bt = BumplessTransfer(2, time_constant=0.05)
    first, second = np.array([10.0, 1.0]), np.array([-5.0, 2.0])
    out = bt.select(0.0, np.array([False, False]), first, second).copy()
    np.testing.assert_allclose(out, first)
    at = bt.select(0.002, np.array([True, False]), first, second).copy()
    np.testing.assert_allclose(at, first)  # the new loop starts from the old torque
    later = bt.select(0.5, np.array([True, False]), first, second)
    np.testing.assert_allclose(later, [-5.0 + 15.0 * np.exp(-0.498 / 0.05), 1.0])
    with pytest.raises(InputError):
        BumplessTransfer(1, time_constant=0.0)


def test_arm3_force_step_on_one_joint_while_the_others_hold():
    """arm3: the shoulder presses the plate under force control (poles at 0.7 ω_link, see
    docs/control.md), base yaw and elbow hold their pose under position control."""
    run = _run("arm3", poles=(0.7, 0.7, 0.7, 0.7))
    m = run.metrics
    assert run.scenario.joint == 1
    assert m.overshoot <= 2.0
    assert m.steady_state_error <= 1.0
    assert m.max_other_position_error < 0.02  # [rad], with the contact loading them
    # the held joints moved as the statics of their hold say: the motor PD in series with the
    # spring, Δq = -Δτ_sp (1/K_p + 1/K), less what the motor's Coulomb friction holds (before and
    # after, ±2 f_c/K_p: on arm3's elbow 0.0147 predicted, 0.0133 moved, band 0.0023)
    held = held_deflections(run, SeaRobot.from_yaml("arm3", calibrated=False))
    assert [h.joint for h in held] and 1 not in [h.joint for h in held]
    top = held[0]
    assert abs(top.moved) > 1e-3 and abs(top.spring_torque_change) > 0.1
    assert np.sign(top.predicted) == np.sign(top.moved)
    assert abs(top.moved - top.predicted) <= top.friction_band < 0.2 * abs(top.moved)


def test_cli_figure_18(tmp_path, capsys):
    """``control --figure`` runs pd, rr and rr+comp on one step and draws Figure 18."""
    from sea_multilink.cli import main

    stem = tmp_path / "fig18"
    assert main(["control", "paper_rig", "--figure", str(stem)]) == 0
    out = capsys.readouterr().out
    assert "| pd |" in out and "| rr+comp |" in out
    assert stem.with_suffix(".png").stat().st_size > 10_000 and stem.with_suffix(".pdf").is_file()


def test_a_force_step_beyond_the_torque_limit_is_refused_before_anything_runs(
    tmp_path, capsys
) -> None:
    """`control arm3 --step 1000` ran the design and half its table before a loop analysis
    error; the step's torque (1000.5 N·m against the shoulder's 60) is refused first."""
    from sea_multilink.cli import main

    out = tmp_path / "step.csv"
    assert main(["control", "arm3", "--step", "1000", "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert "1000.5 N·m" in captured.err and "torque_limit 60 N·m" in captured.err
    assert "joints[1].torque_limit" in captured.err
    assert "design:" not in captured.out and not out.exists()
