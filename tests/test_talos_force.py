"""Force control on an arm we did not design: the Talos left arm as ``sea-multilink init``
configures it (tests/data/arms/talos_sea.yaml, docs/control.md "The Talos left arm").

Its torque step misses the bars in the simulation (3.20 % overshoot, 0.21 N·m residual at the
designed 0.9 ω_link) while the linearised step does not overshoot: what the step response of
the linearisation leaves out is the sensors. The force joint's 17-bit link encoder on a
12000 N·m/rad spring resolves K Δq = 0.575 N·m, 11.5 % of the step. These tests check the
linearised loop's sensor-noise propagation against an independent computation and against
the simulation, and that the prescription the design derives from it (one more bit) meets the
bars in the simulation.
"""

from __future__ import annotations

import dataclasses
import types
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import solve_discrete_lyapunov

from sea_multilink.cli import control as cli_control
from sea_multilink.cli import main as cli_main
from sea_multilink.control.force import ForceControlSettings
from sea_multilink.experiments.force_step import (
    force_step_scenario,
    run_force_step,
)
from sea_multilink.experiments.loop_analysis import (
    NOISE_BOUND,
    PoleDesign,
    SensorLimit,
    linearise_force_step,
    noise_channels,
    sensor_limit,
    with_encoder_bits,
)
from sea_multilink.robot import SeaRobot

TALOS = Path(__file__).parent / "data" / "arms" / "talos_sea.yaml"
#: The poles the design gives the Talos arm (the fastest rung that meets every condition but
#: the sensor-noise bound, which none meets).
DESIGNED = ForceControlSettings(poles=(0.9, 0.9, 0.9, 0.9))


@pytest.fixture(scope="module")
def talos() -> SeaRobot:
    return SeaRobot.from_yaml(TALOS)


@pytest.fixture(scope="module")
def joint(talos: SeaRobot) -> int:
    return force_step_scenario(talos).joint


@pytest.fixture(scope="module")
def lin17(talos: SeaRobot):  # type: ignore[no-untyped-def]
    return linearise_force_step(talos, settings=DESIGNED)


def _hold_sigma(run) -> float:  # type: ignore[no-untyped-def]
    """σ [N·m] of the true τ_ext of the force joint over the last 0.5 s of the hold."""
    sc, log = run.scenario, run.result.log
    last = (log.t >= sc.t_release - 0.5) & (log.t < sc.t_release)
    return float(np.std(log.truth.tau_ext[last, sc.joint]))


def test_noise_variances_sum_to_the_state_covariance_and_to_a_monte_carlo(lin17, joint):
    """Σ_i σ_i² w_iᵀ Q w_i (the output Lyapunov equation) equals cᵀ P c with P the state
    covariance (the state Lyapunov equation), and a simulation of the linear loop driven by
    white noise of those σ gives the same σ (10 %)."""
    var = lin17.noise_variances(joint)
    Wn = lin17.W * lin17.noise_std
    P = solve_discrete_lyapunov(lin17.A, Wn @ Wn.T)
    c = lin17.C[joint]
    assert float(var.sum()) == pytest.approx(float(c @ P @ c), rel=1e-8)
    rng = np.random.default_rng(0)
    x = np.zeros(lin17.A.shape[0])
    y = np.empty(60000)
    for k in range(y.size):
        x = lin17.A @ x + Wn @ rng.standard_normal(Wn.shape[1])
        y[k] = c @ x
    assert float(np.std(y[2000:])) == pytest.approx(lin17.noise_rms(joint), rel=0.1)


def test_the_force_joints_link_encoder_dominates_the_talos_residual(talos, lin17, joint):
    var = lin17.noise_variances(joint)
    names = noise_channels(talos)
    assert names[int(np.argmax(var))] == "link encoder of arm_left_2_joint"
    assert var.max() / var.sum() > 0.5
    assert lin17.noise_rms(joint) > NOISE_BOUND * abs(force_step_scenario(talos).step)


def test_the_linearised_sensor_residual_agrees_with_the_simulation_on_talos(talos, lin17, joint):
    """Coulomb friction, which the linearisation leaves out, set to zero in the simulated plant.
    With a 24-bit link encoder on the force joint the residual is the accelerometers' white
    noise, the linearisation's own model: within 25 % (measured 0.0038 against 0.0044 N·m).
    With its 17-bit encoder the quantiser's error is not white (the link crosses few levels at
    rest): the simulation shows 1.7 times the linearised σ (0.093 against 0.055 N·m)."""
    fine = with_encoder_bits(talos, "link", 24, [joint])
    lin24 = linearise_force_step(fine, settings=DESIGNED)
    run24 = run_force_step(fine, settings=DESIGNED, seed=0, friction_scale=0.0)
    assert _hold_sigma(run24) == pytest.approx(lin24.noise_rms(joint), rel=0.25)
    run17 = run_force_step(talos, settings=DESIGNED, seed=0, friction_scale=0.0)
    ratio = _hold_sigma(run17) / lin17.noise_rms(joint)
    assert 1.0 < ratio < 2.5
    assert lin24.noise_rms(joint) < 0.2 * lin17.noise_rms(joint)


def test_the_encoder_the_design_prescribes_lowers_the_simulated_residual(talos, lin17, joint):
    """sensor_limit names the force joint's link encoder and one more bit (18, on every joint's
    link encoder) as the fewest that bring the linearised σ within the bound. In the simulation
    (seed 0) 18 bits on every joint bring the hold's σ from 0.085 to 0.051 N·m and the
    overshoot from 3.63 to 2.22 %, steady-state error within 1 %; 18 bits on the force joint
    alone leave more (0.061 N·m), which the linearised σ cannot tell apart: the held joints'
    17-bit quantisers matter beyond their white-noise share. The settling bars are not met
    (1.62 s: the residual's peaks reach the 2 % band; seed 1: 1.27 %, 1.78 s). Until
    2026-12-17 this test asserted that 18 bits meet every bar, on seed 0 alone (1.56 %,
    0.22 s), which seeds 1-3 did not (2.07-3.61 %, 0.84-1.94 s, then as now: docs/control.md)."""
    step = force_step_scenario(talos).step

    def relinearise(believed: SeaRobot, sim: SeaRobot):  # type: ignore[no-untyped-def]
        return linearise_force_step(believed, settings=DESIGNED, plant=sim)

    limit = sensor_limit(lin17, joint, step, relinearise, talos, talos)
    assert limit.channel == "link encoder of arm_left_2_joint"
    assert limit.bits == 17 and limit.bits_needed == 18
    assert limit.resolution == pytest.approx(12000.0 * 2 * np.pi / 2**17)
    assert limit.sigma > NOISE_BOUND * 100 >= limit.sigma_needed
    run17 = run_force_step(talos, settings=DESIGNED, seed=0)
    run18 = run_force_step(with_encoder_bits(talos, "link", 18), settings=DESIGNED, seed=0)
    m17, m18 = run17.metrics, run18.metrics
    assert _hold_sigma(run18) < 0.7 * _hold_sigma(run17)
    assert m18.overshoot < m17.overshoot and m18.steady_state_error <= 1.0
    only = run_force_step(with_encoder_bits(talos, "link", 18, [joint]), settings=DESIGNED, seed=0)
    assert _hold_sigma(only) > 1.1 * _hold_sigma(run18)


def test_a_design_that_no_rung_makes_quiet_says_so_and_names_the_sensor():
    limit = SensorLimit("link encoder of j2", 0.69, 1.10, 0.575, 11.5, 17, 18, 0.61)
    design = PoleDesign((0.9,) * 4, ((0.9, -16.5, 0, 0.0, 0.12, 1.10),), quiet=False, limit=limit)
    text = design.describe(("j2",))
    assert "WARNING: NO pole location keeps the sensor-driven residual" in text
    assert "link encoder of j2" in text and "18 bits" in text and "0.575 N·m" in text
    assert "WARNING" not in dataclasses.replace(design, quiet=True).describe(("j2",))


def test_control_exits_1_when_rr_comp_misses_the_bars(monkeypatch, capsys):
    """A stable, settled step that overshoots by more than the bar fails the command, and the
    line names the bar missed apart from the one met (it listed both as missed)."""
    metrics = types.SimpleNamespace(
        overshoot=3.2, steady_state_error=0.68, settling_time=1.96, oscillation=0.2,
        as_dict=lambda: {},
    )  # fmt: skip
    run = types.SimpleNamespace(metrics=metrics, result=types.SimpleNamespace(meta={}))
    monkeypatch.setattr(cli_control, "_case", lambda *a, **k: ("| row |", run, False, ""))
    assert cli_main(["control", "paper_rig", "--poles", "1", "1", "1", "1"]) == 1
    out = capsys.readouterr().out
    assert (
        "FAILED: rr+comp missed the step's bars: overshoot 3.20 % (max 2); within its bar: "
        "steady-state error 0.68 % (max 1)"
    ) in out


def test_the_design_prefers_a_quiet_rung_and_otherwise_says_which_sensor(monkeypatch):
    """design_poles' decision with stub linearisations (the real ones are above): a rung that
    meets every condition but the noise bound is passed over for a slower quiet one; when no
    rung is quiet, the fastest that meets the rest is kept, not quiet, with the SensorLimit of
    that rung."""
    from sea_multilink.experiments import loop_analysis as la

    robot = SeaRobot.from_yaml("paper_rig")
    step = abs(force_step_scenario(robot).step)

    def stub(sigmas):  # type: ignore[no-untyped-def]
        def linearise(robot, *, settings, env_scale=1.0, **kw):  # type: ignore[no-untyped-def]
            p = settings.poles[0]
            return types.SimpleNamespace(
                dominant_pole=complex(-10.0, 0.0), dominant_joint=0,
                step_overshoot=lambda j: 0.0,
                noise_rms=lambda j, p=p: sigmas.get(p, 0.001) * step, locked=(),
                peak_speeds=lambda step_: (np.zeros(robot.n), np.zeros(robot.n)),
            )  # fmt: skip

        return linearise

    monkeypatch.setattr(la, "linearise_force_step", stub({1.0: 0.02, 0.9: 0.005}))
    design = la.design_poles(robot)
    assert design.poles == (0.9,) * 4 and design.quiet and design.limit is None
    assert [t[0] for t in design.tried] == [1.0, 0.9]
    assert design.tried[0][5] == pytest.approx(2.0)

    seen = {}

    def limit(lin, joint, step_, relinearise, believed, plant):  # type: ignore[no-untyped-def]
        seen["sigma"] = lin.noise_rms(joint) / step_
        return SensorLimit("link encoder of joint", 1.0, 2.0, 0.1, 2.0, 16, 17, 0.5)

    monkeypatch.setattr(la, "sensor_limit", limit)
    monkeypatch.setattr(la, "linearise_force_step", stub(dict.fromkeys(la.POLE_LADDER, 0.02)))
    design = la.design_poles(robot)
    assert design.poles == (1.0,) * 4 and design.robust and not design.quiet
    assert design.limit is not None and seen["sigma"] == pytest.approx(0.02)
    assert len(design.tried) == len(la.POLE_LADDER)


def test_run_names_the_sensor_limit_instead_of_slower_poles(monkeypatch, tmp_path):
    """The main job's failure line: with a design whose residual a sensor sets, it says the
    sensors limit it (with the design's SensorLimit) instead of advising slower poles."""
    from sea_multilink.experiments import main_job

    limit = SensorLimit("link encoder of joint", 0.69, 1.10, 0.575, 11.5, 17, 18, 0.61)
    design = PoleDesign((0.9,) * 4, ((0.9, -16.5, 0, 0.0, 0.12, 1.10),), quiet=False, limit=limit)
    metrics = types.SimpleNamespace(
        overshoot=3.2, steady_state_error=0.68, settling_time=1.96, oscillation=0.2
    )
    runs = {k: types.SimpleNamespace(metrics=metrics) for k in ("pd", "rr", "rr+comp")}
    monkeypatch.setattr(main_job, "design_poles", lambda *a, **k: design)
    monkeypatch.setattr(main_job, "compare_controllers", lambda *a, **k: runs)
    monkeypatch.setattr(main_job, "force_step_series", lambda runs: ())
    monkeypatch.setattr(main_job, "plot_force_steps", lambda *a: None)
    monkeypatch.setattr(main_job, "save_figure", lambda *a, **k: [])
    failures: list[str] = []
    main_job.run_control(SeaRobot.from_yaml("paper_rig"), tmp_path, failures=failures)
    assert len(failures) == 1
    assert "The sensors limit it, not the poles" in failures[0] and "18 bits" in failures[0]
    assert "try slower poles" not in failures[0]
