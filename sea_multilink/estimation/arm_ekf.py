"""One extended Kalman filter over every joint and every link sensor (the arm filter).

State: x = [q, q̇, q̈, dq̈/dt] of every joint, 4n entries, joint after joint. Process model: the
per-joint jerk-rate model of :mod:`sea_multilink.estimation.ekf` (Eq. 18) for each joint,
independent across joints, so A and Q are block diagonal with the blocks of
:func:`~sea_multilink.estimation.ekf.discretise` (exact: A = expm(F Ts), Van Loan Q, Eq. 23, 27).

Measurements of one tick: every link encoder (h = q_j) and every accelerometer axis that
delivered a usable sample, masked exactly as the per-joint bank masks them
(:func:`~sea_multilink.estimation.kernels.assemble`: no sample, non-finite, saturated). The
accelerometers' h(x) and H = ∂h/∂x are those of the whole tree
(:class:`sea_multilink.sensors.accel_model.TreeAccelModel`): a sensor on link i also
informs every joint upstream of i. Gyroscopes, where the robot has them, add three rows
each (:class:`sea_multilink.sensors.gyro_model.TreeGyroModel`: h = R_Sᵀ ω_link + b, H on
the upstream joints' q and q̇), masked the same way and read as of now (the delay model,
``delays``, is the accelerometers' only). Update: Joseph's form,
P = (I - K H) P (I - K H)ᵀ + K R Kᵀ, then symmetrised (P stays symmetric positive definite),
taken as scalar steps, which with a diagonal R equal the batch update
(:func:`~sea_multilink.estimation.kernels.joseph_update`).

Process noise matched to the innovations (``jerk_psd_window`` > 0; the config's default is
0.01 s, this class's 0): after each update, joint j's jerk density is λ_j σ_j²,
λ_j = clip(⟨NIS_j⟩ / ⟨n_used_j⟩, 1e-2, 1e2), the means exponentially weighted over the
window (covariance matching in its direct form: λ follows the ratio of the joint's
innovations to their predicted size; :func:`~sea_multilink.estimation.kernels.match_process_noise`).
A ringing link that the random walk at σ_j² cannot follow (arm3's shoulder after the
release: NIS 85 against its 4 degrees of freedom, docs/estimation.md) raises its λ within a
few ticks. Not consistent by construction: the NIS grows slower than 1/λ, so λ recovers only
part of a wrong density (1.33 of a factor 20, tests/test_jerk_matching.py). The smoother
replays it exactly (its state is in each checkpoint).

Diagnostics of the last update: the NIS per joint (over that joint's encoder
and the sensors on its link, with the marginal innovation covariance of those entries: a χ²
with ``n_used`` degrees of freedom, so the same figure as the bank's), and the NIS per sensor
(``nis_encoder`` (n,), ``nis_accel`` (n_sensors,), ``nis_gyro`` (n_gyros,)).

With ``record=True`` the forward pass keeps what Rauch–Tung–Striebel smoothing needs
(:meth:`smooth`) in memory that grows with the log's length only by its measurements (z and
the mask, 9 bytes per entry and tick: 0.25 kB per tick for the Panda, 0.45 GB for an hour at
500 Hz) and a checkpoint of (x, P) every ``block`` ticks. :meth:`smooth` replays each block
from its checkpoint (the same kernels, so the same numbers as the forward pass), keeping
its priors and posteriors, and runs the smoother back through it (one compiled call per
block, :func:`~sea_multilink.estimation.kernels.smooth_block`): memory O(block · (4n)²)
instead of one (4n)² gain per tick (an hour-long Panda log at 500 Hz: 11 GB of gains), at
the price of a second forward pass. A filter (re)initialised mid-log (the estimator's
restart after a long gated stretch) starts a new segment, smoothed on its own.
"""

from __future__ import annotations

import copy
import itertools
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from sea_multilink.errors import InputError
from sea_multilink.estimation import kernels
from sea_multilink.estimation.ekf import delay_groups, discretise
from sea_multilink.sensors.accel_model import TreeAccelModel
from sea_multilink.sensors.gyro_model import TreeGyroModel

FloatArray = NDArray[np.float64]

#: Bounds of the innovation-matched jerk-density scale λ_j (two decades either side of the
#: configured density; on the bundled arms λ stays inside them, docs/estimation.md).
JERK_SCALE_BOUNDS = (1e-2, 1e2)


def pack(
    arrays: list[NDArray[Any]], dtype: type[np.generic]
) -> tuple[NDArray[Any], NDArray[np.int64]]:
    """Copy arrays (each of at most 4 dimensions) into one contiguous buffer of ``dtype``.

    Returns the buffer and its layout (len(arrays), 6): per array the offset, size and shape
    (padded with 1s), as the compiled side reads it back
    (:func:`~sea_multilink.estimation.kernels.arm_tick`; the arrays to use from then on are
    views of the buffer, :func:`_views`: the buffer is what the kernel writes)."""
    sizes = [a.size for a in arrays]
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    buffer = np.zeros(int(offsets[-1]), dtype)
    layout = np.ones((len(arrays), 6), dtype=np.int64)
    for j, a in enumerate(arrays):
        assert a.ndim <= 4
        layout[j, 0], layout[j, 1] = offsets[j], a.size
        layout[j, 2 : 2 + a.ndim] = a.shape
        buffer[offsets[j] : offsets[j + 1]] = a.ravel()
    return buffer, layout


def _flat(t: tuple[object, ...]) -> list[NDArray[Any]]:
    """The arrays of a nested tuple, depth first."""
    return [b for a in t for b in (_flat(a) if isinstance(a, tuple) else [a])]  # type: ignore[misc]


def _views(
    buffer: NDArray[Any], layout: NDArray[np.int64], shapes: list[tuple[int, ...]]
) -> list[NDArray[Any]]:
    """The arrays :func:`pack` laid out in ``buffer`` (its ``layout`` rows: offset, size, ...),
    as views of their ``shapes``."""
    return [
        buffer[o : o + size].reshape(shape)
        for (o, size), shape in zip(layout[:, :2].tolist(), shapes, strict=True)
    ]


class ArmEKF:
    """The arm filter (4n states) in the measurement layout of the per-joint bank.

    Args:
        Ts: sample period [s].
        jerk_psd: σ² per joint (n,) [rad²/s⁷].
        R: measurement variances (n, m) in the bank's layout: column 0 the encoder of joint j,
            columns col[k]:col[k]+3 of row joint[k] the axes of sensor k.
        tree: the whole-tree accelerometer model.
        joint, col: for each sensor, the row and first column of its axes in that layout.
        record: keep the forward pass for :meth:`smooth`.
        delays: how late each sensor's reading is [s] (k,) (``sensors.lowpass.reading_delay``);
            each is predicted at the state that long ago under the jerk model
            (``ekf.backshift``). Default: none (every reading taken as of now).
        block: ticks between the checkpoints of a recorded pass (memory against the block's
            replay; module docstring).
        gyro: the whole-tree gyro model, or None (no gyros: the filter is exactly the
            accelerometer-only one). gyro_row, gyro_col: each gyro's row and first column of
            its axes in the layout (columns the accelerometers do not use).
        jerk_psd_window: the window of the innovation-matched scaling of ``jerk_psd`` [s]
            (module docstring); 0: the densities stay as given.
    """

    def __init__(
        self,
        Ts: float,
        jerk_psd: FloatArray,
        R: FloatArray,
        tree: TreeAccelModel,
        joint: NDArray[np.int64],
        col: NDArray[np.int64],
        record: bool = False,
        block: int = 1024,
        delays: FloatArray | None = None,
        gyro: TreeGyroModel | None = None,
        gyro_row: NDArray[np.int64] | None = None,
        gyro_col: NDArray[np.int64] | None = None,
        jerk_psd_window: float = 0.0,
    ):
        n, m = R.shape
        self.n, self.m, N = n, m, 4 * n
        self.A = np.zeros((N, N))
        self.Q = np.zeros((N, N))
        for i, s in enumerate(np.broadcast_to(jerk_psd, (n,))):
            A, Q = discretise(Ts, float(s))
            self.A[4 * i : 4 * i + 4, 4 * i : 4 * i + 4] = A
            self.Q[4 * i : 4 * i + 4, 4 * i : 4 * i + 4] = Q
        self._A_blocks = np.array([self.A[4 * i : 4 * i + 4, 4 * i : 4 * i + 4] for i in range(n)])
        self._Q_blocks = np.array([self.Q[4 * i : 4 * i + 4, 4 * i : 4 * i + 4] for i in range(n)])
        # the scaling of the process noise (kernels.match_process_noise): Q_j = λ_j Q0_j
        self._Q0_blocks = self._Q_blocks.copy()
        if not (jerk_psd_window >= 0.0 and np.isfinite(jerk_psd_window)):
            raise InputError(
                f"estimation.jerk_psd_window is {jerk_psd_window!r}; allowed: a finite "
                "window >= 0 [s] (0: the jerk densities stay fixed)"
            )
        gain = -np.expm1(-Ts / jerk_psd_window) if jerk_psd_window > 0 else 0.0
        self._adapt_gain = np.array([gain, *JERK_SCALE_BOUNDS])
        self._adapt = np.ones((3, n))  # mean NIS, mean entries used, λ per joint
        self._x_post = np.zeros(N)
        self._P_post = np.zeros((N, N))
        self.R = np.asarray(R, float)
        self.tree = tree
        self.joint, self.col = joint, col
        # the sensors' delay groups: one tree evaluation per distinct delay (arm_measurement)
        k = len(joint)
        self.delays = np.zeros(k) if delays is None else np.asarray(delays, float).reshape(k)
        Phi, delay_group = delay_groups(self.delays)
        self.gyro = gyro
        # the gyros' own arrays only: the kinematic recursion's are the accelerometers'
        # (model[:15] of arm_measurement), so a robot without gyros passes 7 empty arrays
        if gyro is not None:
            assert gyro_row is not None and gyro_col is not None
            gyro_args = (*gyro.kernel_args[15:], gyro_row, gyro_col)
        else:  # no gyros: empty arrays of the kernel's types (gyro_rows returns at once)
            none_i = np.zeros(0, dtype=np.int64)
            gyro_row = gyro_col = none_i
            gyro_args = (
                none_i, np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros((0, 3)),
                np.zeros((0, 3, 3, n)), none_i, none_i,
            )  # fmt: skip
        self._model = (
            *tree.kernel_args,
            col,
            Phi,
            delay_group,
            np.zeros_like(tree.h),
            np.zeros_like(tree.H),
            gyro_args,
        )
        self.x = np.zeros((n, 4))  # (q, q̇, q̈, q⃛) per joint, always updated in place
        self.P = np.zeros((N, N))
        # measurement layout (n, m) -> state columns
        self._h = np.zeros((n, m))
        self._H = np.zeros((n, m, N))
        for j in range(n):
            self._H[j, 0, 4 * j] = 1.0
        # entry -> sensor group: 0..n-1 encoders, n + k accelerometer k, n + k_acc + s gyro s
        group = np.full((n, m), -1, dtype=np.int64)
        group[:, 0] = np.arange(n)
        for k, (j, c) in enumerate(zip(joint, col, strict=True)):
            group[j, c : c + 3] = n + k
        for s, (j, c) in enumerate(zip(gyro_row, gyro_col, strict=True)):
            group[j, c : c + 3] = n + len(joint) + s
        self._group = group.ravel()
        self._row_joint = np.repeat(np.arange(n), m)
        self.nis = np.zeros(n)
        self.n_used = np.zeros(n, dtype=np.int64)
        self._nis_groups = np.zeros(n + len(joint) + len(gyro_row))  # views of it: _packed
        self.record = record
        self.block = int(block)
        # the recorded pass: every tick's z and mask; (tick, x, P) before each block's first
        # prediction; the ticks at which a segment (an initialisation) starts
        self._n_recorded = 0
        self._z_log = np.empty((0, n, m))  # grown by doubling
        self._used_log = np.empty((0, n, m), dtype=bool)
        self._checkpoints: list[tuple[int, FloatArray, FloatArray, FloatArray]] = []
        self._segments: list[int] = []
        self._packed()

    #: The filter's own arrays in the packed buffers, in the order arm_tick unpacks them.
    _OWN_FLOATS = (
        "_A_blocks", "_Q_blocks", "x", "P", "R", "_h", "_H", "_x_post", "_P_post", "nis",
        "_nis_groups", "_Q0_blocks", "_adapt", "_adapt_gain",
    )  # fmt: skip
    _OWN_INTS = ("_row_joint", "_group", "n_used")

    def _packed(self) -> None:
        """Every array the compiled tick reads or writes into two buffers, float64 and int64
        (:func:`pack`; the attributes become views there, :meth:`_bind`): the tick is then a
        call with 6 arguments instead of 52 (:func:`~sea_multilink.estimation.kernels.
        arm_tick`, which unpacks them in this order: the filter's own arrays, then those of
        ``_model`` in its tuple order). The model's arrays are copies of the tree models'
        (whose own scratch the filter then leaves alone)."""
        model = _flat(self._model)
        floats = [getattr(self, a) for a in self._OWN_FLOATS]
        floats += [a for a in model if a.dtype == np.float64]
        ints = [getattr(self, a) for a in self._OWN_INTS]
        ints += [a for a in model if a.dtype != np.float64]
        assert len(floats) + len(ints) == len(self._OWN_FLOATS) + len(self._OWN_INTS) + len(model)
        self._f, self._f_layout = pack(floats, np.float64)
        self._i, self._i_layout = pack(ints, np.int64)
        self._shapes = ([a.shape for a in floats], [a.shape for a in ints])
        self._bind()

    def _bind(self) -> None:
        """Make the attributes views of the packed buffers again (after :meth:`_packed`, and
        in a copy: a deep copy of a numpy view is a new array, no longer the buffer the kernel
        writes)."""
        fv = _views(self._f, self._f_layout, self._shapes[0])
        iv = _views(self._i, self._i_layout, self._shapes[1])
        for name, view in zip(self._OWN_FLOATS, fv, strict=False):
            setattr(self, name, view)
        for name, view in zip(self._OWN_INTS, iv, strict=False):
            setattr(self, name, view)
        rest_f, rest_i = iter(fv[len(self._OWN_FLOATS) :]), iter(iv[len(self._OWN_INTS) :])

        def views(t: tuple[object, ...]) -> tuple[object, ...]:
            return tuple(
                views(a) if isinstance(a, tuple)
                else next(rest_f) if a.dtype == np.float64  # type: ignore[attr-defined]
                else next(rest_i)
                for a in t
            )  # fmt: skip

        self._model = views(self._model)
        n, k = self.n, len(self.joint)
        self.nis_encoder = self._nis_groups[:n]  # views: the update writes _nis_groups
        self.nis_accel = self._nis_groups[n : n + k]
        self.nis_gyro = self._nis_groups[n + k :]

    def _bound(self) -> list[NDArray[Any]]:
        """The attributes that are views of the packed buffers (:meth:`_bind`), in its order."""
        own = [getattr(self, a) for a in (*self._OWN_FLOATS, *self._OWN_INTS)]
        return [*own, *_flat(self._model), self.nis_encoder, self.nis_accel, self.nis_gyro]

    def __deepcopy__(self, memo: dict[int, Any]) -> ArmEKF:
        """A deep copy whose attributes are views of its own buffers (and every other copied
        object that held one of this filter's arrays gets the copy's view: the memo)."""
        new = object.__new__(type(self))
        memo[id(self)] = new
        for key, value in self.__dict__.items():
            setattr(new, key, copy.deepcopy(value, memo))
        new._bind()
        for old, view in zip(self._bound(), new._bound(), strict=True):
            memo[id(old)] = view
        return new

    def initialise(self, x0: FloatArray, P0_blocks: FloatArray) -> None:
        """x0 (n, 4); P0_blocks (n, 4, 4): block-diagonal initial covariance."""
        self.x[:] = np.asarray(x0, float).reshape(self.n, 4)
        self.P[:] = scipy.linalg.block_diag(*P0_blocks)
        self._set_scale(np.ones((3, self.n)))
        if self.record:
            self._segments.append(self._n_recorded)

    @property
    def jerk_scale(self) -> FloatArray:
        """λ_j per joint (n,): the jerk density the next prediction uses is λ_j σ_j² (1
        without ``jerk_psd_window``). A view, updated by :meth:`tick`."""
        return self._adapt[2]

    def _set_scale(self, adapt: FloatArray) -> None:
        """Restore the scaling's state (3, n) and the Q it implies (the kernel's product)."""
        self._adapt[:] = adapt
        self._Q_blocks[:] = self._adapt[2][:, None, None] * self._Q0_blocks

    def predict(self) -> None:
        """x⁻ = A x, P⁻ = A P Aᵀ + Q (Eq. 22), block by block."""
        kernels.block_predict(self._A_blocks, self._Q_blocks, self.x, self.P)

    def measurement(self) -> None:
        """h(x⁻) and H at the prior, in the bank's layout (n, m) and (n, m, 4n)."""
        kernels.arm_measurement(self.x, self._model, self._h, self._H)

    @property
    def predicted(self) -> tuple[FloatArray, FloatArray]:
        """h (n, m) and H = ∂h/∂x (n, m, 4n) of the last :meth:`measurement`, in the bank's
        layout (the filter's own buffers)."""
        return self._h, self._H

    def correct(self, z: FloatArray, used: NDArray[np.bool_]) -> tuple[FloatArray, FloatArray]:
        """Posterior (x (n, 4), P (4n, 4n)) from the prior and the used entries of z (n, m);
        the prior stays (commit with :meth:`commit`). Diagnostics are updated."""
        self.measurement()
        return self.update(z, used)

    def update(self, z: FloatArray, used: NDArray[np.bool_]) -> tuple[FloatArray, FloatArray]:
        """:meth:`correct` with h and H already evaluated by :meth:`measurement`."""
        self.joseph(self.x.ravel(), self.P, self._H, z, used, self._x_post, self._P_post)
        return self._x_post.reshape(self.n, 4), self._P_post

    def joseph(
        self,
        x: FloatArray,
        P: FloatArray,
        H: FloatArray,
        z: FloatArray,
        used: NDArray[np.bool_],
        x_out: FloatArray,
        P_out: FloatArray,
    ) -> None:
        """The Joseph update (:func:`~sea_multilink.estimation.kernels.joseph_update`) of a
        prior x (S,), P (S, S) whose measurement Jacobian in this filter's layout is H
        (n, m, S), with this filter's last h (:meth:`measurement`), R and entry groups; the
        posterior into x_out, P_out, the NIS into this filter's diagnostics. S = 4n for this
        filter; the model-based arm filter (:mod:`.arm_dynamics_ekf`) updates its own state
        through it."""
        self.n_used[:] = used.sum(axis=1)
        if not used.any():  # nothing measured this tick: the posterior is the prior
            self.nis[:] = 0.0
            self._nis_groups[:] = 0.0
            x_out[:], P_out[:] = x, P
            return
        kernels.joseph_update(
            x, P, z, self._h, H, used, self.R, self._row_joint, self._group,
            len(self._nis_groups), x_out, P_out, self.nis, self._nis_groups,
        )  # fmt: skip

    def tick(self, z: FloatArray, used: NDArray[np.bool_]) -> bool:
        """Prediction, correction on the used entries of z (n, m) and the commit of a finite
        posterior, in one compiled call (:func:`~sea_multilink.estimation.kernels.arm_tick`);
        returns False (the prior kept) when the posterior had a non-finite entry. With
        ``record``, the tick's measurements and the block's checkpoint are kept first, for
        :meth:`smooth` to replay with the same kernels."""
        if self.record:
            k = self._n_recorded
            start = self._segments[-1] if self._segments else 0
            if (k - start) % self.block == 0:
                self._checkpoints.append((k, self.x.copy(), self.P.copy(), self._adapt.copy()))
            if k == len(self._z_log):
                grow = max(k, 1024)
                self._z_log = np.concatenate([self._z_log, np.empty((grow, self.n, self.m))])
                self._used_log = np.concatenate(
                    [self._used_log, np.zeros((grow, self.n, self.m), dtype=bool)]
                )
            self._z_log[k], self._used_log[k] = z, used
            self._n_recorded = k + 1
        return bool(kernels.arm_tick(self._f, self._f_layout, self._i, self._i_layout, z, used))

    def commit(self, x: FloatArray, P: FloatArray) -> None:
        """Accept a posterior from :meth:`correct`."""
        self.x[:] = x
        self.P[:] = P

    def smooth(self) -> FloatArray:
        """Rauch–Tung–Striebel means of the recorded pass, (N, n, 4):
        x̂_k^s = x_k⁺ + C_k (x̂_{k+1}^s - x_{k+1}⁻), C_k = P_k⁺ Aᵀ (P_{k+1}⁻)⁻¹, each segment
        on its own, each block replayed from its checkpoint, last block first (module
        docstring), one compiled call per block
        (:func:`~sea_multilink.estimation.kernels.smooth_block`). The filter's state (x, P,
        the process-noise scaling) is restored afterwards; its diagnostics (NIS, h, H) are
        those of the replay's last tick until the next :meth:`tick`."""
        if not self.record:
            raise RuntimeError("ArmEKF.smooth needs record=True")
        N, S = self._n_recorded, 4 * self.n
        out = np.empty((N, S))
        saved = self.x.copy(), self.P.copy(), self._adapt.copy()
        starts = set(self._segments)
        bounds = [c[0] for c in self._checkpoints] + [N]
        longest = max((b - a for a, b in itertools.pairwise(bounds)), default=0)
        priors_x, posts_x = np.empty((longest, S)), np.empty((longest, S))
        priors_P, posts_P = np.empty((longest, S, S)), np.empty((longest, S, S))
        after, after_P = np.zeros((2, S)), np.zeros((S, S))
        has_after = False
        for c in range(len(self._checkpoints) - 1, -1, -1):
            k0, x0, P0, adapt0 = self._checkpoints[c]
            k1 = bounds[c + 1]
            if k1 in starts or k1 == N:
                has_after = False  # the block ends its segment
            self.x[:], self.P[:] = x0, P0
            self._set_scale(adapt0)
            kernels.smooth_block(
                self._A_blocks, self._Q_blocks, self.x, self.P, self._model,
                self._z_log[k0:k1], self._used_log[k0:k1], self.R, self._row_joint,
                self._group, self._h, self._H, self._x_post, self._P_post, self.nis,
                self._nis_groups, self.n_used, self._Q0_blocks, self._adapt, self._adapt_gain,
                priors_x, priors_P, posts_x, posts_P, after, after_P, has_after, out[k0:k1],
            )  # fmt: skip
            has_after = True
        self.x[:], self.P[:] = saved[:2]
        self._set_scale(saved[2])
        return out.reshape(N, self.n, 4)
