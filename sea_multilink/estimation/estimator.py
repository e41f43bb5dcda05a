"""The online estimator: the joint filters (the per-joint EKF bank with offset propagation,
the arm filter, or the model-based arm filter), then DE, MOB and RTOB.

One object serves a control loop (``step`` once per tick with that tick's
:class:`~sea_multilink.measurement.Measurement`) and the offline path (``estimate_log`` runs
the same ``step`` over a log), so both give the same numbers.

Per tick (the bank; the arm filters, :mod:`.arm_ekf` and :mod:`.arm_dynamics_ekf`, do 1-2 as
one filter over the whole tree):
1. EKF prediction for every joint (Eq. 22).
2. Offsets of every joint's parent frame from the upstream estimates (Eq. 20-21), then the
   accelerometer model linearised at the prior, then the correction (Eq. 24-25). With
   ``sweeps`` > 1 the offsets are recomputed from the previous sweep's posterior: after s
   sweeps the first s levels of the kinematic tree see exactly their upstream posteriors,
   i.e. the result equals filtering the joints one by one from base to tip when s is the
   depth of the tree (tested), and the bank still runs as one batched update per sweep.
3. The τ_ext estimators of the registry (:mod:`.torque_estimators`), each on one
   :class:`~.torque_estimators.TorqueInputs`: DE (Eq. 9), τ̂ = K(θ - q̂) - RNEA(q̂, q̇̂, q̈̂) -
   C_link q̇̂ on the EKF's states; MOB and RTOB on the link encoder with the velocity of
   "differentiation + filtering", as in the paper's comparison (section 6.2), on one shared
   Pinocchio pass.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import ValidationError

from sea_multilink.config import EstimationConfig, format_validation_error
from sea_multilink.errors import InputError
from sea_multilink.estimation import kernels
from sea_multilink.estimation.arm_dynamics_ekf import ArmDynamicsEKF, default_tau_ext_psd
from sea_multilink.estimation.arm_ekf import ArmEKF
from sea_multilink.estimation.differentiation import (
    DEFAULT_WINDOW_S,
    DifferentiationFilter,
    offline_smooth,
    savgol_window_length,
)
from sea_multilink.estimation.ekf import JointEKFBank, delay_groups
from sea_multilink.estimation.observers import ObserverSignals
from sea_multilink.estimation.offsets import OffsetMode, OffsetPropagator
from sea_multilink.estimation.torque_estimators import (
    TORQUE_ESTIMATORS,
    ObserverEstimator,
    TorqueEstimator,
    TorqueEstimatorInfo,
    TorqueInputs,
)
from sea_multilink.inputs.gating import (
    RESET_AFTER_S,
    RULES,
    SATURATION_MARGIN,
    InputGate,
    gated_columns,
    saturation_threshold,
)
from sea_multilink.log import SeaLog
from sea_multilink.measurement import Measurement
from sea_multilink.robot import SeaRobot
from sea_multilink.sensors.accel_model import SensorGeometry, TreeAccelModel
from sea_multilink.sensors.gyro_model import GyroGeometry, TreeGyroModel
from sea_multilink.sensors.lowpass import reading_delays

FloatArray = NDArray[np.float64]

FilterKind = Literal["joint", "arm", "arm-dynamics"]


def _per_joint(value: float | list[float], n: int, name: str) -> FloatArray:
    arr = np.asarray(value, float)
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise InputError(
            f"estimation.{name} has {arr.size} values; give one or {n} (one per joint)"
        )
    return arr


@dataclass(frozen=True)
class EstimatorSettings:
    """Resolved settings (arrays in joint order). Build with :meth:`from_config`."""

    filter: FilterKind
    offset: OffsetMode
    jerk_psd: FloatArray
    mob_gain: FloatArray
    rtob_cutoff: FloatArray
    velocity_cutoff: float
    sweeps: int
    sensor_delay: bool = False
    jerk_psd_window: float = 0.0  # arm filter: innovation-matched jerk density's window [s]
    tau_ext_psd: FloatArray | None = None  # arm-dynamics [N²m²/s] (n,)
    model_torque_psd: FloatArray | None = None  # arm-dynamics [N²m²·s] (n,)

    @classmethod
    def from_config(cls, robot: SeaRobot, **overrides: object) -> EstimatorSettings:
        """The robot config's ``estimation`` section, with keyword overrides (None = keep)."""
        data = robot.config.estimation.model_dump()
        data.update({k: v for k, v in overrides.items() if v is not None})
        try:
            cfg = EstimationConfig.model_validate(data)
        except ValidationError as e:
            key, msg = format_validation_error(e, data, where="in these settings")
            raise InputError(f"estimation setting {key}: {msg}") from None
        n = robot.n
        return cls(
            filter=cfg.filter,
            offset=cfg.offset,
            jerk_psd=_per_joint(cfg.jerk_psd, n, "jerk_psd"),
            mob_gain=_per_joint(cfg.mob_gain, n, "mob_gain"),
            rtob_cutoff=_per_joint(cfg.rtob_cutoff, n, "rtob_cutoff"),
            velocity_cutoff=cfg.velocity_cutoff,
            sweeps=cfg.sweeps,
            sensor_delay=cfg.sensor_delay,
            jerk_psd_window=cfg.jerk_psd_window,
            tau_ext_psd=(
                _per_joint(cfg.tau_ext_psd, n, "tau_ext_psd")
                if cfg.tau_ext_psd is not None
                else default_tau_ext_psd(robot)  # a Pinocchio pass: only where it is used
                if cfg.filter == "arm-dynamics"
                else None
            ),
            model_torque_psd=_per_joint(cfg.model_torque_psd, n, "model_torque_psd"),
        )


#: Initial standard deviations of (q̇ [rad/s], q̈ [rad/s²], q⃛ [rad/s³]) when a filter starts
#: (q̂ starts at the encoder, within one count; q̇, q̈, q⃛ at 0). The accelerometers dominate
#: them within a few ticks: a log cut mid-swing (arm3 at 1.5 rad/s) has its q̇ error under
#: 0.04 rad/s after 4 ticks, the same with a q̇ std of 10 rad/s (measured, issue #10 note).
INITIAL_STD = (0.1, 10.0, 1000.0)
#: The arm-dynamics filter's initial τ_ext std, as a fraction of each joint's torque limit
#: (it starts at the static balance K(θ - q) - g(q), wrong by the inertial torque of a log
#: that starts in motion).
INITIAL_TAU_STD_OF_LIMIT = 0.2


@dataclass
class Estimate:
    """The estimator's output for one tick (arrays (n,) in joint order, overwritten by the
    next ``step``: copy to keep). Each τ_ext estimator's output [N·m] is in ``torque`` by
    its registry field and is read as an attribute too (``tau_de``, ``tau_mob``,
    ``tau_rtob``: :data:`~.torque_estimators.TORQUE_ESTIMATORS`)."""

    t: float
    q: FloatArray  # EKF link angle [rad]
    dq: FloatArray  # EKF link velocity [rad/s]
    ddq: FloatArray  # EKF link acceleration [rad/s²]
    dq_diff: FloatArray  # differentiation + filtering velocity [rad/s]
    ddq_diff: FloatArray  # differentiation + filtering acceleration [rad/s²]
    nis: FloatArray  # normalised innovation squared of the last update
    n_used: NDArray[np.int64]  # measurement entries used per joint this tick
    gated: FloatArray  # impossible inputs of each joint gated this tick (inputs/gating.py)
    torque: dict[str, FloatArray]  # τ̂_ext [N·m] per registry field
    #: False while the estimates are not to be used: more than :func:`lost_ticks` ticks
    #: without any measurement (the filters only predict: their jerk random walk runs away),
    #: and for :data:`RECOVERY_S` after the restart that ends such a stretch. The offline pass
    #: presents NaN at those ticks (:func:`lost_stretches`, which also covers the stretch's
    #: first :func:`lost_ticks` ticks: online they are not yet known to start one).
    valid: bool = True

    def __getattr__(self, name: str) -> FloatArray:
        torque = self.__dict__.get("torque")
        if torque is not None and name in torque:
            return torque[name]
        raise AttributeError(f"Estimate has no field {name!r}")


def _sensor_slots(geom: SensorGeometry, n: int) -> tuple[NDArray[np.int64], int]:
    """Slot of each sensor among its joint's sensors, and the largest count per joint."""
    slots = np.zeros(len(geom.joint), dtype=np.int64)
    count = np.zeros(n, dtype=np.int64)
    for k, j in enumerate(geom.joint):
        slots[k] = count[j]
        count[j] += 1
    return slots, int(count.max(initial=0))


def _tree_depth(robot: SeaRobot) -> int:
    depth = [0] * (robot.model.njoints)
    for i in range(1, robot.model.njoints):
        depth[i] = depth[robot.model.parents[i]] + 1
    return max(depth)


class OnlineEstimator:
    """All joint filters and the external torque estimators of one robot.

    Args:
        robot: the nominal model: its URDF and SEA parameters are what the estimator
            believes (give it a robot built from identified values to use those).
        settings: estimator settings (default: from the robot config).
        bias: accelerometer biases (n_sensors, 3) [m/s²] overriding the config's.
        record: with the arm filter, keep its forward pass for :meth:`smooth` (offline).
        estimators: the τ_ext estimators to run, each filling its field of
            :attr:`Estimate.torque` (default: the registry, DE, MOB, RTOB).
        live_sensors: the input gate's rules for live data too, stuck accelerometers and
            link-encoder glitches (inputs/gating.py): recorded and rig data, not simulated
            controllers.
    """

    def __init__(
        self,
        robot: SeaRobot,
        settings: EstimatorSettings | None = None,
        bias: FloatArray | None = None,
        record: bool = False,
        estimators: Sequence[TorqueEstimatorInfo] = TORQUE_ESTIMATORS,
        live_sensors: bool = False,
    ):
        self.robot = robot
        self.settings = settings or EstimatorSettings.from_config(robot)
        n = robot.n
        self.geometry = SensorGeometry.from_robot(robot, bias)
        self.offsets = OffsetPropagator(robot, self.geometry, self.settings.offset)
        slots, per_joint = _sensor_slots(self.geometry, n)
        self.m = 1 + 3 * per_joint
        k = len(self.geometry.joint)
        self._col = 1 + 3 * slots  # first column of each sensor in its joint's z
        rows = np.repeat(self.geometry.joint, 3)
        cols = (self._col[:, None] + np.arange(3)).ravel()
        self.sweeps = min(self.settings.sweeps, _tree_depth(robot))
        accs = robot.config.accelerometers
        dynamics = self.settings.filter == "arm-dynamics"
        arm = self.settings.filter == "arm" or dynamics  # the kinematic arm filter's layout
        # the gyros (arm filter only; the bank reads the accelerometers alone): three more
        # columns each on the row of its IMU's joint, after that row's accelerometer columns
        gyro_geom = GyroGeometry.from_robot(robot)
        if not arm:
            gyro_geom = GyroGeometry(
                gyro_geom.sensor[:0], gyro_geom.joint[:0], gyro_geom.R0[:0], gyro_geom.bias[:0]
            )
        self._gyro_sensor = gyro_geom.sensor
        self._gyro_row = self.geometry.joint[gyro_geom.sensor]
        g_slots = np.zeros(len(self._gyro_row), dtype=np.int64)
        g_count = np.zeros(n, dtype=np.int64)
        for s, j in enumerate(self._gyro_row):
            g_slots[s], g_count[j] = g_count[j], g_count[j] + 1
        self._gyro_col = self.m + 3 * g_slots
        self.m += 3 * int(g_count.max(initial=0))
        gyros = [accs[k].gyro for k in gyro_geom.sensor]
        self._gyro_sat = np.repeat(
            [g.range * (1.0 - SATURATION_MARGIN) - 0.5 * g.resolution for g in gyros if g], 3
        ).reshape(len(gyros), 3)
        R = np.ones((n, self.m))  # unused slots: any positive variance
        R[:, 0] = robot.link_encoder_step**2 / 12.0
        acc_var = np.array([a.noise**2 + a.resolution**2 / 12.0 for a in accs])
        if self.settings.offset == "measured" and not arm:
            # a_P then carries the upstream sensor's white noise into this joint's model
            # (isotropic, so rotations keep it): add it to the measurement's variance.
            up = self.offsets.upstream_sensor[self.geometry.joint]
            acc_var = acc_var + np.where(up >= 0, acc_var[np.maximum(up, 0)], 0.0)
        R[rows, cols] = np.repeat(acc_var, 3)
        gyro_var = np.array([g.noise**2 + g.resolution**2 / 12.0 for g in gyros if g])
        R[np.repeat(self._gyro_row, 3), (self._gyro_col[:, None] + np.arange(3)).ravel()] = (
            np.repeat(gyro_var, 3)
        )
        # an axis within SATURATION_MARGIN of its range is saturated (inputs/gating.py)
        self._sat = np.repeat(saturation_threshold(robot), 3).reshape(k, 3)
        self.gate = InputGate(robot, live=live_sensors)
        self._R = R
        self.ekf = JointEKFBank(
            robot.config.Ts, self.settings.jerk_psd, R, np.zeros((n, 4)), np.zeros((n, 4, 4))
        )
        # the arm filter: the same layout of z, R and masks, one filter over all of it
        self.arm: ArmEKF | None = None
        Ts = robot.config.Ts
        # how late each reading is [s], modelled or not (estimation.sensor_delay)
        self.delays = reading_delays(accs, Ts) if self.settings.sensor_delay else np.zeros(k)
        self.dynamics: ArmDynamicsEKF | None = None
        if dynamics and self.settings.sensor_delay:
            raise InputError(
                "estimation.sensor_delay = true is not modelled by the arm-dynamics filter "
                "(it has no jerk state to predict a late reading from); allowed with filter "
                "'joint' or 'arm'"
            )
        if arm:
            tree = TreeAccelModel(robot, self.geometry)
            gyro = TreeGyroModel(robot, gyro_geom) if len(gyro_geom.sensor) else None
            self.arm = ArmEKF(
                Ts, self.settings.jerk_psd, R, tree, self.geometry.joint, self._col,
                record=record and not dynamics, delays=self.delays, gyro=gyro,
                gyro_row=self._gyro_row, gyro_col=self._gyro_col,
                jerk_psd_window=0.0 if dynamics else self.settings.jerk_psd_window,
            )  # fmt: skip
        if dynamics:
            assert self.arm is not None and self.settings.tau_ext_psd is not None
            assert self.settings.model_torque_psd is not None
            self.dynamics = ArmDynamicsEKF(
                robot, self.arm, self.settings.tau_ext_psd, self.settings.model_torque_psd
            )
            self.arm = None  # its state is not the filter's: only its measurement model is
        if record and self.arm is None:
            raise InputError(
                f"smoothing needs the arm filter (estimation.filter: arm), not "
                f"{self.settings.filter!r}"
            )
        self._z = np.zeros((n, self.m))
        self._h = np.zeros((n, self.m))
        self._H = np.zeros((n, self.m, 4))
        self._H[:, 0, 0] = 1.0
        self._used = np.zeros((n, self.m), dtype=bool)
        self.diff = DifferentiationFilter(robot.config.Ts, self.settings.velocity_cutoff, n)
        # the compiled ticks' arguments (every array is updated in place, never replaced)
        self._diff_state = self.diff.kernel_state
        self._tree = self.offsets.kernel_args
        g = self.geometry
        Phi, group = delay_groups(self.delays)
        joint_group = np.zeros(n, dtype=np.int64)  # the group of the sensor on each link
        for s in range(k - 1, -1, -1):  # (the first sensor of a joint wins)
            joint_group[g.joint[s]] = group[s]
        self._geometry = (
            g.joint, self._col, g.axis, g.p0, g.R0, g.bias, Phi, group, joint_group,
            np.zeros((3, n, 3)),
        )  # fmt: skip
        # what the τ_ext estimators read: the Estimate's q, q̇, q̈ and q̇_diff are its arrays;
        # its NIS and entries used are the filter's own (written in place by its tick)
        self.inputs = inputs = TorqueInputs(robot)
        diagnosed = self.dynamics or self.arm or self.ekf
        self.out = Estimate(
            t=0.0,
            q=inputs.q,
            dq=inputs.dq,
            ddq=inputs.ddq,
            dq_diff=inputs.dq_obs,
            ddq_diff=np.zeros(n),
            nis=diagnosed.nis,
            n_used=diagnosed.n_used,
            gated=np.zeros(n),
            torque={e.field: np.zeros(n) for e in estimators},
        )
        self.torque_estimators = tuple(estimators)
        self.estimators = {e.key: e.make(robot, self.settings) for e in estimators}
        self._torque = [(self.estimators[e.key], self.out.torque[e.field]) for e in estimators]
        self.rejected = np.zeros(n, dtype=np.int64)  # non-finite inputs left out, per joint
        self.saturated = np.zeros(n, dtype=np.int64)  # saturated axes left out, per joint
        self.restarts = 0  # restarts after a long gated or lost stretch
        self._started = False
        # ticks in a row without any usable measurement; more than _lost_ticks of them end
        # in a restart (step)
        self._unmeasured = 0
        self._lost_ticks = lost_ticks(robot.config.Ts)
        # ticks left of the recovery after a lost stretch's restart (Estimate.valid)
        self._settling = 0
        self._recovery_ticks = round(RECOVERY_S / robot.config.Ts)

    def _restart(self) -> None:
        self._started = False
        for estimator in self.estimators.values():
            estimator.reset()
        self.diff.reset()

    def reset(self) -> None:
        """Forget every filter's state and the counts; the next ``step`` initialises from its
        encoders."""
        self._restart()
        self.gate.reset()
        self.rejected[:] = 0
        self.saturated[:] = 0
        self.restarts = 0
        self._unmeasured = 0
        self._settling = 0

    def _initialise(self, meas: Measurement) -> None:
        n = self.robot.n
        x0 = np.zeros((n, 4))
        x0[:, 0] = np.where(np.isfinite(meas.q), meas.q, 0.0)
        P0 = np.zeros((n, 4, 4))
        P0[:, 0, 0] = self.robot.link_encoder_step**2
        P0[:, 1, 1], P0[:, 2, 2], P0[:, 3, 3] = np.square(INITIAL_STD)
        self.ekf.x[:], self.ekf.P[:] = x0, P0  # in place: callers may hold views
        if self.arm is not None:
            self.arm.initialise(x0, P0)
        if self.dynamics is not None:
            theta = np.where(np.isfinite(meas.theta), meas.theta, x0[:, 0])
            self.dynamics.initialise(
                x0[:, 0], theta, self.robot.link_encoder_step, INITIAL_STD[0],
                INITIAL_TAU_STD_OF_LIMIT * self.robot.torque_limit,
            )  # fmt: skip
        self.inputs.theta[:] = np.where(np.isfinite(meas.theta), meas.theta, x0[:, 0])
        self._started = True

    @property
    def filter_state(self) -> FloatArray:
        """The state (q, q̇, q̈, q⃛) per joint, (n, 4), of the filter in use (the arm filter or
        the per-joint bank; of the model-based filter its kinematic view (q, q̇, q̈, 0), whose
        own state is :meth:`filter_memory`'s): a view that the next step updates in place."""
        if self.dynamics is not None:
            return self.dynamics.x
        return self.arm.x if self.arm is not None else self.ekf.x

    def filter_memory(self) -> dict[str, FloatArray]:
        """The arrays that carry the filter in use from one tick to the next (views): its state
        (the kinematic filters' (n, 4); the model-based filter's (q, q̇, τ_ext) (3n,) and the
        last motor angle it integrated to). Its covariance is left out (constant in steady
        state). For linearising a closed loop around the estimator."""
        if self.dynamics is not None:
            return {"filter.x": self.dynamics.xd, "filter.theta": self.dynamics.theta}
        return {"filter.x": self.filter_state}

    @property
    def observer_q(self) -> FloatArray:
        """The link angle [rad] (n,) the last step fed MOB and RTOB: the encoder, or the
        filter's q̂ where the encoder had no good sample."""
        return self.inputs.q_obs

    @property
    def theta_held(self) -> FloatArray:
        """The motor angle [rad] (n,) the last step used: the last good sample of each joint
        (a missing or gated θ holds the previous one)."""
        return self.inputs.theta

    def _measurements(self, meas: Measurement, gyro: FloatArray | None = None) -> bool:
        """This tick's z and mask (``_z``, ``_used``); True when any entry is used."""
        measured = kernels.assemble(
            meas.q, meas.acc, self.geometry.joint, self._col, self._sat, self._z, self._used,
            self.rejected, self.saturated,
        )  # fmt: skip
        if gyro is not None and len(self._gyro_sensor):
            measured = kernels.gyro_entries(
                gyro, self._gyro_sensor, self._gyro_row, self._gyro_col, self._gyro_sat,
                self._z, self._used, self.rejected, self.saturated,
            ) or measured  # fmt: skip
        return bool(measured)

    def step(self, meas: Measurement) -> Estimate:
        """Process one tick; returns the (reused) :class:`Estimate`.

        Impossible inputs are gated first (:class:`~sea_multilink.inputs.gating.InputGate`):
        the filters predict through them as through a missing sample. When an encoder comes
        back after a long gated stretch, or any measurement after more than
        :data:`~sea_multilink.inputs.gating.RESET_AFTER_S` without one (a lost stretch, where
        the filters only predicted: their jerk random walk runs away, 15 rad in 1.2 s on
        arm3), every filter restarts from this tick's measurements. The gyros
        (``meas.gyro``, arm filter only) are not gated: their saturated and non-finite axes
        are left out as the accelerometers' are.
        """
        gyro = meas.gyro
        meas = self.gate.apply(meas)
        measured = self._measurements(meas, gyro)
        lost = measured and self._unmeasured > self._lost_ticks  # a lost stretch ends
        self._unmeasured = 0 if measured else self._unmeasured + 1
        if (self.gate.restart or lost) and self._started:
            self._restart()
            self.restarts += 1
        if lost:
            self._settling = self._recovery_ticks
        self.out.valid = self._unmeasured <= self._lost_ticks and self._settling == 0
        self._settling = max(self._settling - 1, 0)
        if not self._started:
            self._initialise(meas)
        robot, out = self.robot, self.out
        self.rejected -= self.gate.q_gated  # gated, not non-finite: counted by the gate
        if self.dynamics is not None:
            x = self._step_dynamics(meas)
        else:
            x = self._step_arm() if self.arm is not None else self._step_bank(meas)
        out.t = meas.t
        out.gated[:] = self.gate.gated
        # q̂, q̇̂, q̈̂; the last good θ held; the encoder (q̂ where none came) for MOB, RTOB
        # and the differentiation filter; τ_sp: the τ_ext estimators' inputs
        inputs = self.inputs
        kernels.outputs_tick(
            x, meas.q, meas.theta, robot.K, out.q, out.dq, out.ddq, inputs.theta,
            inputs.q_obs, inputs.tau_sp, self._diff_state, out.dq_diff, out.ddq_diff,
        )  # fmt: skip
        inputs.new_tick()
        for estimator, tau in self._torque:
            estimator.update(inputs, tau)
        return out

    def _step_arm(self) -> FloatArray:
        """Prediction and correction of the arm filter; its states (n, 4)."""
        arm = self.arm
        assert arm is not None
        if not arm.tick(self._z, self._used):
            self.rejected += 1  # never let a non-finite number into the state
        return arm.x

    def _step_dynamics(self, meas: Measurement) -> FloatArray:
        """Prediction to this tick's motor angle (the last good one held) and correction of
        the model-based arm filter; its kinematic view (n, 4)."""
        dyn = self.dynamics
        assert dyn is not None
        theta = np.where(np.isfinite(meas.theta), meas.theta, dyn.theta)
        if not dyn.tick(self._z, self._used, theta):
            self.rejected += 1  # never let a non-finite number into the state
        return dyn.x

    def _step_bank(self, meas: Measurement) -> FloatArray:
        """Prediction and sweeps of corrections of the per-joint bank; its states (n, 4)."""
        ekf = self.ekf
        if not ekf.tick(
            self.sweeps, self._tree, self._geometry, meas.acc, self._z, self._used, self._h,
            self._H,
        ):  # fmt: skip
            self.rejected += 1  # never let a non-finite number into the state
        return ekf.x


#: Per-tick outputs of the online estimator: (file column prefix, Estimate attribute).
ONLINE_FIELDS = (
    ("q_hat", "q"),
    ("dq_hat", "dq"),
    ("ddq_hat", "ddq"),
    *((e.column, e.field) for e in TORQUE_ESTIMATORS),
    ("dq_diff", "dq_diff"),
    ("ddq_diff", "ddq_diff"),
    ("nis", "nis"),
    ("gated", "gated"),
)
#: Offline only: the paper's "offline smooth" reference (zero-phase, non-causal, Figure 15).
OFFLINE_FIELDS = (("dq_smooth", "dq_smooth"), ("ddq_smooth", "ddq_smooth"))
#: Columns of an estimates file, per joint, in this order (docs/estimation.md).
ESTIMATE_FIELDS = ONLINE_FIELDS + OFFLINE_FIELDS


@dataclass(frozen=True)
class EstimateSeries:
    """Estimates over a log: ``t`` (N,) and, per field of :data:`ESTIMATE_FIELDS`, (N, n)."""

    t: FloatArray
    joint_names: tuple[str, ...]
    series: dict[str, FloatArray]
    rejected: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    saturated: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    #: impossible samples gated, per log column (inputs/gating.py); samples per column
    gated: dict[str, int] = field(default_factory=dict)
    samples: dict[str, int] = field(default_factory=dict)
    #: per column with gated samples, how many each rule gated (``gating.RULES``' wording) and
    #: the first ticks gated (at most :data:`FIRST_GATED`)
    gated_rules: dict[str, dict[str, int]] = field(default_factory=dict)
    gated_ticks: dict[str, tuple[int, ...]] = field(default_factory=dict)
    restarts: int = 0
    #: what MOB and RTOB were fed, (N, n) each (None for estimates read from a file): the
    #: link encoder (the filter's q̂ where it had no good sample) [rad] and the held motor
    #: angle [rad]; and the ticks at which the observers restarted after a gated stretch
    observer_q: FloatArray | None = None
    observer_theta: FloatArray | None = None
    restart_ticks: tuple[int, ...] = ()
    #: the observers' gain-independent terms per tick, recorded by the pass (``signals``) for
    #: the gain search of :mod:`.tuning` (None: not recorded, it builds them itself)
    observer_signals: ObserverSignals | None = None

    def gated_fraction(self) -> dict[str, float]:
        """Gated samples / samples present, per column with any gated."""
        return {c: g / max(self.samples.get(c, 0), 1) for c, g in self.gated.items() if g}

    def __getitem__(self, name: str) -> FloatArray:
        return self.series[name]


def held_motor_angle(theta: FloatArray, first: FloatArray) -> FloatArray:
    """θ (N, n) with every non-finite sample replaced by the last finite one before it, and
    by ``first`` (n,) before the first finite one, as the online estimator holds it."""
    out = np.array(theta, float)
    if len(out):
        out[0] = np.where(np.isfinite(out[0]), out[0], first)
    for k in range(1, len(out)):
        bad = ~np.isfinite(out[k])
        out[k, bad] = out[k - 1, bad]
    return out


def measurements_of(log: SeaLog) -> Callable[[int], Measurement]:
    """A function giving the :class:`Measurement` of tick k of a log (one reused object)."""
    n = log.n_joints
    ref = log.tau_ext_ref if log.tau_ext_ref is not None else np.full((log.n_ticks, n), np.nan)
    gyro = None if log.gyro is None else np.zeros((log.n_sensors, 3))
    meas = Measurement(
        0.0, np.zeros(n), np.zeros(n), np.zeros((log.n_sensors, 3)), np.zeros(n), gyro
    )

    def at(k: int) -> Measurement:
        meas.t = float(log.t[k])
        meas.q[:], meas.theta[:], meas.acc[:], meas.tau_ext_ref[:] = (
            log.q[k],
            log.theta[k],
            log.acc[k],
            ref[k],
        )
        if meas.gyro is not None:
            meas.gyro[:] = log.gyro[k]  # type: ignore[index]
        return meas

    return at


def offline_fields(
    q: FloatArray, Ts: float, gated: NDArray[np.bool_] | None = None
) -> dict[str, FloatArray]:
    """The :data:`OFFLINE_FIELDS` of an encoder record q [rad] (N, n): the zero-phase
    smoothing's q̇ and q̈, NaN where the record is too short for its window. The smoothing
    sees the record interpolated across its empty cells and its ``gated`` samples (N, n);
    at the empty cells (no sample: nothing to smooth) its q̇ and q̈ are NaN."""
    N, n = q.shape
    nan = {"dq_smooth": np.full((N, n), np.nan), "ddq_smooth": np.full((N, n), np.nan)}
    if not N or savgol_window_length(DEFAULT_WINDOW_S, Ts) > N:
        return nan
    missing = ~np.isfinite(q)
    holes = missing if gated is None else missing | gated
    x = q
    if holes.any():
        x = np.array(q, float)
        k = np.arange(N, dtype=np.float64)
        for j in np.flatnonzero(holes.any(axis=0)):
            ok = ~holes[:, j]
            x[:, j] = np.interp(k, k[ok], q[ok, j]) if ok.any() else 0.0
    _, dq, ddq = offline_smooth(x, Ts)
    empty = missing | ~(~holes).any(axis=0)  # and the columns without a single sample
    dq[empty], ddq[empty] = np.nan, np.nan
    return {"dq_smooth": dq, "ddq_smooth": ddq}


def without_motor_angle(series: dict[str, FloatArray], theta_missing: NDArray[np.bool_]) -> None:
    """In place: every τ_ext estimate (the registry's fields in ``series``, (N, n)) NaN at the
    ticks whose motor angle had no sample (``theta_missing`` (N, n)). The estimators carry
    the last θ through such a tick for their recursions (:attr:`OnlineEstimator.theta_held`),
    but a torque from a held θ is K·Δθ off (0.56 N·m on the rig per tick at 1 rad/s): it is
    not presented as an estimate (docs/estimation.md, "Missing samples")."""
    if not theta_missing.any():
        return
    for info in TORQUE_ESTIMATORS:
        if info.field in series:
            series[info.field] = np.where(theta_missing, np.nan, series[info.field])


def present_samples(log: SeaLog) -> NDArray[np.int64]:
    """Finite samples per input column, in :func:`gated_columns`' order (q.* and theta.* per
    joint, then acc.<sensor>.x|y|z): what :class:`EstimateSeries` records as ``samples``."""
    return np.concatenate(
        [np.isfinite(log.q).sum(0), np.isfinite(log.theta).sum(0)]
        + [np.isfinite(log.acc[:, s, :]).sum(0) for s in range(log.n_sensors)]
    )


def lost_ticks(Ts: float) -> int:
    """Ticks without any measurement after which the online estimator restarts on the next
    one (:meth:`OnlineEstimator.step`): :data:`~sea_multilink.inputs.gating.RESET_AFTER_S`,
    as for a gated encoder."""
    return max(1, int(np.ceil(RESET_AFTER_S / Ts - 1e-9)))


#: After a lost stretch, how long [s] the restarted filter and observers are not presented
#: (:func:`lost_stretches`): docs/estimation.md, "Missing samples".
RECOVERY_S = 0.1


def lost_stretches(log: SeaLog) -> NDArray[np.bool_]:
    """(N,) True at the ticks whose estimates are not presented: each run of more than
    :func:`lost_ticks` ticks in which the log has no link-encoder, accelerometer or gyro
    sample (the filters only predicted there, and restart when the samples come back), and
    the :data:`RECOVERY_S` from the restart on, while the restarted filters and observers
    settle."""
    N = log.n_ticks
    none = ~np.isfinite(log.q).any(axis=1) & ~np.isfinite(log.acc).any(axis=(1, 2))
    if log.gyro is not None:
        none &= ~np.isfinite(log.gyro).any(axis=(1, 2))
    out = np.zeros(N, dtype=bool)
    if N < 2 or not none.any():
        return out
    limit, settle = lost_ticks(log.Ts), round(RECOVERY_S / log.Ts)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], none.astype(np.int8), [0]])))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        if b - a > limit:
            out[a : min(b + settle, N)] = True
    return out


def without_lost_stretches(series: dict[str, FloatArray], lost: NDArray[np.bool_]) -> None:
    """In place: every estimate of ``series`` (N, n) NaN at the ``lost`` ticks (N,)
    (:func:`lost_stretches`); the NIS and the gated counts stay."""
    if not lost.any():
        return
    for _, attr in ONLINE_FIELDS:
        if attr in series and attr not in ("nis", "gated"):
            series[attr] = np.where(lost[:, None], np.nan, series[attr])


@dataclass
class EstimatorRun:
    """What a pass of the online estimator over (a window of) a log leaves, before the
    offline fields: the per-tick series of :data:`ONLINE_FIELDS` and the observers' inputs
    (N, n), the gated link-encoder samples (N, n) bool, and the counters over the counted
    ticks (:func:`run_estimator`)."""

    series: dict[str, FloatArray]
    q_gated: NDArray[np.bool_]
    observer_q: FloatArray
    observer_theta: FloatArray
    rejected: NDArray[np.int64]
    saturated: NDArray[np.int64]
    gated: NDArray[np.int64]  # per column of gating.gated_columns
    restart_ticks: list[int]
    signals: ObserverSignals | None = None
    #: (columns, len(gating.RULES)): the gated samples per rule; (column, tick) of the first
    #: FIRST_GATED gated samples of each column, in tick order
    gated_by_rule: NDArray[np.int64] = field(
        default_factory=lambda: np.zeros((0, len(RULES)), dtype=np.int64)
    )
    gated_ticks: list[tuple[int, int]] = field(default_factory=list)

    def rows(self, start: int, stop: int) -> EstimatorRun:
        """Ticks start:stop; the counters are kept as they are (they count what
        :func:`run_estimator` was told to count)."""
        sl = slice(start, stop)
        return EstimatorRun(
            {k: v[sl] for k, v in self.series.items()}, self.q_gated[sl],
            self.observer_q[sl], self.observer_theta[sl], self.rejected, self.saturated,
            self.gated, [k - start for k in self.restart_ticks if start <= k < stop],
            None if self.signals is None else self.signals.rows(start, stop),
            self.gated_by_rule,
            [(c, k - start) for c, k in self.gated_ticks if start <= k < stop],
        )  # fmt: skip

    @staticmethod
    def concatenate(parts: Sequence[EstimatorRun]) -> EstimatorRun:
        """Consecutive runs as one: series stacked, counters summed, restart ticks shifted."""
        offsets = np.cumsum([0] + [len(p.q_gated) for p in parts])
        return EstimatorRun(
            {k: np.concatenate([p.series[k] for p in parts]) for k in parts[0].series},
            np.concatenate([p.q_gated for p in parts]),
            np.concatenate([p.observer_q for p in parts]),
            np.concatenate([p.observer_theta for p in parts]),
            sum((p.rejected for p in parts), np.zeros_like(parts[0].rejected)),
            sum((p.saturated for p in parts), np.zeros_like(parts[0].saturated)),
            sum((p.gated for p in parts), np.zeros_like(parts[0].gated)),
            [int(k + o) for p, o in zip(parts, offsets, strict=False) for k in p.restart_ticks],
            None
            if any(p.signals is None for p in parts)
            else ObserverSignals.concatenate([p.signals for p in parts if p.signals]),
            np.sum([p.gated_by_rule for p in parts], axis=0),
            _first_gated(
                [
                    (c, int(k + o))
                    for p, o in zip(parts, offsets, strict=False)
                    for c, k in p.gated_ticks
                ]
            ),
        )


def check_log(robot: SeaRobot, log: SeaLog) -> None:
    """InputError unless the log's joints and accelerometers are the robot's, in its order."""
    if tuple(log.joint_names) != tuple(robot.joint_names):
        raise InputError(
            f"the log's joints {list(log.joint_names)} are not the robot's "
            f"{list(robot.joint_names)}; read it with read_log(path, robot)"
        )
    if tuple(log.sensor_names) != tuple(robot.sensor_names):
        raise InputError(
            f"the log's accelerometers {list(log.sensor_names)} are not the robot's "
            f"{list(robot.sensor_names)}"
        )


def run_estimator(
    robot: SeaRobot,
    log: SeaLog,
    settings: EstimatorSettings | None = None,
    *,
    smooth: bool = False,
    progress: Callable[[int, int], None] | None = None,
    counted: tuple[int, int] | None = None,
    signals: bool = False,
) -> EstimatorRun:
    """The online estimator's pass over a log (:func:`estimate_log` without the offline
    fields); the counters (non-finite, saturated and gated inputs, restarts) count the
    ticks ``counted`` = (start, stop) only (default: all), so that a window of a longer log
    with warm-up ticks on either side counts its own ticks (:mod:`.parallel`). With
    ``signals``, the observers' gain-independent terms of every tick are recorded from the
    pass's own model terms (what the gain search needs, without a Pinocchio pass of its
    own).

    Work whose result would be overwritten is left out of the pass, for the same numbers
    (tests/test_estimator_pass.py): with ``smooth`` the estimators that read the filter (DE)
    run once, on the smoothed states; with ``signals`` the observers (MOB, RTOB) run over
    the recorded terms after the pass (their ``run_signals``: the ticks' arithmetic),
    restarted where the pass restarted them."""
    settings = settings or EstimatorSettings.from_config(robot)
    # the estimators run after the pass instead of in it
    after: dict[str, TorqueEstimator] = {}
    for info in TORQUE_ESTIMATORS:
        if smooth and info.reads_filter:
            after[info.key] = info.make(robot, settings)
        elif signals and isinstance(made := info.make(robot, settings), ObserverEstimator):
            after[info.key] = made
    online = tuple(info for info in TORQUE_ESTIMATORS if info.key not in after)
    est = OnlineEstimator(robot, settings, record=smooth, live_sensors=True, estimators=online)
    N, n = log.n_ticks, robot.n
    rec = ObserverSignals.empty(N, n) if signals else None
    c0, c1 = (0, N) if counted is None else counted
    series = {attr: np.empty((N, n)) for _, attr in ONLINE_FIELDS}
    # the Estimate's arrays, which every step updates in place (never replaced)
    later = {info.field for info in TORQUE_ESTIMATORS if info.key in after}
    copied = [(series[a], getattr(est.out, a)) for _, a in ONLINE_FIELDS if a not in later]
    at = measurements_of(log)
    tau_m = log.tau_m
    q_gated = np.zeros((N, n), dtype=bool)
    q_obs, theta_held = np.empty((N, n)), np.empty((N, n))
    restart_ticks: list[int] = []
    segments = [0]  # the ticks at which the observers (re)started, counted or not

    def counters() -> tuple[NDArray[np.int64], ...]:
        return (
            est.rejected.copy(), est.saturated.copy(), est.gate.counts.copy(),
            est.gate.by_rule.copy(),
        )  # fmt: skip

    gated_ticks: list[tuple[int, int]] = []
    seen = est.gate.counts.copy()
    seen_bytes = seen.tobytes()  # compared each tick: cheaper than numpy's != and any()

    start = end = counters()
    for k in range(N):
        if k == c0:
            start = counters()
        restarts = est.restarts
        est.step(at(k))
        est.gate.command(tau_m[k])  # the command over the next tick: the θ glitch rule's input
        if est.restarts != restarts:
            segments.append(k)
            if c0 <= k < c1:
                restart_ticks.append(k)
        for dst, src in copied:
            dst[k] = src
        q_gated[k] = est.gate.q_gated
        if est.gate.counts.tobytes() != seen_bytes:  # a sample gated this tick
            if c0 <= k < c1:
                gated_ticks += [(int(c), k) for c in np.flatnonzero(est.gate.counts != seen)]
            seen[:] = est.gate.counts
            seen_bytes = seen.tobytes()
        q_obs[k], theta_held[k] = est.observer_q, est.theta_held
        if rec is not None:
            rec.record(k, *est.inputs.link_terms(), est.inputs.dq_obs, est.inputs.tau_sp, robot)
        if k == c1 - 1:
            end = counters()
        if progress is not None and (k % 2000 == 1999 or k == N - 1):
            progress(k + 1, N)
    if rec is not None:  # the observers over the recorded terms, segment by segment
        for info in TORQUE_ESTIMATORS:
            observer = after.get(info.key)
            if isinstance(observer, ObserverEstimator):
                for a, b in itertools.pairwise([*segments, N]):
                    series[info.field][a:b] = observer.observer.run_signals(rec.rows(a, b))
    if smooth and N:
        assert est.arm is not None
        xs = est.arm.smooth()
        series["q"], series["dq"], series["ddq"] = xs[:, :, 0], xs[:, :, 1], xs[:, :, 2]
        # the estimators that read the filter's states, on the smoothed ones
        inputs = TorqueInputs(robot)
        tau_sp = robot.K * (theta_held - q_obs)
        again = [(after[i.key], series[i.field]) for i in TORQUE_ESTIMATORS if i.reads_filter]
        for k in range(N):
            inputs.new_tick()
            inputs.q[:], inputs.dq[:], inputs.ddq[:] = xs[k, :, 0], xs[k, :, 1], xs[k, :, 2]
            inputs.theta[:], inputs.q_obs[:] = theta_held[k], q_obs[k]
            inputs.dq_obs[:], inputs.tau_sp[:] = series["dq_diff"][k], tau_sp[k]
            for estimator, tau in again:
                estimator.update(inputs, tau[k])
    rejected, saturated, gated, by_rule = (b - a for a, b in zip(start, end, strict=True))
    return EstimatorRun(
        series, q_gated, q_obs, theta_held, rejected, saturated, gated, restart_ticks, rec,
        by_rule, _first_gated(gated_ticks),
    )  # fmt: skip


#: ``estimate`` names this many of a column's first gated ticks
FIRST_GATED = 3


def _first_gated(ticks: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """The first FIRST_GATED (column, tick) pairs of each column, in tick order."""
    kept: dict[int, int] = {}
    out = []
    for c, k in sorted(ticks, key=lambda ck: ck[1]):
        if kept.get(c, 0) < FIRST_GATED:
            kept[c] = kept.get(c, 0) + 1
            out.append((c, k))
    return out


def estimates_of_run(robot: SeaRobot, log: SeaLog, run: EstimatorRun) -> EstimateSeries:
    """The :class:`EstimateSeries` of a pass over the whole log: its series with the
    offline fields (the zero-phase smoothing of the encoders, gated samples interpolated),
    the τ_ext estimates NaN where θ had no sample (:func:`without_motor_angle`)."""
    series = dict(run.series)
    without_motor_angle(series, ~np.isfinite(log.theta))
    without_lost_stretches(series, lost_stretches(log))
    # the smoother sees the gated samples interpolated, not the glitch
    series.update(offline_fields(log.q, log.Ts, run.q_gated))
    present = present_samples(log)
    columns = gated_columns(robot)
    return EstimateSeries(
        log.t.copy(),
        robot.joint_names,
        series,
        run.rejected.copy(),
        run.saturated.copy(),
        gated=dict(zip(columns, (int(c) for c in run.gated), strict=True)),
        samples=dict(zip(columns, (int(c) for c in present), strict=True)),
        gated_rules={
            columns[c]: {RULES[r]: int(v) for r, v in enumerate(row) if v}
            for c, row in enumerate(run.gated_by_rule)
            if row.any()
        },
        gated_ticks={
            columns[c]: tuple(k for cc, k in run.gated_ticks if cc == c)
            for c in sorted({c for c, _ in run.gated_ticks})
        },
        restarts=len(run.restart_ticks),
        observer_q=run.observer_q,
        observer_theta=run.observer_theta,
        restart_ticks=tuple(run.restart_ticks),
        observer_signals=run.signals,
    )


#: Ticks of :func:`warm_up`'s throwaway pass.
WARM_UP_TICKS = 10


def warm_up(
    robot: SeaRobot,
    log: SeaLog,
    settings: EstimatorSettings | None = None,
    *,
    smooth: bool = False,
    signals: bool = False,
) -> None:
    """A throwaway pass of :func:`estimate_log` over the log's first WARM_UP_TICKS ticks, with
    the same settings and options: numba loads (or, after an install, compiles: 9 s against
    a 234 µs tick on init's xArm7) the estimator's kernels on their first call, so that a
    pass timed after this is the pass's time (``estimate``, ``run``: their µs per tick)."""
    estimate_log(
        robot, log.ticks(0, min(WARM_UP_TICKS, log.n_ticks)), settings, smooth=smooth,
        signals=signals,
    )  # fmt: skip


def estimate_log(
    robot: SeaRobot,
    log: SeaLog,
    settings: EstimatorSettings | None = None,
    *,
    smooth: bool = False,
    progress: Callable[[int, int], None] | None = None,
    signals: bool = False,
) -> EstimateSeries:
    """Run the online estimator over a log (the same code as in a control loop).

    With ``smooth`` (arm filter only), q̂, q̇̂, q̈̂ are then replaced by the Rauch–Tung–Striebel
    smoother's (zero lag, non-causal) and the τ_ext estimators that read them
    (``reads_filter``: DE, Eq. 9) are run again on them; MOB, RTOB, the baselines and the NIS
    stay those of the forward pass. With ``signals`` the observers' gain-independent terms
    are kept (``EstimateSeries.observer_signals``, :func:`run_estimator`).
    :func:`~.parallel.estimate_log_parallel` runs a long log in windows on several cores."""
    check_log(robot, log)
    run = run_estimator(robot, log, settings, smooth=smooth, progress=progress, signals=signals)
    return estimates_of_run(robot, log, run)
