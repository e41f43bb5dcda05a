"""The rig runner: an experiment's controller and the online estimator in a timed loop
behind any :class:`~sea_multilink.rig.driver.Driver` (docs/rig.md).

Per tick k (deadline t_0 + k·Ts, absolute: :class:`~sea_multilink.rig.timing.DeadlineClock`):
sleep until the deadline, read the measurement, check it (safety), step the estimator, run
the controller, check and clip the command, write it, then stream the log row and the timing
row to disk. The tick index comes from the device's timestamp, so a tick lost on the wire
does not shift the schedule: the estimator steps through it on its prediction alone (a
measurement of NaN), and the log has a row for it with the command the device held over it
(the last one sent) and every measurement cell empty, which ``estimate`` steps through the
same way (docs/log-format.md, "Empty cells").

An encoder sample that is not finite is "no sample": logged as an empty cell, predicted
through by the estimator (the guard stops the run when an encoder has none for longer than a
few ticks, :mod:`sea_multilink.rig.safety`). The estimator is told each command sent (the
motor model of the θ glitch rule, inputs/gating.py), the held one at a lost tick, as
``estimate`` tells it the log's ``tau_m``. Its NIS is watched online
(:class:`~sea_multilink.estimation.health.OnlineHealth`): a joint whose window median goes
over the fault limit is reported, and with ``on_sensor_fault="stop"`` (the default) stops
the run.

The run stops, always with zero torque commanded and the driver closed, on: the end of the
experiment; a safety guard (:mod:`sea_multilink.rig.safety`); the watchdog (no valid
measurement for ``watchdog`` seconds); a sensor fault (``on_sensor_fault="stop"``); SIGINT
(Ctrl-C); or an exception (re-raised after the files are closed). Files (``LOG`` = the
``out`` path):

- ``LOG`` (the log format, docs/log-format.md; ``tau_m`` is the command sent), streamed as
  ``LOG.partial.csv`` and renamed at the end;
- ``<stem>.timing.csv``: :data:`~sea_multilink.rig.timing.TIMING_COLUMNS`, one row per tick,
  a lost one's marked ``lost`` with its timings empty;
- ``<stem>.estimates.csv``: the online estimator's outputs (docs/estimation.md);
- ``<stem>.meta.json``: experiment, stop reason, counters, timing summary, missed ticks.
"""

from __future__ import annotations

import dataclasses
import gc
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from sea_multilink.errors import InputError, OutputError
from sea_multilink.estimation.estimates_file import write_estimates
from sea_multilink.estimation.estimator import (
    ONLINE_FIELDS,
    EstimateSeries,
    OnlineEstimator,
    offline_fields,
    without_motor_angle,
)
from sea_multilink.estimation.health import (
    HEALTH_WINDOW_S,
    NIS_FAULT_LIMIT,
    OnlineHealth,
    Stretch,
    inconsistent_stretches,
)
from sea_multilink.experiments.plans import ExperimentPlan
from sea_multilink.log import columns_for, meta_path, write_meta
from sea_multilink.measurement import Measurement
from sea_multilink.rig.driver import DeviceDescription, Driver
from sea_multilink.rig.safety import ENCODER_GAP_TICKS, SafetyGuard, SafetyLimits
from sea_multilink.rig.stream_log import StreamingCsv, partial_path
from sea_multilink.rig.timing import TIMING_COLUMNS, DeadlineClock, realtime_setup, timing_summary
from sea_multilink.robot import SeaRobot

FloatArray = NDArray[np.float64]

COMPLETED = "completed"


@dataclass(frozen=True)
class RunnerSettings:
    """How the loop runs.

    Attributes:
        realtime: sleep to the absolute deadlines (False: as fast as the device answers,
            for tests and replays; no deadline is then counted as missed).
        spin: busy-wait before each deadline [s] (see DeadlineClock).
        priority: SCHED_FIFO priority to ask for (None: do not ask).
        cpus: CPU affinity to ask for (None: do not ask).
        watchdog: stop after this long without a valid measurement [s].
        start_tolerance: largest |q - q0| at the first tick [rad] (the rig must be at the
            experiment's start pose).
        torque_limit: per-joint command limit [N·m] below the config's (None: the config's).
        estimator: run the online estimator (EKF + DE / MOB / RTOB) every tick.
        gc_off: no garbage collection during the loop (a collection costs milliseconds).
        max_duration: stop (completed) after this long [s] if the experiment is longer
            (trying a setup, tests); None: the experiment's duration.
        replace: replace the files of an earlier run at the same ``out`` (False: refuse
            them; a run on hardware cannot be repeated, and a partial file is all that an
            interrupted one left).
        encoder_gap_ticks: the most samples in a row an encoder may miss (safety.py).
        on_sensor_fault: what a sensor fault found online does (the estimator's NIS,
            estimation/health.py): ``"stop"`` the run (safely, as a guard does) or ``"warn"``
            (reported, the run goes on). Default stop: a faulty accelerometer moves DE by
            N·m (arm3: 4.4-15.9 N·m of RMS error), and a force controller reads the estimator.
        report: where an online sensor fault is reported as it happens (a sentence; None:
            only in the result and the meta).
    """

    realtime: bool = True
    spin: float = 0.0
    priority: int | None = None
    cpus: frozenset[int] | None = None
    watchdog: float = 0.1
    start_tolerance: float = 0.05
    torque_limit: tuple[float, ...] | None = None
    estimator: bool = True
    gc_off: bool = True
    max_duration: float | None = None
    replace: bool = False
    encoder_gap_ticks: int = ENCODER_GAP_TICKS
    on_sensor_fault: Literal["stop", "warn"] = "stop"
    report: Callable[[str], None] | None = None


@dataclass(frozen=True)
class SensorFault:
    """A joint whose NIS went bad during the run (:class:`OnlineHealth`): the tick and device
    time it did, the joint, the sensors on its link (the suspects: the NIS of a joint names
    a link, estimation/health.py), and the share of its last window's NIS over the limit."""

    tick: int
    t: float
    joint: str
    sensors: tuple[str, ...]
    share_above: float

    def describe(self) -> str:
        suspects = ", ".join(self.sensors) if self.sensors else "none on its link"
        return (
            f"sensor fault at t = {self.t:.3f} s (tick {self.tick}): joint {self.joint}'s NIS "
            f"median over the last {HEALTH_WINDOW_S:g} s is over {NIS_FAULT_LIMIT:g} "
            f"({100 * self.share_above:.0f} % of its values); its link's accelerometer(s): "
            f"{suspects}"
        )


@dataclass(frozen=True)
class RigRun:
    """The outcome of a rig run (the files are closed)."""

    log: Path
    timing: Path
    estimates: Path | None
    stop_reason: str
    ticks: int
    deadline_miss_ticks: list[int]
    counters: dict[str, int]
    timing_summary: dict[str, Any]
    notes: list[str] = field(default_factory=list)
    #: stretches in which a joint's NIS says a sensor is faulty (estimation/health.py), from
    #: the online estimates; empty without the estimator or when every joint is consistent
    unhealthy: tuple[Stretch, ...] = ()
    #: the sensor faults the online monitor found, as they happened
    sensor_faults: tuple[SensorFault, ...] = ()

    @property
    def completed(self) -> bool:
        return self.stop_reason == COMPLETED


def side_path(out: str | Path, kind: str) -> Path:
    """``run.csv`` -> ``run.<kind>.csv`` (timing, estimates)."""
    p = Path(out)
    return p.with_name(f"{p.stem}.{kind}.csv")


def run_files(out: str | Path) -> list[Path]:
    """Every file a run at ``out`` writes: the log, the timing and estimates files, their
    metadata, and the partial files the log and the timing are streamed to."""
    p = Path(out)
    timing, estimates = side_path(p, "timing"), side_path(p, "estimates")
    return [p, partial_path(p), meta_path(p), timing, partial_path(timing), estimates,
            meta_path(estimates)]  # fmt: skip


def refuse_earlier_run(out: str | Path) -> None:
    """OutputError if a run's files at ``out`` exist (before a new run would replace them)."""
    found = [f for f in run_files(out) if f.exists()]
    if not found:
        return
    partial = [f for f in found if f.name.endswith(".partial.csv")]
    raise OutputError(
        f"{out}: a rig run never replaces the files of an earlier one, and these exist: "
        + ", ".join(map(str, found))
        + (
            f"; {partial[0]} is what an interrupted run left (read_log(path, robot) and "
            "`sea-multilink estimate` read it up to its last complete tick)"
            if partial
            else ""
        )
        + "; give another --out, move them away, or replace them on purpose with --force"
    )


class _Interrupt:
    """SIGINT sets a flag the loop reads once per tick (the handler does nothing else)."""

    def __init__(self) -> None:
        self.flag = False
        self._old: Any = None
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._handle)

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.flag = True

    def restore(self) -> None:
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
            self._old = None


def _check_device(robot: SeaRobot, desc: DeviceDescription) -> None:
    mine = DeviceDescription.of(robot)
    if (desc.joints, desc.sensors) != (mine.joints, mine.sensors):
        raise InputError(
            f"the device serves joints {list(desc.joints)} and accelerometers "
            f"{list(desc.sensors)}; robot '{robot.config.name}' has {list(mine.joints)} and "
            f"{list(mine.sensors)}"
        )


def _estimator(robot: SeaRobot, experiment: ExperimentPlan) -> OnlineEstimator:
    """The estimator a run records: the one the experiment's controller reads, if it reads
    one, else the config's."""
    make = experiment.make_estimator
    return make() if make is not None else OnlineEstimator(robot, live_sensors=True)


def warm_up(robot: SeaRobot, experiment: ExperimentPlan) -> None:
    """Run a throwaway controller and estimator once at the start pose, so that compiling
    or loading the kernels (seconds) happens before the clock starts, not in tick 0."""
    meas = DeviceDescription.of(robot).empty_measurement()
    meas.t, meas.q[:], meas.theta[:], meas.acc[:] = 0.0, experiment.q0, experiment.q0, 0.0
    est = _estimator(robot, experiment)
    if experiment.make_estimator is not None:
        experiment.make_controller(est)(meas)  # steps est
    else:
        experiment.make_controller()(meas)
        est.step(meas)


def run_experiment(
    robot: SeaRobot,
    driver: Driver,
    experiment: ExperimentPlan,
    out: str | Path,
    settings: RunnerSettings | None = None,
) -> RigRun:
    """Run ``experiment`` on the rig behind ``driver``; the log goes to ``out``."""
    s = settings or RunnerSettings()
    _check_device(robot, driver.description)
    Ts, n = robot.config.Ts, robot.n
    duration = experiment.duration
    if s.max_duration is not None:
        if not s.max_duration > 0:
            raise InputError(f"max_duration must be > 0 [s], got {s.max_duration}")
        duration = min(duration, s.max_duration)
    N = max(round(duration / Ts), 1)
    out = Path(out)
    if not s.replace:
        refuse_earlier_run(out)
    header = columns_for(robot, with_ref=True)
    ref_idx = [
        robot.joint_names.index(c.split(".", 1)[1]) for c in header if c.startswith("tau_ext_ref.")
    ]
    # one estimator per tick: the controller's, when it reads one (it steps it), else the
    # runner's own; the runner steps either through lost ticks (prediction only)
    shared = experiment.make_estimator is not None
    est = _estimator(robot, experiment) if s.estimator or shared else None
    controller = experiment.make_controller(est) if shared else experiment.make_controller()
    if s.on_sensor_fault not in ("stop", "warn"):
        raise InputError(f"on_sensor_fault must be 'stop' or 'warn', got {s.on_sensor_fault!r}")
    limits = SafetyLimits.of(
        robot,
        torque_limit=None if s.torque_limit is None else np.array(s.torque_limit),
        encoder_gap_ticks=s.encoder_gap_ticks,
    )
    guard = SafetyGuard(robot, limits)
    monitor = OnlineHealth(robot.joint_names, Ts) if est is not None else None
    suspects = [
        tuple(name for name, j in zip(robot.sensor_names, robot.sensor_joint_index, strict=True)
              if j == i)
        for i in range(n)
    ]  # fmt: skip
    faults: list[SensorFault] = []
    series = {attr: np.full((N, n), np.nan) for _, attr in ONLINE_FIELDS}
    t_est = np.full(N, np.nan)
    q_rec = np.full((N, n), np.nan)
    row = np.empty(len(header))
    trow = np.empty(len(TIMING_COLUMNS))
    cmd, zero, held = np.zeros(n), np.zeros(n), np.zeros(n)
    raw_q, raw_theta = np.zeros(n), np.zeros(n)  # this tick's encoders as read, when one missed
    good = np.zeros((2, n))  # without an estimator: the last q, θ the controller saw
    lost_row = np.full(len(header), np.nan)
    lost_trow = np.full(len(TIMING_COLUMNS), np.nan)  # a lost tick: its index, t, lost
    theta_missing = np.zeros((N, n), dtype=bool)  # the ticks whose θ had no sample (or lost)
    gap = DeviceDescription.of(robot).empty_measurement()  # a lost tick: nothing measured
    misses: list[int] = []
    periods, computes, cpus = np.full(N, np.nan), np.full(N, np.nan), np.full(N, np.nan)
    miss_flags = np.zeros(N)
    notes = realtime_setup(s.priority, set(s.cpus) if s.cpus else None)
    log_file = StreamingCsv(out, header)
    timing_file = StreamingCsv(side_path(out, "timing"), TIMING_COLUMNS)
    interrupt = _Interrupt()
    reason: str | None = None
    opened = False
    ticks, last_tick, reported = 0, -1, 0
    gc_was = gc.isenabled()
    if s.gc_off:
        gc.collect()
        gc.disable()
    start_wall = time.time()
    try:
        warm_up(robot, experiment)
        driver.open()
        opened = True
        clock = DeadlineClock(Ts, s.spin)
        clock.start()
        t_first: float | None = None
        k = 0
        prev_wake = 0
        last_valid = time.perf_counter_ns()
        watchdog_ns = round(s.watchdog * 1e9)
        while True:
            if interrupt.flag:
                reason = "interrupted (SIGINT)"
                break
            wake = clock.sleep_until(k) if s.realtime else time.perf_counter_ns()
            left = (last_valid + watchdog_ns - time.perf_counter_ns()) * 1e-9
            meas = driver.read(max(min(left, 0.02), 0.0))
            got = time.perf_counter_ns()
            got_cpu = time.thread_time_ns()
            if meas is None:
                if got - last_valid > watchdog_ns:
                    reason = (
                        f"watchdog: no valid measurement for {(got - last_valid) * 1e-9:.3f} s "
                        f"(limit {s.watchdog} s) after tick {last_tick}"
                    )
                    break
                continue
            last_valid = got
            if t_first is None:
                t_first = meas.t
                off = np.abs(meas.q - experiment.q0)
                if np.isfinite(off).all() and off.max() > s.start_tolerance:
                    reason = (
                        f"start pose: the rig is at q = {meas.q.tolist()} rad, the experiment "
                        f"starts at {experiment.q0.tolist()} (tolerance {s.start_tolerance} rad); "
                        "move it there"
                    )
                    break
            tick = round((meas.t - t_first) / Ts)
            if tick <= last_tick:
                reason = (
                    f"safety: the device's time went back to t = {meas.t} s (tick {tick}) "
                    f"after tick {last_tick}"
                )
                break
            if tick >= N:
                reason = COMPLETED
                break
            problem = guard.check_measurement(meas)
            if problem is not None:
                reason = f"safety: {problem} at tick {tick}"
                break
            missing = guard.missing
            if missing:  # a non-finite encoder sample is no sample: NaN in the log and estimator
                for x in (meas.q, meas.theta):
                    x[~np.isfinite(x)] = np.nan
                raw_q[:], raw_theta[:] = meas.q, meas.theta
            held[:] = cmd  # what the device applied over a lost tick (it holds the last)
            if est is not None:
                for lost in range(last_tick + 1, tick):  # lost on the wire: prediction only
                    gap.t = t_first + lost * Ts
                    e = est.step(gap)
                    est.gate.command(held)
                    if s.estimator:
                        for _, attr in ONLINE_FIELDS:
                            series[attr][lost] = getattr(e, attr)
                        t_est[lost] = gap.t
                    if monitor is not None and monitor.update(e.nis):
                        faults += _faults(monitor, lost, gap.t, robot, suspects)
                if not shared:
                    est.step(meas)
                    if missing:  # the controller sees the estimator's q̂ and θ
                        _fill(meas, est.out.q, est.theta_held)
                elif missing:  # it steps the estimator itself: last tick's extrapolation
                    o = est.out
                    _fill(meas, o.q + Ts * o.dq + 0.5 * Ts * Ts * o.ddq, est.theta_held)
            else:
                if missing:
                    _fill(meas, good[0], good[1])
                np.copyto(good[0], meas.q)
                np.copyto(good[1], meas.theta)
            problem = guard.check_command(controller(meas), cmd)  # steps a shared estimator
            if problem is not None:
                reason = f"safety: {problem} at tick {tick}"
                break
            driver.write(cmd)
            sent = time.perf_counter_ns()
            cpu = (time.thread_time_ns() - got_cpu) * 1e-9
            # ---- bookkeeping after the command is out
            if est is not None:
                est.gate.command(cmd)  # the motor model's input over the next tick
                if monitor is not None and monitor.update(est.out.nis):
                    faults += _faults(monitor, tick, meas.t, robot, suspects)
            if est is not None and s.estimator:
                e = est.out
                for _, attr in ONLINE_FIELDS:
                    series[attr][tick] = getattr(e, attr)
            t_est[tick] = meas.t
            q_rec[tick] = raw_q if missing else meas.q
            if missing:  # no τ_ext presented where θ had no sample
                theta_missing[tick] = np.isnan(raw_theta)
            deadline = clock.deadline_ns(tick) if s.realtime else wake
            miss = s.realtime and sent > deadline + clock.Ts_ns
            if miss:
                misses.append(tick)
            period = (wake - prev_wake) * 1e-9 if ticks else np.nan
            periods[tick], computes[tick], miss_flags[tick] = period, (sent - got) * 1e-9, miss
            cpus[tick] = cpu
            for lost in range(last_tick + 1, tick):  # a row for each lost tick: the command
                lost_row[0] = t_first + lost * Ts  # held, every measurement cell empty
                lost_row[1 + 2 * n : 1 + 3 * n] = held
                log_file.write_row(lost_row)
                theta_missing[lost] = True
                lost_trow[0], lost_trow[1], lost_trow[-1] = lost, lost_row[0], 1.0
                timing_file.write_row(lost_trow)
            row[0] = meas.t
            row[1 : 1 + n], row[1 + n : 1 + 2 * n], row[1 + 2 * n : 1 + 3 * n] = (
                raw_q if missing else meas.q, raw_theta if missing else meas.theta, cmd,
            )  # fmt: skip
            na = meas.acc.size
            row[1 + 3 * n : 1 + 3 * n + na] = meas.acc.ravel()
            row[1 + 3 * n + na :] = meas.tau_ext_ref[ref_idx]
            log_file.write_row(row)
            trow[:] = (
                tick, meas.t, (wake - deadline) * 1e-9, period, (got - wake) * 1e-9,
                (sent - got) * 1e-9, cpu, float(miss), 0.0,
            )  # fmt: skip
            timing_file.write_row(trow)
            prev_wake, last_tick, ticks = wake, tick, ticks + 1
            k = tick + 1
            new_faults = faults[reported:]
            if new_faults:
                reported = len(faults)
                for f in new_faults:
                    if s.report is not None:
                        s.report(f.describe())
                if s.on_sensor_fault == "stop":
                    reason = f"{new_faults[0].describe()}: stopped (on_sensor_fault = stop)"
                    break
    except KeyboardInterrupt:  # SIGINT outside the main thread's handler
        reason = "interrupted (SIGINT)"
    except BaseException as exc:
        reason = f"error: {type(exc).__name__}: {exc}"
        raise
    finally:
        # zero torque first, whatever happened; then close files
        try:
            if opened:  # also when nothing is pending: a device waiting for a command gets 0
                driver.write(zero)
        finally:
            driver.close()
            interrupt.restore()
            if s.gc_off and gc_was:
                gc.enable()
            log_path = log_file.finish()
            timing_path = timing_file.finish()
            est_path = None
            unhealthy: tuple[Stretch, ...] = ()
            filled = np.isfinite(t_est)
            if s.estimator and est is not None and filled.any():
                last = int(np.nonzero(filled)[0][-1]) + 1
                sl = {a: v[:last] for a, v in series.items()}
                without_motor_angle(sl, theta_missing[:last])
                sl.update(offline_fields(q_rec[:last], Ts))
                est_path = write_estimates(
                    side_path(out, "estimates"),
                    EstimateSeries(t_est[:last], robot.joint_names, sl),
                )
                # the filter's own consistency, as `estimate` checks it: a faulty sensor
                unhealthy = tuple(
                    inconsistent_stretches(t_est[:last], sl["nis"], robot.joint_names)
                )
            used = np.isfinite(computes)
            summary = timing_summary(
                periods[used], computes[used], miss_flags[used], Ts, cpus[used]
            )
            counters = dict(driver.counters())
            counters["clipped_ticks"] = guard.clipped
            meta = {
                "robot": robot.config.name,
                "experiment": experiment.name,
                "info": experiment.info,
                "source": "rig",
                "driver": type(driver).__name__,
                "stop_reason": reason,
                "ticks": ticks,
                "planned_ticks": N,
                "realtime": s.realtime,
                "start_time_unix": start_wall,
                "counters": counters,
                "timing": summary,
                "deadline_miss_ticks": misses[:1000],
                "notes": notes,
                "final_command": zero.tolist(),
                "sensor_health": [dataclasses.asdict(u) for u in unhealthy],
                "sensor_faults_online": [dataclasses.asdict(f) for f in faults],
                "on_sensor_fault": s.on_sensor_fault,
            }
            write_meta(log_path, meta)
    assert reason is not None
    return RigRun(
        log_path, timing_path, est_path, reason, ticks, misses, counters, summary, notes,
        unhealthy, tuple(faults),
    )  # fmt: skip


def _fill(meas: Measurement, q: FloatArray, theta: FloatArray) -> None:
    """The measurement's missing (NaN) encoder cells from q and theta (n,): what a controller,
    which needs a value every tick, is given for a sample the encoder missed."""
    for x, fill in ((meas.q, q), (meas.theta, theta)):
        gap = np.isnan(x)
        x[gap] = fill[gap]


def _faults(
    monitor: OnlineHealth,
    tick: int,
    t: float,
    robot: SeaRobot,
    suspects: list[tuple[str, ...]],
) -> list[SensorFault]:
    """The joints that have just gone bad (monitor.newly) as :class:`SensorFault`."""
    return [
        SensorFault(tick, t, robot.joint_names[j], suspects[j], monitor.share_above(j))
        for j in (int(i) for i in np.flatnonzero(monitor.newly))
    ]
