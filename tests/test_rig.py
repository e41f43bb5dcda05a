"""The rig path: wire format, drivers, the runner's safety and timing, and rig-sim as a real
separate process on 127.0.0.1 (docs/rig.md)."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
import yaml
from rig_process import ROOT, RigSim
from udp_proxy import Proxy

from sea_multilink.cli import main
from sea_multilink.config import bundled_config_path
from sea_multilink.errors import InputError, RigConnectionError
from sea_multilink.estimation.estimates_file import read_estimates
from sea_multilink.estimation.estimator import ONLINE_FIELDS, OnlineEstimator, estimate_log
from sea_multilink.experiments.force_step import force_step_estimator
from sea_multilink.experiments.plans import ExperimentPlan, plan
from sea_multilink.log import read_log, read_meta, write_log
from sea_multilink.measurement import Measurement
from sea_multilink.rig import timing
from sea_multilink.rig.driver import DeviceDescription, Driver
from sea_multilink.rig.protocol import COMMAND, MEASUREMENT, START, WireFormat, parse_address
from sea_multilink.rig.runner import COMPLETED, RunnerSettings, run_experiment, side_path
from sea_multilink.rig.safety import SafetyGuard, SafetyLimits
from sea_multilink.rig.sim_driver import SimDriver
from sea_multilink.rig.sim_server import SimServer
from sea_multilink.rig.stream_log import partial_path
from sea_multilink.rig.udp_driver import UdpDriver
from sea_multilink.robot import SeaRobot
from sea_multilink.sim import Simulator
from sea_multilink.viz import missing_viz

RIG_S = 2.6  # [s] of the seven-stage run: rest, approach, contact and the start of the press
# a generous watchdog: the test machine is shared, a process may wait for a CPU for a while
FAST = RunnerSettings(realtime=False, max_duration=RIG_S, watchdog=2.0)


@pytest.fixture(scope="module")
def robot() -> SeaRobot:
    return SeaRobot.from_yaml("paper_rig")


@pytest.fixture(scope="module")
def plant() -> SeaRobot:
    """The simulated rig: the nominal robot (rig-sim simulates it too)."""
    return SeaRobot.from_yaml("paper_rig", calibrated=False)


@pytest.fixture(scope="module")
def seven(robot: SeaRobot) -> ExperimentPlan:
    return plan(robot, "seven-stage")


@pytest.fixture(scope="module")
def reference(robot: SeaRobot, plant: SeaRobot, seven: ExperimentPlan):  # type: ignore[no-untyped-def]
    """The in-process simulation of the same run (Simulator.run + estimate_log)."""
    sim = Simulator(plant, contacts=True)
    sim.reset(q0=seven.q0)
    result = sim.run(seven.make_controller(), RIG_S)
    return result, estimate_log(robot, result.log)


@pytest.fixture(scope="module")
def rig_sim():  # type: ignore[no-untyped-def]
    """rig-sim in strict lockstep (it waits up to 5 s for each command before holding)."""
    server = RigSim("paper_rig", "--experiment", "seven-stage", "--command-timeout", "5")
    yield server
    server.kill()


@pytest.fixture(scope="module")
def rig_sim_holding():  # type: ignore[no-untyped-def]
    """rig-sim as a device with its own clock: it holds the last command after 20 ms without
    one (the drop test), and is killed by the watchdog test (the last to use it)."""
    server = RigSim("paper_rig", "--experiment", "seven-stage")
    yield server
    server.kill()


# ----------------------------------------------------------------------------- wire format
def _meas(n: int, ns: int, rng: np.random.Generator) -> Measurement:
    acc = rng.normal(0, 10, (ns, 3))
    acc[0] = np.nan
    ref = rng.normal(0, 5, n)
    ref[-1] = np.nan
    return Measurement(0.25, rng.normal(size=n), rng.normal(size=n), acc, ref)


def test_wire_round_trip_and_quantisation() -> None:
    rng = np.random.default_rng(0)
    w = WireFormat(3, 2)
    m = _meas(3, 2, rng)
    p = w.decode(w.measurement(42, 250_000_000, m))
    assert not isinstance(p, str) and (p.kind, p.seq, p.t_ns) == (MEASUREMENT, 42, 250_000_000)
    out = DeviceDescription(("a", "b", "c"), ("s0", "s1"), (), 0.002, (1.0, 1.0))
    got = out.empty_measurement()
    w.read_measurement(p, got)
    assert got.t == 0.25
    np.testing.assert_array_equal(got.q, m.q)  # encoders travel as float64
    np.testing.assert_array_equal(got.theta, m.theta)
    assert np.isnan(got.acc[0]).all() and np.isnan(got.tau_ext_ref[-1])
    # float32: relative error at most 2^-24
    assert np.all(np.abs(got.acc[1] - m.acc[1]) <= 2**-24 * np.abs(m.acc[1]))
    assert np.all(np.abs(got.tau_ext_ref[:2] - m.tau_ext_ref[:2]) <= 2**-24 * 5 * 10)
    c = w.decode(w.command(42, 7, np.array([1.5, -2.0, 0.1])))
    assert not isinstance(c, str) and c.kind == COMMAND
    np.testing.assert_allclose(w.read_command(c), [1.5, -2.0, 0.1], rtol=2**-24)


def test_wire_layout_is_the_documented_one() -> None:
    """Field offsets of docs/rig.md, read back with struct and zlib independently."""
    n, ns = 2, 3
    w = WireFormat(n, ns)
    m = _meas(n, ns, np.random.default_rng(2))
    d = w.measurement(7, 123, m)
    assert len(d) == 32 + 20 * n + 12 * ns == w.sizes[MEASUREMENT]
    assert struct.unpack_from("<2sBBBBHIQ", d) == (b"SE", 1, 1, n, ns, 0, 7, 123)
    assert struct.unpack_from(f"<{n}d", d, 20) == tuple(m.q)
    assert struct.unpack_from(f"<{n}d", d, 20 + 8 * n) == tuple(m.theta)
    acc = struct.unpack_from(f"<{3 * ns}f", d, 20 + 16 * n)
    np.testing.assert_allclose(acc[3:], m.acc[1:].ravel(), rtol=1e-7)
    assert struct.unpack_from("<I", d, 20 + 16 * n + 12 * ns)[0] == 0b110  # sensor 0: none
    ref_at = 24 + 16 * n + 12 * ns
    assert struct.unpack_from(f"<{n}f", d, ref_at)[0] == np.float32(m.tau_ext_ref[0])
    assert struct.unpack_from("<I", d, ref_at + 4 * n)[0] == 0b01  # joint 1: none
    assert struct.unpack_from("<I", d, len(d) - 4)[0] == zlib.crc32(d[:-4])
    c = w.command(7, 123, np.array([1.0, -2.0]))
    assert len(c) == 24 + 4 * n and struct.unpack_from("<2f", c, 20) == (1.0, -2.0)
    assert struct.unpack_from("<I", c, len(c) - 4)[0] == zlib.crc32(c[:-4])
    assert len(w.control(START)) == 24


def test_wire_rejects_bad_datagrams() -> None:
    w = WireFormat(1, 1)
    good = w.measurement(1, 2, _meas(1, 1, np.random.default_rng(1)))
    assert not isinstance(w.decode(good), str)
    assert w.decode(good[:-1]) == "length"
    assert w.decode(good + b"\0") == "length"
    assert w.decode(b"SE") == "length"
    flipped = bytearray(good)
    flipped[30] ^= 0x01
    assert w.decode(bytes(flipped)) == "checksum"
    old = bytearray(good)
    old[2] = 99  # version
    assert w.decode(bytes(old)) == "version"
    assert w.decode(b"XX" + good[2:]) == "version"
    # another device's shape with a valid checksum and a length that fits its kind
    other = WireFormat(2, 0).control(START)
    assert w.decode(other) == "shape"
    with pytest.raises(InputError, match=r"1\.\.32 joints"):
        WireFormat(40, 1)
    assert parse_address("udp://127.0.0.1:9870") == ("127.0.0.1", 9870)
    with pytest.raises(InputError, match="udp://HOST:PORT"):
        parse_address("udp://127.0.0.1:x")


# ----------------------------------------------------------------------------- in-process
def test_sim_driver_equals_simulator_run(robot: SeaRobot, plant: SeaRobot, seven: ExperimentPlan,
                                         tmp_path: Path, reference) -> None:  # type: ignore[no-untyped-def]  # fmt: skip
    result, est_ref = reference
    drv = SimDriver(plant, seven.q0, contacts=True)
    assert isinstance(drv, Driver)
    run = run_experiment(robot, drv, seven, tmp_path / "log.csv", FAST)
    assert run.completed and run.ticks == result.log.n_ticks
    log = read_log(run.log, robot)
    np.testing.assert_array_equal(log.q, result.log.q)
    np.testing.assert_array_equal(log.theta, result.log.theta)
    np.testing.assert_array_equal(log.acc, result.log.acc)
    np.testing.assert_array_equal(log.tau_m, result.tau_m_applied)  # the command sent
    est = read_estimates(run.estimates, robot.joint_names)  # type: ignore[arg-type]
    for key in ("q", "ddq", "tau_de", "tau_mob", "tau_rtob"):
        np.testing.assert_array_equal(est[key], est_ref[key], err_msg=key)
    # the offline smoothing of the same encoder record (one Savitzky-Golay; rounding only)
    np.testing.assert_allclose(est["ddq_smooth"], est_ref["ddq_smooth"], rtol=1e-9, atol=1e-9)
    assert not partial_path(run.log).exists()
    meta = read_meta(run.log)
    assert meta is not None and meta["stop_reason"] == COMPLETED and meta["source"] == "rig"
    assert side_path(run.log, "timing").exists()


def test_the_rig_force_step_reads_its_encoders_with_the_live_rules(robot: SeaRobot) -> None:
    """The rig's force step gates a glitching link-encoder sample (the live-data rules of
    inputs/gating.py on its estimator), the simulated force step's estimator does not (its
    measurements may be noise-free by construction): 12 ticks of a parabola, which the glitch
    rule's extrapolation continues exactly, one sample 10 x GLITCH_COUNTS off."""
    from sea_multilink.inputs.gating import GLITCH_COUNTS

    def gated(est: OnlineEstimator) -> list[bool]:
        Ts, step = robot.config.Ts, float(robot.link_encoder_step[0])
        hits = []
        for k in range(12):
            t = k * Ts
            q = 0.2 + 0.3 * t - 4.0 * t**2 + (10 * GLITCH_COUNTS * step if k == 6 else 0.0)
            meas = Measurement(
                t, np.array([q]), np.array([q]), np.zeros((1, 3)), np.full(1, np.nan)
            )
            est.gate.apply(meas)
            hits.append(bool(est.gate.q_gated[0]))
        return hits

    assert gated(plan(robot, "force-step").make_estimator()) == [k == 6 for k in range(12)]  # type: ignore[misc]
    assert not any(gated(force_step_estimator(robot)))


def test_force_step_runs_one_estimator(robot: SeaRobot, plant: SeaRobot, tmp_path: Path) -> None:
    """The force-step controller reads the estimator the runner records: one filter stepped
    once per tick (not the controller's and the runner's), and the same commands as the
    simulator's run of the same controller with its own estimator."""
    base = plan(robot, "force-step")
    stepped: list[OnlineEstimator] = []

    def counted() -> OnlineEstimator:
        est = base.make_estimator()  # type: ignore[misc]
        step = est.step

        def count(meas: Measurement):  # type: ignore[no-untyped-def]
            stepped.append(est)
            return step(meas)

        est.step = count  # type: ignore[method-assign]
        return est

    exp = dataclasses.replace(base, make_estimator=counted)
    settings = RunnerSettings(realtime=False, max_duration=0.4, watchdog=2.0)
    run = run_experiment(robot, SimDriver(plant, exp.q0, contacts=True), exp,
                         tmp_path / "log.csv", settings)  # fmt: skip
    assert run.completed and run.ticks == 200
    in_loop = [e for e in stepped if e is stepped[-1]]
    assert len(in_loop) == 200  # one step per tick of the one estimator the loop built
    log = read_log(run.log, robot)
    est = read_estimates(run.estimates, robot.joint_names)  # type: ignore[arg-type]
    offline = estimate_log(robot, log, force_step_estimator(robot).settings)
    for key in ("q", "ddq", "tau_de", "tau_mob"):
        np.testing.assert_array_equal(est[key], offline[key], err_msg=key)
    sim = Simulator(plant, contacts=True)
    sim.reset(q0=exp.q0)
    result = sim.run(base.make_controller(), 0.4)
    np.testing.assert_array_equal(log.tau_m, result.tau_m_applied)


@pytest.mark.parametrize("name", ["force-step", "calibration", "excitation"])
def test_every_experiment_runs_through_the_cli(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run.csv"
    rc = main(["rig", "run", "paper_rig", "--driver", "sim", "--experiment", name,
               "--out", str(out), "--fast", "--duration", "0.3"])  # fmt: skip
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "150 ticks; stop: completed" in text and "deadline misses" in text
    meta = read_meta(out)
    assert meta is not None and meta["experiment"] == name and meta["ticks"] == 150
    assert read_log(out, SeaRobot.from_yaml("paper_rig")).n_ticks == 150


def test_a_run_never_replaces_an_earlier_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The same `rig run` twice: the second refuses (exit 2) and leaves the first run's files
    as they were; so does a partial log an interrupted run left; --force replaces on purpose."""
    out = tmp_path / "run.csv"
    cmd = ["rig", "run", "paper_rig", "--driver", "sim", "--experiment", "force-step",
           "--out", str(out), "--fast", "--duration", "0.1"]  # fmt: skip
    assert main(cmd) == 0
    before = {f: f.read_bytes() for f in tmp_path.iterdir()}
    assert len(before) == 5  # log, its metadata, timing, estimates and their metadata
    capsys.readouterr()
    assert main(cmd) == 2
    err = capsys.readouterr().err
    assert f"{out}: a rig run never replaces the files of an earlier one" in err
    assert f"{out}, {out.with_suffix('.meta.json')}" in err and "--force" in err
    assert {f: f.read_bytes() for f in tmp_path.iterdir()} == before

    crashed = tmp_path / "crashed.csv"
    partial = partial_path(crashed)
    partial.write_text("t,q.joint\n0.0,0.1\n")
    assert main([*cmd[:-4], str(crashed), *cmd[-3:]]) == 2
    assert f"{partial} is what an interrupted run left" in capsys.readouterr().err
    assert partial.read_text() == "t,q.joint\n0.0,0.1\n" and not crashed.exists()

    assert main([*cmd, "--force"]) == 0
    assert read_log(out, SeaRobot.from_yaml("paper_rig")).n_ticks == 50


class ScriptedDriver:
    """Replays measurements (one per read), records every command."""

    def __init__(self, robot: SeaRobot, measurements: list[Measurement]):
        self.description = DeviceDescription.of(robot)
        self.measurements = measurements
        self.commands: list[np.ndarray] = []
        self.closed = False
        self._k = 0

    def open(self) -> None:
        self._k = 0

    def read(self, timeout: float) -> Measurement | None:
        if self._k >= len(self.measurements):
            time.sleep(timeout)
            return None
        self._k += 1
        return self.measurements[self._k - 1]

    def write(self, tau_m: np.ndarray) -> None:
        self.commands.append(np.array(tau_m, float))

    def close(self) -> None:
        self.closed = True

    def counters(self) -> dict[str, int]:
        return {"reads": self._k}


def _rest(robot: SeaRobot, q0: np.ndarray, k: int) -> Measurement:
    g = robot.gravity(q0) if hasattr(robot, "gravity") else np.zeros(robot.n)
    theta = q0 + g / robot.K
    return Measurement(k * robot.config.Ts, q0.copy(), theta, np.full((1, 3), np.nan),
                       np.full(robot.n, np.nan))  # fmt: skip


@pytest.mark.parametrize(
    ("fault", "reason"),
    [
        ("joint", "joint limit"),
        ("deflection", "spring deflection"),
        ("nan_q", "no finite sample for 0.0120 s"),
        ("acc_range", "over range"),
        ("acc_inf", "over range"),
        ("silence", "watchdog"),
        ("time_back", "went back"),
    ],
)
def test_guards_stop_with_zero_torque(robot: SeaRobot, seven: ExperimentPlan, tmp_path: Path,
                                      fault: str, reason: str) -> None:  # fmt: skip
    ms = [_rest(robot, seven.q0, k) for k in range(30)]
    bad = ms[20]
    if fault == "joint":
        bad.q[:] = robot.q_upper + 0.1
        bad.theta[:] = bad.q
    elif fault == "deflection":
        bad.theta[:] = bad.q + 2.0 * robot.torque_limit / robot.K
    elif fault == "nan_q":  # six in a row: one more than the guard lets through
        for m in ms[15:21]:
            m.q[:] = np.nan
    elif fault == "acc_range":
        bad.acc[0] = [robot.config.accelerometers[0].range * 1.5, 0.0, 9.8]
    elif fault == "acc_inf":
        bad.acc[0] = [np.inf, 0.0, 9.8]
    elif fault == "time_back":
        bad.t = ms[10].t
    else:
        del ms[20:]
    drv = ScriptedDriver(robot, ms)
    run = run_experiment(robot, drv, seven, tmp_path / "log.csv",
                         RunnerSettings(realtime=False, watchdog=0.05))  # fmt: skip
    assert reason in run.stop_reason and not run.completed
    assert run.ticks == 20 and drv.closed
    np.testing.assert_array_equal(drv.commands[-1], np.zeros(robot.n))
    assert read_log(run.log, robot).n_ticks == 20  # every tick before the fault, finalised


def test_commands_clipped_and_non_finite_stops(robot: SeaRobot, seven: ExperimentPlan,
                                               tmp_path: Path) -> None:  # fmt: skip
    def wild(meas: Measurement) -> np.ndarray:  # far too much, then NaN from tick 9
        return np.full(robot.n, 1e3 if meas.t < 8.5 * robot.config.Ts else np.nan)

    exp = ExperimentPlan("seven-stage", seven.q0, True, 1.0, lambda: wild)
    drv = ScriptedDriver(robot, [_rest(robot, seven.q0, k) for k in range(30)])
    settings = RunnerSettings(realtime=False, torque_limit=(5.0,))
    run = run_experiment(robot, drv, exp, tmp_path / "log.csv", settings)
    assert "controller returned" in run.stop_reason
    sent = np.array(drv.commands)
    np.testing.assert_array_equal(sent[:9], 5.0)  # clipped to the lower of the two limits
    np.testing.assert_array_equal(sent[-1], 0.0)
    assert run.counters["clipped_ticks"] == 9


def test_start_pose_checked(robot: SeaRobot, seven: ExperimentPlan, tmp_path: Path) -> None:
    drv = ScriptedDriver(robot, [_rest(robot, seven.q0 + 0.3, k) for k in range(5)])
    run = run_experiment(robot, drv, seven, tmp_path / "log.csv", FAST)
    assert run.stop_reason.startswith("start pose") and drv.commands[-1].tolist() == [0.0]
    assert run.ticks == 0


def test_guard_first_pass_never_passes_a_fault(robot: SeaRobot, seven: ExperimentPlan) -> None:
    """The plain-float first pass says "fine" exactly when the numpy checks find nothing,
    over random faults: NaN, ±inf, joint limits, deflection, sensor ranges (also an infinite
    limit: a joint without limits, a joint without torque sensor), but for a non-finite
    encoder sample, which the numpy pass lets through (a stretch of them stops: safety.py)."""
    rng = np.random.default_rng(3)
    lim = SafetyLimits.of(robot)
    unlimited = SafetyLimits(np.full(robot.n, -np.inf), np.full(robot.n, np.inf),
                             lim.max_deflection, lim.torque_limit, lim.acc_range,
                             np.full(robot.n, np.inf))  # fmt: skip
    values = [np.nan, np.inf, -np.inf, 0.0, 1.0, -1.0]
    decided = {True: 0, False: 0}
    for limits in (lim, unlimited):
        guard = SafetyGuard(robot, limits)
        for _ in range(3000):
            m = _rest(robot, seven.q0, 0)
            m.acc[:] = rng.normal(0, 10, m.acc.shape)
            m.tau_ext_ref[:] = rng.normal(0, 10, robot.n)
            for arr, scale in ((m.q, 3.0), (m.theta, 0.2), (m.acc, 50.0), (m.tau_ext_ref, 30.0)):
                if rng.random() < 0.3:  # a fault in this array: a special value or a large one
                    flat = arr.reshape(-1)
                    i = rng.integers(flat.size)
                    flat[i] = values[rng.integers(len(values))] if rng.random() < 0.5 else (
                        flat[i] + rng.normal(0, scale))  # fmt: skip
            fine = guard.plainly_fine(m)
            passed = guard.check_measurement(m) is None
            assert passed == _numpy_check(guard, m)
            # "fine" decides; "look closer" that passes: a missing encoder sample (no stretch
            # here: every measurement is at t = 0), which the numpy pass lets through
            skipped = not (np.isfinite(m.q).all() and np.isfinite(m.theta).all())
            assert fine == passed or (passed and skipped)
            decided[fine] += 1
    assert min(decided.values()) > 500  # both outcomes seen often


def _numpy_check(guard: SafetyGuard, m: Measurement) -> bool:
    """The numpy pass alone (check_measurement without the first pass): True = fine."""
    fast = guard.plainly_fine
    try:
        guard.plainly_fine = lambda meas: False  # type: ignore[method-assign]
        return guard.check_measurement(m) is None
    finally:
        guard.plainly_fine = fast  # type: ignore[method-assign]


def test_deadlines_are_absolute(monkeypatch: pytest.MonkeyPatch) -> None:
    """A tick that overran by 1.5 ms sleeps only to its absolute deadline (no drift), and a
    tick past its deadline does not sleep at all."""
    now = {"ns": 0}
    slept: list[float] = []
    monkeypatch.setattr(timing.time, "perf_counter_ns", lambda: now["ns"])

    def fake_sleep(s: float) -> None:
        slept.append(s)
        now["ns"] += round(s * 1e9)

    monkeypatch.setattr(timing.time, "sleep", fake_sleep)
    clock = timing.DeadlineClock(0.002)
    clock.start()
    for k in range(1, 6):
        now["ns"] += 1_500_000  # the tick's work: 1.5 ms
        assert clock.sleep_until(k) == k * 2_000_000
    np.testing.assert_allclose(slept, [0.0005] * 5)
    now["ns"] += 5_000_000  # a 5 ms overrun: ticks 6 and 7 are late, no sleep
    slept.clear()
    clock.sleep_until(6)
    clock.sleep_until(7)
    assert slept == []


def test_realtime_setup_reports_refusal() -> None:
    notes = timing.realtime_setup(10, {0})
    assert any("SCHED_FIFO" in n for n in notes) and any("CPU affinity" in n for n in notes)
    if any("refused" in n for n in notes if "SCHED_FIFO" in n):
        assert any("CAP_SYS_NICE" in n for n in notes)
    else:  # we are allowed: give it back
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    os.sched_setaffinity(0, range(os.cpu_count() or 1))


def test_no_device_is_a_clear_error(robot: SeaRobot, seven: ExperimentPlan, tmp_path: Path) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # free, and nobody listens once closed
    drv = UdpDriver(DeviceDescription.of(robot), f"udp://127.0.0.1:{port}", start_timeout=0.5)
    with pytest.raises(RigConnectionError, match=f"udp://127.0.0.1:{port}.*rig-sim"):
        run_experiment(robot, drv, seven, tmp_path / "log.csv", FAST)
    meta = read_meta(tmp_path / "log.csv")
    assert meta is not None and meta["stop_reason"].startswith("error: RigConnectionError")


# ----------------------------------------------------------------------------- the device side
def test_sim_server_drops_bad_commands(robot: SeaRobot) -> None:
    server = SimServer(robot, command_timeout=5.0, idle_timeout=5.0)
    thread = threading.Thread(target=server.serve_forever, args=(lambda s: None,), daemon=True)
    thread.start()
    w = WireFormat(robot.n, len(robot.sensor_names))
    host = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    host.bind(("127.0.0.1", 0))
    other.bind(("127.0.0.1", 0))
    host.settimeout(30)
    dev = ("127.0.0.1", server.port)
    try:
        host.sendto(w.control(START), dev)
        first = w.decode(host.recvfrom(2048)[0])
        assert not isinstance(first, str) and first.seq == 0
        big = w.command(0, 0, np.array([30.0]))
        bad = bytearray(big)
        bad[-1] ^= 0xFF
        host.sendto(bytes(bad), dev)  # checksum
        host.sendto(w.command(5, 0, np.array([30.0])), dev)  # another tick
        other.sendto(big, dev)  # another peer
        host.sendto(w.command(0, 0, np.array([np.nan])), dev)  # not finite
        host.sendto(w.command(0, 0, np.array([1.25])), dev)  # the good one
        nxt = w.decode(host.recvfrom(2048)[0])
        assert not isinstance(nxt, str) and nxt.seq == 1
        assert server.counts["dropped"] == 4 and server.counts["commands"] == 1
        np.testing.assert_array_equal(server.driver.applied, [1.25])
    finally:
        host.close()
        other.close()
        server.close()
        thread.join(timeout=5)


# ----------------------------------------------------------------------------- over UDP
def test_udp_seven_stage_matches_in_process(robot: SeaRobot, seven: ExperimentPlan, rig_sim,
                                            reference, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]  # fmt: skip
    result, est_ref = reference
    drv = UdpDriver(DeviceDescription.of(robot), rig_sim.address, start_timeout=60)
    run = run_experiment(robot, drv, seven, tmp_path / "log.csv", FAST)
    assert run.completed, run.stop_reason
    c = run.counters
    assert c["accepted"] == result.log.n_ticks + 1 and c["lost"] == 0 and c["device_held"] == 0
    log = read_log(run.log, robot)
    ref = result.log
    np.testing.assert_array_equal(log.q, ref.q)  # float64 on the wire
    np.testing.assert_array_equal(log.theta, ref.theta)
    np.testing.assert_array_equal(np.isnan(log.acc), np.isnan(ref.acc))
    ok = np.isfinite(ref.acc)
    assert np.all(np.abs(log.acc[ok] - ref.acc[ok]) <= 2**-24 * np.abs(ref.acc[ok]))
    # the command goes back as float32: the plant sees τ_m within 2^-24 relative
    np.testing.assert_allclose(log.tau_m, result.tau_m_applied, rtol=1e-6, atol=1e-9)
    est = read_estimates(run.estimates, robot.joint_names)  # type: ignore[arg-type]
    # estimates within what float32 sensors and commands can move them (far below noise:
    # DE's noise here is ~0.1 N·m)
    np.testing.assert_allclose(est["q"], est_ref["q"], atol=1e-6)
    np.testing.assert_allclose(est["tau_de"], est_ref["tau_de"], atol=1e-3)
    np.testing.assert_allclose(est["ddq"], est_ref["ddq"], atol=1e-2)
    np.testing.assert_allclose(est["tau_mob"], est_ref["tau_mob"], atol=1e-3)
    assert np.abs(ref.truth.tau_ext).max() > 1.0  # the run reached the press  # type: ignore[union-attr]


def test_udp_survives_drops_reordering_and_garbage(robot: SeaRobot, seven: ExperimentPlan,
                                                   rig_sim_holding, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]  # fmt: skip
    device = rig_sim_holding
    proxy = Proxy(
        ("127.0.0.1", device.port),
        drop=lambda d, i: i > 50 and i % 97 == (0 if d == "up" else 40),
        hold=lambda i: i > 50 and i % 131 == 7,
    )
    intruder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    intruder.bind(("127.0.0.1", 0))
    drv = UdpDriver(DeviceDescription.of(robot), proxy.address, start_timeout=60)
    injected = {"done": False}

    def inject() -> None:  # garbage from the device's own address and from elsewhere
        while proxy.last_down is None or proxy.counts["down"] < 300:
            time.sleep(0.01)
        good = proxy.last_down
        bad = bytearray(good)
        bad[25] ^= 0x10
        proxy.to_host(bytes(bad))  # checksum
        proxy.to_host(good[:-3])  # length
        proxy.to_host(good[:2] + b"\x07" + good[3:])  # version
        proxy.to_host(good)  # a replay: out of sequence
        intruder.sendto(good, drv.local_address)  # another peer
        injected["done"] = True

    thread = threading.Thread(target=inject, daemon=True)
    thread.start()
    try:
        run = run_experiment(robot, drv, seven, tmp_path / "log.csv", FAST)
    finally:
        proxy.close()
        intruder.close()
    assert run.completed, run.stop_reason
    assert injected["done"]
    c = run.counters
    assert c["dropped_checksum"] == 1 and c["dropped_length"] == 1
    assert c["dropped_version"] == 1 and c["dropped_peer"] == 1
    assert proxy.counts["held"] >= 2 and proxy.counts["dropped"] >= 4
    assert c["dropped_sequence"] >= 1 + proxy.counts["held"] - 1  # late packets and the replay
    assert c["lost"] >= 2 and c["device_held"] >= 2  # dropped commands were held
    # a lost tick has its row: the command the device held, every measurement cell empty
    log = read_log(run.log, robot)
    ticks = np.rint(log.t / robot.config.Ts).astype(int)
    np.testing.assert_array_equal(ticks, np.arange(round(RIG_S / robot.config.Ts)))
    lost = np.isnan(log.q[:, 0])
    assert lost.sum() == c["lost"] and not lost[0]
    assert np.isnan(log.theta[lost]).all() and np.isnan(log.acc[lost]).all()
    k = np.flatnonzero(lost)
    np.testing.assert_array_equal(log.tau_m[k], log.tau_m[k - 1])  # held (no lost pairs here)
    # the online estimates: predicted through the lost ticks, no τ_ext there (θ unknown)
    online = read_estimates(run.estimates, robot.joint_names)  # type: ignore[arg-type]
    assert len(online.t) == log.n_ticks and np.isfinite(online["q"]).all()
    np.testing.assert_array_equal(np.isnan(online["tau_de"][:, 0]), lost)
    # "estimate recomputes a crashed run's estimates": the same numbers offline
    offline = estimate_log(robot, log)
    for _, attr in ONLINE_FIELDS:
        np.testing.assert_allclose(offline[attr], online[attr], rtol=0, atol=1e-12, err_msg=attr)
    # the format before 2026-12-16 (no row for a lost tick): the spacing of k·Ts is read as
    # k - 1 ticks without a measurement, and estimated as the runner did
    old = read_log(write_log(tmp_path / "old.csv", log._take(~lost)), robot)  # type: ignore[arg-type]
    assert old.n_ticks == log.n_ticks and np.isnan(old.tau_m[lost]).all()
    again = estimate_log(robot, old)
    for _, attr in ONLINE_FIELDS:
        np.testing.assert_allclose(again[attr], online[attr], rtol=0, atol=1e-12, err_msg=attr)
    _commands_read_a_log_with_lost_ticks(run.log, tmp_path, int(c["lost"]))


def _commands_read_a_log_with_lost_ticks(log: Path, tmp_path: Path, lost: int) -> None:
    """log-info counts the lost ticks; estimate, evaluate and view read the log and run."""
    out = subprocess.run(
        [sys.executable, "-m", "sea_multilink", "log-info", str(log), "--config", "paper_rig"],
        env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert f"ticks lost (no measurement at all): {lost} of 1300" in out.stdout
    est = tmp_path / "est.csv"
    code = main(["estimate", "paper_rig", str(log), "--out", str(est), "--quiet"])
    assert code == 0
    assert main(["evaluate", str(est), str(log), "--config", "paper_rig"]) == 0
    if not missing_viz():
        page = tmp_path / "view.html"
        assert (
            main(["view", "paper_rig", str(log), "--estimates", str(est), "--save", str(page)]) == 0
        )
        assert page.stat().st_size > 0


def _last_command(proxy: Proxy, robot: SeaRobot) -> np.ndarray:
    w = WireFormat(robot.n, len(robot.sensor_names))
    assert proxy.last_command is not None
    packet = w.decode(proxy.last_command)
    assert not isinstance(packet, str)
    return w.read_command(packet)


def test_killed_rig_sim_stops_runner_by_watchdog(robot: SeaRobot, seven: ExperimentPlan,
                                                 rig_sim_holding, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]  # fmt: skip
    device = rig_sim_holding
    proxy = Proxy(("127.0.0.1", device.port))
    try:
        drv = UdpDriver(DeviceDescription.of(robot), proxy.address, start_timeout=60)

        def kill_when_running() -> None:
            while proxy.counts["down"] < 300:
                time.sleep(0.005)
            device.kill()

        killer = threading.Thread(target=kill_when_running, daemon=True)
        killer.start()
        settings = RunnerSettings(realtime=False, watchdog=1.0)
        run = run_experiment(robot, drv, seven, tmp_path / "log.csv", settings)
        killer.join(timeout=10)
    finally:
        proxy.close()
        device.kill()
    assert run.stop_reason.startswith("watchdog"), run.stop_reason
    assert 290 <= run.ticks < 5000
    np.testing.assert_array_equal(_last_command(proxy, robot), np.zeros(robot.n))
    log = read_log(run.log, robot)  # intact, finalised, every tick up to the stop
    assert log.n_ticks == run.ticks and not partial_path(run.log).exists()
    meta = read_meta(run.log)
    assert meta is not None and meta["stop_reason"].startswith("watchdog")


def _cli(*args: str) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, "-m", "sea_multilink", *args], env=env, text=True,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
    )  # fmt: skip


def _wait_rows(path: Path, rows: int, proc: subprocess.Popen[str], timeout: float = 120) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if path.exists() and path.read_bytes().count(b"\n") > rows:
            return
        if proc.poll() is not None:
            break
        time.sleep(0.02)
    proc.kill()
    raise AssertionError(f"the runner did not stream {rows} rows: {proc.communicate()[0]}")


def test_sigint_in_real_time_stops_with_zero_torque(robot: SeaRobot, rig_sim,
                                                    tmp_path: Path) -> None:  # type: ignore[no-untyped-def]  # fmt: skip
    proxy = Proxy(("127.0.0.1", rig_sim.port))
    out = tmp_path / "log.csv"
    proc = _cli("rig", "run", "paper_rig", "--driver", proxy.address,
                "--experiment", "seven-stage", "--out", str(out), "--watchdog", "2")  # fmt: skip
    try:
        _wait_rows(partial_path(out), 250, proc)  # 0.5 s of real-time loop
        proc.send_signal(signal.SIGINT)
        text, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
        proxy.close()
    assert proc.returncode == 130, text
    assert "STOPPED: interrupted (SIGINT)" in text and "deadline misses" in text
    np.testing.assert_array_equal(_last_command(proxy, robot), np.zeros(robot.n))
    log = read_log(out, robot)
    assert log.n_ticks >= 250 and not partial_path(out).exists()
    meta = read_meta(out)
    assert meta is not None and meta["stop_reason"] == "interrupted (SIGINT)"
    assert meta["realtime"] is True and meta["timing"]["ticks"] == log.n_ticks
    t = np.genfromtxt(side_path(out, "timing"), delimiter=",", skip_header=1)
    assert t.shape[0] == log.n_ticks
    assert np.all(t[1:, 3] > 0) and np.all(t[:, 5] > 0)  # periods and compute times
    assert np.all(t[:, 6] >= 0) and np.all(t[:, 6] <= t[:, 5] + 1e-3)  # CPU time within it
    assert json.dumps(meta)  # valid JSON throughout


def test_crashed_runner_leaves_readable_partial_log(robot: SeaRobot, rig_sim,
                                                    tmp_path: Path) -> None:  # type: ignore[no-untyped-def]  # fmt: skip
    out = tmp_path / "log.csv"
    proc = _cli("rig", "run", "paper_rig", "--driver", rig_sim.address, "--fast",
                "--experiment", "seven-stage", "--out", str(out), "--watchdog", "2")  # fmt: skip
    try:
        _wait_rows(partial_path(out), 300, proc)
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not out.exists()
    log = read_log(partial_path(out), robot)  # up to the last complete tick
    assert log.n_ticks >= 300


def test_a_simulated_rig_designs_its_force_loop_against_the_plant_it_simulates(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """`rig run --driver sim` simulates the config's nominal values and its controllers run
    the calibrated model; it designed the poles on the calibrated model alone, where `control`
    designs them against the simulated plant, so the two printed different designs for one
    config (a new user's xArm7: p = 1 at -3.9 against -7.6 rad/s). Now both design against
    the plant they drive, and the line says which (a real device: the calibrated model)."""
    from sea_multilink.cli import rig as rig_cli
    from sea_multilink.experiments.loop_analysis import design_poles

    src = bundled_config_path("paper_rig")
    raw = yaml.safe_load(src.read_text())
    raw["urdf"] = str((src.parent / raw["urdf"]).resolve())
    raw["calibration"] = str(tmp_path / "cal")
    (tmp_path / "cal").mkdir()
    (tmp_path / "cal" / "dynamics.yaml").write_text(
        yaml.safe_dump({
            "kind": "sea_multilink.dynamics", "robot": raw["name"], "date": "2026-12-17",
            "sources": {"log": "test"},
            "joints": {"joint": {"K": {"value": 305.0, "std_error": 1.0, "observable": True}}},
        })
    )  # fmt: skip
    cfg = tmp_path / "rig.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    believed, nominal = SeaRobot.from_yaml(str(cfg)), SeaRobot.from_yaml(str(cfg), calibrated=False)
    assert believed.K[0] == 305.0 and nominal.K[0] == raw["joints"][0]["stiffness"]
    planned: list[SeaRobot | None] = []

    class PlannedError(Exception):
        """The plan is all this test needs: stop before any device is touched."""

    def spy(robot: SeaRobot, name: str, plant: SeaRobot | None = None, **kw: float) -> None:
        planned.append(plant)
        raise PlannedError

    monkeypatch.setattr(rig_cli, "plan", spy)
    for driver, expected in (("sim", nominal.K[0]), ("udp://127.0.0.1:9", None)):
        out = str(tmp_path / f"{driver[:3]}.csv")
        with pytest.raises(PlannedError):
            main(["rig", "run", str(cfg), "--driver", driver, "--experiment", "force-step",
                  "--out", out])  # fmt: skip
        got = planned.pop()
        assert (got.K[0] if got is not None else None) == expected
    exp = plan(believed, "force-step", plant=nominal)
    line = str(exp.info["pole_design"])
    assert line.startswith("against the simulated device (the config's nominal values): ")
    assert line.endswith(design_poles(believed, plant=nominal).describe(believed.joint_names))
    assert str(plan(believed, "force-step").info["pole_design"]).startswith(
        "against the controllers' model (calibrated): "
    )


def test_the_rig_force_step_runs_the_designed_poles_and_refuses_none(
    robot: SeaRobot, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The rig's force step runs the poles `control` designs (it ran the default settings,
    the paper's poles, whatever the robot: on an arm whose design found no admissible poles
    the rig drove a joint into its limit), and a design that finds none is refused before
    any device is touched."""
    from sea_multilink.experiments import plans
    from sea_multilink.experiments.loop_analysis import PoleDesign, design_poles

    exp = plan(robot, "force-step")
    assert exp.info["poles"] == list(design_poles(robot).poles)  # type: ignore[arg-type]
    assert "poles" in str(exp.info["pole_design"])
    monkeypatch.setattr(plans, "design_poles", lambda *a, **k: PoleDesign(None, ()))
    with pytest.raises(InputError, match="does not run a force loop the design refuses"):
        plan(robot, "force-step")


class RecordingSimDriver(SimDriver):
    """The simulated rig that keeps the last command it was sent (also one it ignores: the
    runner's closing zero after the tick's command)."""

    last_sent: list[float] | None = None

    def write(self, tau_m: np.ndarray) -> None:
        self.last_sent = np.asarray(tau_m, float).tolist()
        super().write(tau_m)


class DeadSensorDriver(RecordingSimDriver):
    """The simulated rig whose accelerometer died after ``after`` s: it reads its noise
    around zero (the fault estimation/health.py finds from the filter's innovations)."""

    def __init__(self, *args, after: float = 0.5, **kwargs):  # type: ignore[no-untyped-def]
        super().__init__(*args, **kwargs)
        self._after = after
        self._rng = np.random.default_rng(0)

    def read(self, timeout: float = 0.0) -> Measurement:
        meas = super().read(timeout)
        if meas.t >= self._after:
            meas.acc[:] = self._rng.normal(0.0, 0.02, meas.acc.shape)
        return meas


def test_a_run_with_a_dead_sensor_says_so_and_exits_1(
    robot: SeaRobot, plant: SeaRobot, seven: ExperimentPlan, tmp_path: Path,
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    """The rig runner checks the online estimates' NIS as `estimate` does: with
    ``--on-sensor-fault warn`` a dead accelerometer is reported as it goes bad, and in the
    run's meta and on the console, and the CLI exits 1 although the run completed; a healthy
    run reports nothing. The CLI's default stops the run (exit 1, STOPPED: sensor fault)."""
    out = tmp_path / "dead.csv"
    said: list[str] = []
    warn = dataclasses.replace(FAST, on_sensor_fault="warn", report=said.append)
    run = run_experiment(robot, DeadSensorDriver(plant, seven.q0, contacts=True), seven, out, warn)
    assert run.completed and run.unhealthy
    assert {u.name for u in run.unhealthy} == {"joint"} and run.unhealthy[0].median > 1000
    assert len(run.sensor_faults) == 1 and len(said) == 1 and "its link's accelerometer" in said[0]
    meta = read_meta(out)
    assert meta is not None and meta["sensor_health"][0]["name"] == "joint"
    assert meta["sensor_faults_online"][0]["joint"] == "joint"
    healthy = run_experiment(robot, SimDriver(plant, seven.q0, contacts=True), seven,
                             tmp_path / "ok.csv", FAST)  # fmt: skip
    assert healthy.completed and healthy.unhealthy == () and healthy.sensor_faults == ()
    assert read_meta(tmp_path / "ok.csv")["sensor_health"] == []  # type: ignore[index]
    from sea_multilink.cli import rig as cli_rig

    monkeypatch.setattr(cli_rig, "SimDriver", lambda *a, **k: DeadSensorDriver(*a, **k))
    args = ["rig", "run", "paper_rig", "--driver", "sim", "--experiment", "seven-stage",
            "--fast", "--duration", str(RIG_S)]  # fmt: skip
    rc = main([*args, "--out", str(tmp_path / "cli.csv"), "--on-sensor-fault", "warn"])
    err = capsys.readouterr().err
    assert rc == 1 and "sensor health: joint joint" in err and "sea-multilink estimate" in err
    assert "WARNING: sensor fault at t = " in err
    rc = main([*args, "--out", str(tmp_path / "cli_stop.csv")])
    err = capsys.readouterr().err
    assert rc == 1 and "STOPPED: sensor fault at t = " in err


#: When the online monitor trips after a fault begins [s]: more than half of its window
#: (HEALTH_WINDOW_S = 1 s) over the limit, plus a tick.
TRIP_WITHIN_S = 0.5 + 0.004


def test_a_dead_sensor_stops_the_run_online_and_is_named(
    robot: SeaRobot, plant: SeaRobot, seven: ExperimentPlan, tmp_path: Path
) -> None:
    """The accelerometer dead from 0.5 s: with on_sensor_fault = stop (the default) the run
    stops, with zero torque, within TRIP_WITHIN_S of 0.5 s, naming the joint and its link's
    sensor; no later than the end of the first block the offline check (estimate's rule,
    on the same estimates) marks bad."""
    from sea_multilink.estimation.health import inconsistent_stretches

    drv = DeadSensorDriver(plant, seven.q0, contacts=True)
    run = run_experiment(robot, drv, seven, tmp_path / "dead.csv", FAST)
    assert not run.completed and run.stop_reason.startswith("sensor fault at t = ")
    assert "joint joint's NIS" in run.stop_reason and robot.sensor_names[0] in run.stop_reason
    (fault,) = run.sensor_faults
    assert fault.sensors == robot.sensor_names and 0.5 < fault.t <= 0.5 + TRIP_WITHIN_S
    assert run.ticks == fault.tick + 1
    assert drv.last_sent == [0.0]  # the last command: zero torque
    full = dataclasses.replace(FAST, on_sensor_fault="warn")
    whole = run_experiment(robot, DeadSensorDriver(plant, seven.q0, contacts=True), seven,
                           tmp_path / "whole.csv", full)  # fmt: skip
    est = read_estimates(whole.estimates, robot.joint_names)  # type: ignore[arg-type]
    (stretch,) = inconsistent_stretches(est.t, est["nis"], robot.joint_names)
    assert whole.sensor_faults[0].t <= stretch.t0 + 1.0  # HEALTH_WINDOW_S
    assert whole.sensor_faults[0].tick == fault.tick  # stop and warn trip at the same tick


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_healthy_run_never_trips_the_online_monitor(
    robot: SeaRobot, plant: SeaRobot, seven: ExperimentPlan, tmp_path: Path, seed: int
) -> None:
    """The whole seven-stage run (rest, contact, press, release, free vibration), the default
    on_sensor_fault = stop: it completes, no sensor fault, for several noise seeds."""
    drv = SimDriver(plant, seven.q0, contacts=True, seed=seed)
    run = run_experiment(robot, drv, seven, tmp_path / "ok.csv",
                         dataclasses.replace(FAST, max_duration=None))  # fmt: skip
    assert run.completed and run.sensor_faults == () and run.unhealthy == (), run.stop_reason


class FlakyEncoderDriver(RecordingSimDriver):
    """The simulated rig whose encoders miss samples: at tick k, ``bad[k]`` = (which, value)
    replaces q ("q") or θ ("theta") with value (NaN, inf)."""

    def __init__(self, *args, bad: dict[int, tuple[str, float]], **kwargs):  # type: ignore[no-untyped-def]
        super().__init__(*args, **kwargs)
        self._bad = bad

    def read(self, timeout: float = 0.0) -> Measurement:
        meas = super().read(timeout)
        k = round(meas.t / self.sim.Ts)
        if k in self._bad:
            which, value = self._bad[k]
            getattr(meas, which)[:] = value
        return meas


def test_missing_encoder_samples_are_predicted_through_and_logged_empty(
    robot: SeaRobot, plant: SeaRobot, seven: ExperimentPlan, tmp_path: Path
) -> None:
    """One NaN q, one infinite θ, five NaN θ and five NaN q in a row (the limit): the run
    completes, the log has an empty cell for each, the estimator predicted through them (q̂
    finite; no τ_ext where θ had no sample), and `estimate` on the log gives the online
    estimates again. A sixth in a row stops the run safely, naming the encoder."""
    bad = {300: ("q", np.nan), 400: ("theta", np.inf)}
    bad |= {k: ("theta", np.nan) for k in range(500, 505)}
    bad |= {k: ("q", np.nan) for k in range(700, 705)}
    drv = FlakyEncoderDriver(plant, seven.q0, contacts=True, bad=bad)
    run = run_experiment(robot, drv, seven, tmp_path / "flaky.csv", FAST)
    assert run.completed, run.stop_reason
    log = read_log(run.log, robot)
    q_empty, theta_empty = np.isnan(log.q[:, 0]), np.isnan(log.theta[:, 0])
    np.testing.assert_array_equal(np.flatnonzero(q_empty), [300, *range(700, 705)])
    np.testing.assert_array_equal(np.flatnonzero(theta_empty), [400, *range(500, 505)])
    online = read_estimates(run.estimates, robot.joint_names)  # type: ignore[arg-type]
    assert np.isfinite(online["q"]).all()
    np.testing.assert_array_equal(np.isnan(online["tau_de"][:, 0]), theta_empty)
    offline = estimate_log(robot, log)
    for _, attr in ONLINE_FIELDS:
        np.testing.assert_allclose(offline[attr], online[attr], rtol=0, atol=1e-12, err_msg=attr)
    bad |= {505: ("theta", np.nan)}
    drv = FlakyEncoderDriver(plant, seven.q0, contacts=True, bad=bad)
    stop = run_experiment(robot, drv, seven, tmp_path / "stop.csv", FAST)
    assert stop.stop_reason.startswith("safety: encoder theta.joint: no finite sample for 0.0120")
    assert stop.ticks == 505 and drv.last_sent == [0.0]


def test_the_timing_file_has_a_row_for_a_lost_tick(
    robot: SeaRobot, seven: ExperimentPlan, tmp_path: Path
) -> None:
    """Ticks 10 and 11 never arrive: the timing file still has one row per tick, those two
    marked lost with their timings empty, the others lost = 0."""
    ms = [_rest(robot, seven.q0, k) for k in range(30)]
    del ms[10:12]
    run = run_experiment(robot, ScriptedDriver(robot, ms), seven, tmp_path / "log.csv",
                         RunnerSettings(realtime=False, watchdog=0.05))  # fmt: skip
    assert run.ticks == 28
    rows = np.genfromtxt(run.timing, delimiter=",", names=True)
    assert rows.dtype.names == timing.TIMING_COLUMNS
    np.testing.assert_array_equal(rows["tick"], np.arange(30))
    np.testing.assert_allclose(rows["t"], np.arange(30) * robot.config.Ts, atol=1e-12)
    np.testing.assert_array_equal(rows["lost"], [1.0 if k in (10, 11) else 0.0 for k in range(30)])
    lost = rows[rows["lost"] == 1]
    for col in ("wake_late", "period", "read_wait", "compute", "cpu", "miss"):
        assert np.isnan(lost[col]).all() and np.isfinite(rows[rows["lost"] == 0][col][1:]).all()
