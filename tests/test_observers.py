"""External torque estimators (DE, MOB, RTOB) and the encoder-only state baselines.

Each test checks a figure that a wrong model, sign, discretisation or filter would miss:
DE against the simulator's truth, the observers against the discrete first-order low-pass
of τ_ext they should equal (on exact synthetic data, where the discretisation order is
measured, and on the simulated seven-stage run), the Cᵀ q̇ term by injecting C instead,
and the differentiation filters against scipy's own filters and frequency responses.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy import signal

from sea_multilink import InputError, SeaRobot
from sea_multilink.estimation import observers
from sea_multilink.estimation.differentiation import (
    DifferentiationFilter,
    butterworth_lowpass,
    differentiate_filter_batch,
    offline_smooth,
    savgol_window_length,
)
from sea_multilink.estimation.observers import (
    LOWPASS_METHODS,
    MomentumObserver,
    ReactionTorqueObserver,
    direct_estimate,
    direct_estimate_batch,
    lowpass_coefficients,
    observer_signals,
)

GAIN = 40.0  # [1/s] observer gain / cutoff used throughout (the config's default)
ROBOTS = ("paper_rig", "arm3")


# ---------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def robots() -> dict[str, SeaRobot]:
    return {name: SeaRobot.from_yaml(name, calibrated=False) for name in ROBOTS}


@pytest.fixture(scope="module")
def runs(rig_seven_stage, arm3_seven_stage):
    """The seven-stage run of each robot (tests/conftest.py: simulated once per session)."""
    return {"paper_rig": rig_seven_stage, "arm3": arm3_seven_stage}


def lowpass_reference(x, gain, Ts, method="foh"):
    """scipy.signal.lfilter of g/(s + g) with the observers' coefficients, per column, with
    y_0 = 0 (as r(0) = 0); ``gain`` scalar or one per column."""
    x = np.asarray(x, dtype=float)
    gains = np.broadcast_to(np.asarray(gain, dtype=float), x.shape[1:])
    y = np.empty_like(x)
    for j, g in enumerate(gains):
        alpha, b0, b1 = (float(c) for c in lowpass_coefficients(g, Ts, method))
        zi = [-b0 * x[0, j]]  # lfilter's y_0 = b0 x_0 + zi
        y[:, j], _ = signal.lfilter([b0, b1], [1.0, -alpha], x[:, j], zi=zi)
    return y


def synthetic(robot: SeaRobot, Ts: float, duration: float = 2.0):
    """Exact data: analytic q(t) (all joints moving), a smooth τ_ext(t) with τ_ext(0) = 0,
    and τ_sp from Eq. 1 through RNEA, so the only error left is the observer's."""
    n = robot.n
    t = np.arange(round(duration / Ts))[:, None] * Ts
    w = 2 * np.pi * np.array([0.7, 1.1, 1.3])[:n]  # [rad/s]
    A, ph = np.array([0.8, 0.6, 0.9])[:n], np.array([0.3, 1.0, -0.5])[:n]
    q, dq, ddq = A * np.sin(w * t + ph), A * w * np.cos(w * t + ph), -A * w**2 * np.sin(w * t + ph)
    f_ext = np.array([1.7, 0.9, 2.3])[:n]  # [Hz]
    tau_ext = np.array([1.5, -2.0, 1.0])[:n] * np.sin(2 * np.pi * f_ext * t) ** 2  # 0 at t = 0
    rnea = np.array([pin.rnea(robot.model, robot.data, q[k], dq[k], ddq[k]) for k in range(len(t))])
    tau_sp = rnea + robot.C_link * dq + tau_ext
    return q, dq, ddq, tau_sp, tau_ext


def _stage(result, i):
    t0, t1 = result.meta["stages"][i - 1]
    return (result.log.t >= t0) & (result.log.t < t1)


# ---------------------------------------------------------------------------- DE
@pytest.mark.parametrize("name", ROBOTS)
def test_direct_estimate_with_true_states_reproduces_tau_ext(name, robots, runs):
    robot, res = robots[name], runs[name]
    tr = res.log.truth
    assert np.abs(tr.tau_ext).max() > 2.0  # the run does press on the plate
    batch = direct_estimate_batch(robot, tr.q, tr.dq, tr.ddq, tr.theta)
    assert np.abs(batch - tr.tau_ext).max() < 1e-8
    out = np.empty(robot.n)
    worst = 0.0
    for k in range(0, len(tr.q), 3):
        got = direct_estimate(robot, tr.q[k], tr.dq[k], tr.ddq[k], tr.theta[k], out=out)
        assert got is out
        worst = max(worst, float(np.abs(out - tr.tau_ext[k]).max()))
    assert worst < 1e-8
    # sign convention: pressing into the plate (stage 4, hold) gives τ_ext > 0 on the joint
    j = robot.joint_names.index(res.meta["joint"])
    assert batch[_stage(res, 4), j].mean() > 1.0


# ---------------------------------------------------------------------------- MOB / RTOB
def test_lowpass_coefficients_foh_series_and_closed_form_agree():
    x = np.array([1e-3 * (1 - 1e-9), 1e-3 * (1 + 1e-9)])  # both sides of the switch
    _, b0, b1 = lowpass_coefficients(x, 1.0, "foh")
    exact = x / 2 - x**2 / 6 + x**3 / 24 - x**4 / 120 + x**5 / 720  # 1 - (1 - e^{-x})/x
    assert np.allclose(b0, exact, rtol=1e-11, atol=0)
    for method in LOWPASS_METHODS:
        alpha, b0, b1 = lowpass_coefficients(np.array([0.1, 1.0, 50.0]), 0.002, method)
        assert np.allclose((b0 + b1) / (1 - alpha), 1.0, rtol=1e-13)  # DC gain 1


@pytest.mark.parametrize("method", LOWPASS_METHODS)
def test_step_response_has_the_designed_time_constant(method, robots):
    """At rest, a torque step s on the spring is a step of τ_ext: the observers must answer
    with the first-order response of time constant 1/K_O (the FOH rule: the continuous one
    sampled, for the input ramping over the step's tick)."""
    robot = robots["paper_rig"]
    Ts, N, k0, s = robot.config.Ts, 200, 10, 2.5
    q = np.full((N, 1), 0.3)
    dq = np.zeros((N, 1))
    tau_sp = np.tile(robot.gravity_torque(q[0]), (N, 1))
    tau_sp[k0:] += s
    mob = MomentumObserver(robot, GAIN, method=method).run(q, dq, tau_sp)[:, 0]
    rtob = ReactionTorqueObserver(robot, GAIN, method=method).run(q, dq, tau_sp)[:, 0]
    assert np.abs(mob[:k0]).max() < 1e-12
    assert np.abs(rtob - mob).max() < 1e-12
    alpha = {"foh": math.exp(-GAIN * Ts), "tustin": (2 - GAIN * Ts) / (2 + GAIN * Ts)}.get(
        method, 1 - GAIN * Ts
    )
    ratio = (s - mob[k0 + 1 :]) / (s - mob[k0:-1])
    assert np.allclose(ratio[:100], alpha, rtol=1e-9, atol=0)
    if method == "foh":
        m = np.arange(N - k0)
        x = GAIN * Ts
        expected = s * (1 - (1 - math.exp(-x)) / x * np.exp(-m * x))
        assert np.abs(mob[k0:] - expected).max() < 1e-12
    assert abs(mob[-1] - s) < 1e-3 * s  # steady state: τ̂ → τ_ext


@pytest.mark.parametrize("method", LOWPASS_METHODS)
@pytest.mark.parametrize("name", ROBOTS)
def test_mob_is_the_lowpass_of_tau_ext_on_exact_data(name, method, robots):
    """Exact synthetic data: MOB = LPF(τ_ext) up to the discretisation, whose order is
    measured by halving Ts (2 for foh and tustin, 1 for euler). On the rig (constant M)
    the RTOB must do the same and give the same numbers."""
    robot = robots[name]
    errors = []
    for Ts in (0.002, 0.001):
        q, dq, _, tau_sp, tau_ext = synthetic(robot, Ts)
        ref = lowpass_reference(tau_ext, GAIN, Ts, method)
        mob = MomentumObserver(robot, GAIN, method=method, Ts=Ts).run(q, dq, tau_sp)
        errors.append(np.abs(mob - ref).max())
        if name == "paper_rig":
            rtob = ReactionTorqueObserver(robot, GAIN, method=method, Ts=Ts).run(q, dq, tau_sp)
            assert np.abs(rtob - mob).max() < 1e-10
    order = math.log2(errors[0] / errors[1])
    expected = 1.0 if method == "euler" else 2.0
    assert abs(order - expected) < 0.15, (errors, order)
    # at Ts = 2 ms: within 0.5 % of the peak τ_ext (second-order rules) or 20 % (Euler,
    # whose half-tick lag on K_O p costs 15 % on arm3's motion)
    bound = (0.2 if method == "euler" else 5e-3) * np.abs(tau_ext).max()
    assert errors[0] < bound, errors


def test_mob_needs_the_transposed_coriolis_matrix(robots, monkeypatch):
    """arm3, all joints moving: ṗ = ... + Cᵀ q̇; an observer using C q̇ instead must fail."""
    robot = robots["arm3"]
    Ts = robot.config.Ts
    q, dq, _, tau_sp, tau_ext = synthetic(robot, Ts)
    ref = lowpass_reference(tau_ext, GAIN, Ts)
    good = np.abs(MomentumObserver(robot, GAIN).run(q, dq, tau_sp) - ref).max()
    original = pin.computeCoriolisMatrix
    monkeypatch.setattr(
        observers.pin, "computeCoriolisMatrix", lambda m, d, q, v: original(m, d, q, v).T.copy()
    )
    wrong = np.abs(MomentumObserver(robot, GAIN).run(q, dq, tau_sp) - ref).max()
    assert good < 5e-3
    assert wrong > 100 * good


def test_observers_symmetrise_an_upper_triangular_crba(robots, monkeypatch):
    """Pinocchio 3's crba fills only the upper triangle of M (Pinocchio 4 both): the
    observers must give the same numbers from either."""
    robot = robots["arm3"]
    q, dq, _, tau_sp, _ = synthetic(robot, robot.config.Ts, duration=0.3)
    full = [
        cls(robot, GAIN).run(q, dq, tau_sp) for cls in (MomentumObserver, ReactionTorqueObserver)
    ]
    original = pin.crba
    monkeypatch.setattr(observers.pin, "crba", lambda m, d, q: np.triu(original(m, d, q)))
    upper = [
        cls(robot, GAIN).run(q, dq, tau_sp) for cls in (MomentumObserver, ReactionTorqueObserver)
    ]
    for a, b in zip(full, upper, strict=True):
        assert np.abs(a - b).max() < 1e-12


def test_rtob_differs_from_the_lowpass_by_the_mass_matrix_commutator(robots):
    """arm3: M(q) varies, so RTOB = LPF(τ_ext) + LPF(M q̈) - M LPF(q̈) (docstring)."""
    robot = robots["arm3"]
    Ts = robot.config.Ts
    q, dq, ddq, tau_sp, tau_ext = synthetic(robot, Ts)
    rtob = ReactionTorqueObserver(robot, GAIN).run(q, dq, tau_sp)
    M = np.array([robot.mass_matrix(x) for x in q])
    Mddq = np.einsum("kij,kj->ki", M, ddq)
    commutator = lowpass_reference(Mddq, GAIN, Ts) - np.einsum(
        "kij,kj->ki", M, lowpass_reference(ddq, GAIN, Ts)
    )
    deviation = rtob - lowpass_reference(tau_ext, GAIN, Ts)
    assert np.abs(deviation).max() > 0.5  # a real effect on this motion
    assert np.abs(deviation - commutator).max() < 1e-2 * np.abs(commutator).max()


@pytest.mark.parametrize("name", ROBOTS)
def test_observers_on_the_seven_stage_truth(name, robots, runs):
    """Simulated truth (its own first-order integration error included, which dominates
    here; the exact checks are on synthetic data above): MOB within 1 % of the peak τ_ext
    from LPF(τ_ext), exact steady state when holding on the plate; RTOB equal to MOB on the
    rig, within 1.5 % on arm3 (whose press moves the shoulder and so M(q))."""
    robot, res = robots[name], runs[name]
    tr = res.log.truth
    tau_sp = robot.K * (tr.theta - tr.q)
    scale = np.abs(tr.tau_ext).max()
    ref = lowpass_reference(tr.tau_ext, GAIN, robot.config.Ts)
    mob = MomentumObserver(robot, GAIN).run(tr.q, tr.dq, tau_sp)
    rtob = ReactionTorqueObserver(robot, GAIN).run(tr.q, tr.dq, tau_sp)
    assert np.abs(mob - ref).max() < 1e-2 * scale
    # holding on the plate (last second of stage 4, τ_ext vibrating by ±2 %): same mean
    hold = _stage(res, 4) & (res.log.t > res.meta["stages"][3][1] - 1.0)
    mean_ext = tr.tau_ext[hold].mean(axis=0)
    assert np.abs(mob[hold].mean(axis=0) - mean_ext).max() < 1e-3 * scale
    if name == "paper_rig":
        assert np.abs(rtob - mob).max() < 1e-12 * scale
    else:
        assert np.abs(rtob - ref).max() < 1.5e-2 * scale
        assert np.abs(rtob[hold].mean(axis=0) - mean_ext).max() < 1e-3 * scale


@pytest.mark.parametrize("method", LOWPASS_METHODS)
def test_rtob_equals_mob_for_one_joint_on_measured_signals(method, robots, runs):
    """The paper: "the results of MOB and RTOB are the same" (constant M, equal gains),
    whatever the inputs: here the encoders and the differentiation + filtering velocity."""
    robot, log = robots["paper_rig"], runs["paper_rig"].log
    q, dq, _ = differentiate_filter_batch(log.q, robot.config.Ts)
    tau_sp = robot.K * (log.theta - log.q)
    mob = MomentumObserver(robot, GAIN, method=method).run(q, dq, tau_sp)
    rtob = ReactionTorqueObserver(robot, GAIN, method=method).run(q, dq, tau_sp)
    assert np.abs(mob).max() > 2.0
    assert np.abs(rtob - mob).max() < 1e-11


@pytest.mark.parametrize("cls", [MomentumObserver, ReactionTorqueObserver])
def test_observers_respond_to_the_spring_torque_through_the_lowpass(cls, robots):
    """Affine in τ_sp: adding δ(t) to τ_sp adds exactly LPF(δ) to the estimate (arm3, any
    motion), i.e. τ_sp enters with the documented coefficients and sign."""
    robot = robots["arm3"]
    Ts = robot.config.Ts
    q, dq, _, tau_sp, _ = synthetic(robot, Ts, duration=0.6)
    delta = np.random.default_rng(3).normal(0.0, 1.0, tau_sp.shape)
    delta[0] = 0.0
    obs = cls(robot, [20.0, 40.0, 80.0])
    base = obs.run(q, dq, tau_sp)
    moved = obs.run(q, dq, tau_sp + delta)
    expected = lowpass_reference(delta, np.array([20.0, 40.0, 80.0]), Ts)
    assert np.abs(moved - base - expected).max() < 1e-10


def test_step_matches_run_and_reset_restarts(robots):
    robot = robots["arm3"]
    q, dq, _, tau_sp, _ = synthetic(robot, robot.config.Ts, duration=0.2)
    for cls in (MomentumObserver, ReactionTorqueObserver):
        obs = cls(robot, GAIN)
        batch = obs.run(q, dq, tau_sp)
        obs.reset()
        out = np.empty(robot.n)
        for k in range(len(q)):
            got = obs.step(q[k], dq[k], tau_sp[k], out=out)
            assert got is out
            assert np.array_equal(out, batch[k])
        assert np.array_equal(obs.tau_ext, batch[-1])
        obs.reset()
        assert np.array_equal(obs.step(q[50], dq[50], tau_sp[50]), np.zeros(robot.n))


def test_runs_over_gain_independent_signals_equal_the_ticks_on_seven_joints():
    """run (ObserverSignals built once, then a compiled recursion per gain, what the gain
    search uses) gives the numbers of step tick by tick on a 7-joint arm with a different
    gain per joint and mid-motion inputs; the signals' packed M is the crba's upper
    triangle."""
    robot = SeaRobot.from_yaml("panda", calibrated=False)
    rng = np.random.default_rng(3)
    t = np.arange(80)[:, None] * robot.config.Ts
    w, ph = rng.uniform(2.0, 9.0, robot.n), rng.uniform(0.0, 6.0, robot.n)
    q, dq = 0.6 * np.sin(w * t + ph), 0.6 * w * np.cos(w * t + ph)
    tau_sp = rng.normal(0.0, 5.0, (len(t), robot.n))
    gains = np.linspace(5.0, 80.0, robot.n)
    signals = observer_signals(robot, q, dq, tau_sp)
    n = robot.n
    M = pin.crba(robot.model, robot.new_data(), q[7])
    assert np.array_equal(signals.M_upper[7], M[np.triu_indices(n)])
    for cls in (MomentumObserver, ReactionTorqueObserver):
        obs = cls(robot, gains)
        batch = obs.run_signals(signals)
        for k in range(len(q)):
            assert np.array_equal(obs.step(q[k], dq[k], tau_sp[k]), batch[k])
        assert np.array_equal(
            obs.run_signals(signals.rows(20, 60)),
            cls(robot, gains).run(q[20:60], dq[20:60], tau_sp[20:60]),
        )


# ---------------------------------------------------------------------------- differentiation
def test_differentiation_filter_per_tick_equals_batch_and_lfilter():
    rng = np.random.default_rng(0)
    Ts, N = 0.002, 600
    t = np.arange(N)[:, None] * Ts
    q = np.sin(2 * np.pi * np.array([1.0, 3.0, 7.0]) * t) + np.cumsum(
        rng.normal(0, 1e-3, (N, 3)), axis=0
    )
    q = np.round(q / 1e-4) * 1e-4  # an encoder
    filt = DifferentiationFilter(Ts, 25.0, 3)
    out = (np.empty(3), np.empty(3), np.empty(3))
    rows = []
    for k in range(N):
        qk, dqk, ddqk = filt.step(q[k], out=out)
        rows.append((qk.copy(), dqk.copy(), ddqk.copy()))
    per_tick = [np.array([r[i] for r in rows]) for i in range(3)]
    batch = differentiate_filter_batch(q, Ts, 25.0)
    assert np.array_equal(per_tick[0], q)
    for got, want in zip(per_tick[1:], batch[1:], strict=True):
        assert np.abs(got - want).max() < 1e-12 * np.abs(want).max()
    # and the batch is the documented cascade of scipy filters
    b, a = signal.butter(2, 25.0, fs=1 / Ts)
    v = signal.lfilter(b, a, np.diff(q, axis=0, prepend=q[:1]) / Ts, axis=0)
    assert np.abs(batch[1] - v).max() < 1e-12 * np.abs(v).max()
    filt.reset()
    assert np.array_equal(filt.step(q[5])[1], np.zeros(3))


def test_differentiation_filter_phase_lag_is_the_butterworths():
    """A sampled sinusoid: in steady state q̇ is the sinusoid times D(z) H(z), with D the
    backward difference and H the Butterworth (scipy.signal.freqz), and q̈ times D² H²."""
    Ts, f, cutoff, N = 0.002, 6.0, 25.0, 2000
    w = 2 * np.pi * f
    t = np.arange(N) * Ts
    q = np.sin(w * t)[:, None]
    _, dq, ddq = differentiate_filter_batch(q, Ts, cutoff)
    b, a = butterworth_lowpass(cutoff, Ts)
    _, H = signal.freqz(b, a, worN=[f], fs=1 / Ts)
    D = (1 - np.exp(-1j * w * Ts)) / Ts
    steady = t > 0.5
    for y, G in ((dq[:, 0], D * H[0]), (ddq[:, 0], (D * H[0]) ** 2)):
        basis = np.column_stack([np.sin(w * t), np.cos(w * t)])[steady]
        (c_sin, c_cos), *_ = np.linalg.lstsq(basis, y[steady], rcond=None)
        response = c_sin + 1j * c_cos  # y = Im(response e^{jωt})
        assert abs(response - G) < 1e-6 * abs(G)
    lag = -np.angle(H[0])  # the Butterworth's own lag at 6 Hz: about 20 degrees
    assert 0.3 < lag < 0.4


def test_online_filter_delays_and_offline_smooth_does_not(robots, runs):
    """Figure 15 on the rig's encoder: "differentiation + filtering" lags the true q̇ by the
    Butterworth's group delay plus half a tick; "offline smooth" is not delayed."""
    robot, res = robots["paper_rig"], runs["paper_rig"]
    Ts, true_dq = robot.config.Ts, res.log.truth.dq[:, 0]
    _, dq_online, _ = differentiate_filter_batch(res.log.q, Ts)
    _, dq_offline, _ = offline_smooth(res.log.q, Ts)
    b, a = butterworth_lowpass(25.0, Ts)
    _, gd = signal.group_delay((b, a), w=[1.0], fs=1 / Ts)
    predicted = float(gd[0]) + 0.5  # [ticks]

    def best_shift(y, shifts):
        errs = [np.sqrt(np.mean((y[100 + s : -100 + s] - true_dq[100:-100]) ** 2)) for s in shifts]
        return shifts[int(np.argmin(errs))]

    assert best_shift(dq_online[:, 0], list(range(0, 12))) == round(predicted)
    assert best_shift(dq_offline[:, 0], list(range(-6, 7))) == 0


def test_offline_smooth_is_exact_on_a_cubic_and_has_no_lag():
    Ts, N = 0.002, 400
    t = np.arange(N) * Ts
    c = np.array([0.2, -1.0, 3.0, -2.5])  # q = c0 + c1 t + c2 t² + c3 t³
    q = np.column_stack([np.polyval(c[::-1], t), np.polyval(-c[::-1], t)])
    d1 = c[1] + 2 * c[2] * t + 3 * c[3] * t**2
    d2 = 2 * c[2] + 6 * c[3] * t
    qs, dqs, ddqs = offline_smooth(q, Ts)
    inner = slice(30, -30)
    assert np.abs(qs[inner] - q[inner]).max() < 1e-12
    assert np.abs(dqs[inner, 0] - d1[inner]).max() < 1e-9
    assert np.abs(ddqs[inner, 0] - d2[inner]).max() < 1e-6
    assert np.abs(ddqs[inner, 1] + d2[inner]).max() < 1e-6
    # sinusoid: the fitted phase of q̇ is the true one (symmetric, zero-phase filter)
    w = 2 * np.pi * 4.0
    _, dqs, _ = offline_smooth(np.sin(w * t)[:, None], Ts)
    basis = np.column_stack([np.sin(w * t), np.cos(w * t)])[inner]
    (c_sin, c_cos), *_ = np.linalg.lstsq(basis, dqs[inner, 0], rcond=None)
    assert abs(math.atan2(c_sin, c_cos)) < 1e-9  # q̇ = A ω cos(ωt): no sine part
    assert abs(math.hypot(c_sin, c_cos) / w - 1) < 0.01  # and under 1 % amplitude loss
    assert savgol_window_length(0.05, Ts) == 25


# ---------------------------------------------------------------------------- input checks
def test_inputs_are_checked(robots):
    rig, arm3 = robots["paper_rig"], robots["arm3"]
    z1, z3 = np.zeros(1), np.zeros(3)
    bad = [
        lambda: MomentumObserver(rig, 0.0),
        lambda: MomentumObserver(rig, -5.0),
        lambda: MomentumObserver(rig, float("nan")),
        lambda: MomentumObserver(arm3, [1.0, 2.0]),
        lambda: ReactionTorqueObserver(rig, 40.0, method="rk4"),  # type: ignore[arg-type]
        lambda: ReactionTorqueObserver(rig, 2000.0, method="euler"),  # gain·Ts = 4: unstable
        lambda: MomentumObserver(arm3, GAIN).step(z1, z3, z3),
        lambda: MomentumObserver(arm3, GAIN).step(z3, np.array([0.0, np.nan, 0.0]), z3),
        lambda: ReactionTorqueObserver(arm3, GAIN).step(z3, z3, [0.0, np.inf, 0.0]),
        lambda: MomentumObserver(arm3, GAIN).step(z3, z3, z3, out=np.zeros(3, np.float32)),
        lambda: MomentumObserver(arm3, GAIN).run(np.zeros((5, 3)), np.zeros((4, 3)), z3),
        lambda: direct_estimate(arm3, z3, z3, z1, z3),
        lambda: direct_estimate(arm3, z3, z3, z3, [0.0, 0.0, np.nan]),
        lambda: direct_estimate(arm3, z3, z3, z3, z3, out=np.zeros(2)),
        lambda: direct_estimate_batch(arm3, np.zeros((5, 3)), np.zeros((5, 3)), z3, z3),
        lambda: direct_estimate_batch(rig, np.full((4, 1), np.nan), *[np.zeros((4, 1))] * 3),
        lambda: DifferentiationFilter(0.0),
        lambda: DifferentiationFilter(0.002, 250.0),  # at Nyquist
        lambda: DifferentiationFilter(0.002, -1.0),
        lambda: DifferentiationFilter(0.002, 25.0, 0),
        lambda: DifferentiationFilter(0.002, 25.0, 3).step(z1),
        lambda: DifferentiationFilter(0.002, 25.0, 3).step([0.0, np.nan, 0.0]),
        lambda: differentiate_filter_batch(np.zeros(100), 0.002),
        lambda: differentiate_filter_batch(np.full((100, 2), np.nan), 0.002),
        lambda: offline_smooth(np.r_[np.zeros(50), np.nan, np.zeros(49)][:, None], 0.002),
        lambda: offline_smooth(np.zeros((20, 1)), 0.002),  # shorter than the 25-sample window
        lambda: offline_smooth(np.zeros((100, 1)), 0.002, window_s=0.004),
        lambda: offline_smooth(np.zeros((100, 1)), 0.002, polyorder=1),
    ]
    for i, call in enumerate(bad):
        with pytest.raises(InputError):
            call()
            pytest.fail(f"case {i} did not raise")
    with pytest.raises(InputError, match="fewer than the Savitzky"):
        offline_smooth(np.zeros((20, 1)), 0.002)
    with pytest.raises(InputError, match="non-finite value nan at row 50"):
        offline_smooth(np.r_[np.zeros(50), np.nan, np.zeros(49)][:, None], 0.002)
