"""Link states from the encoder alone: the two baselines of the paper's Figure 15 (section 6.2).

- :class:`DifferentiationFilter` ("differentiation + filtering", online, causal): backward
  differences of the link encoder, each low-passed by a 2nd-order Butterworth. It delays q̇
  and q̈ (section 3.2); the MOB and RTOB of the paper take their q̇ from it.
  :func:`differentiate_filter_batch` gives the same numbers over a whole log.
- :func:`offline_smooth` ("offline smooth", non-causal): zero-phase Savitzky–Golay fits,
  the reference the paper compares the EKF with (no delay, loses the fastest components).

What is differentiated (online)::

    v_k   = (q_k - q_{k-1}) / Ts              backward difference of the encoder [rad/s]
    q̇_k   = LPF(v)_k                          LPF: 2nd-order Butterworth at ``cutoff`` Hz
    a_k   = (q̇_k - q̇_{k-1}) / Ts              backward difference of the *filtered* velocity
    q̈_k   = LPF(a)_k                          the same Butterworth (so q̈ passes two of them)

with v_0 = a_0 = 0 and the filters at rest at the first tick (the link is assumed at rest
when the filter starts). The returned q is the encoder reading itself (not filtered).

Default choices, for the paper's rig (Ts = 2 ms, 16-bit link encoder: step 96 µrad):

- ``cutoff`` 25 Hz (online). The raw difference jumps by one encoder step per tick,
  0.048 rad/s (quantisation noise std 0.020 rad/s; 17 rad/s² once more differenced). The
  Butterworth at 25 Hz, a tenth of the 250 Hz Nyquist frequency, keeps 0.3 % of that
  (high-frequency) noise's variance, leaving 0.0011 rad/s on q̇ and 0.09 rad/s² on q̈, and
  passes the rig's link mode (sqrt(K / J_link) = 27 rad/s, 4.3 Hz) with 0.04 % amplitude
  loss. The price is the delay the paper criticises: the Butterworth's group delay
  √2/(2π·25 Hz) = 9 ms plus Ts/2 = 1 ms of the backward difference for q̇ (5 ticks), twice
  that, 20 ms, for q̈. A higher cutoff shortens the delay in proportion and lets the noise
  grow about as cutoff^1.5 (q̇) and cutoff^2.5 (q̈).
- ``window_s`` 50 ms (offline, 25 samples at 2 ms), cubic: the window spans a fifth of the
  link mode's period, so the fit follows the vibration (at 4.3 Hz: 0.04 % amplitude loss on
  q̇, 3 % on q̈) while averaging the quantisation noise down to 0.0009 rad/s on q̇ and
  0.05 rad/s² on q̈, with no delay.

The noise figures are for a slow motion through the 16-bit quantiser (measured, not
asserted; the tests check the filters' responses exactly instead).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from sea_multilink.errors import InputError
from sea_multilink.estimation import observer_kernels

FloatArray = NDArray[np.float64]

#: Default Butterworth cut-off of the online filter [Hz] (module docstring).
DEFAULT_CUTOFF_HZ = 25.0
#: Default Savitzky–Golay window of the offline smoother [s] (module docstring).
DEFAULT_WINDOW_S = 0.05
#: Order of the online Butterworth low-pass.
BUTTERWORTH_ORDER = 2

__all__ = [
    "BUTTERWORTH_ORDER",
    "DEFAULT_CUTOFF_HZ",
    "DEFAULT_WINDOW_S",
    "DifferentiationFilter",
    "butterworth_lowpass",
    "differentiate_filter_batch",
    "offline_smooth",
    "savgol_window_length",
]


def _check_Ts(Ts: object) -> float:
    try:
        value = float(Ts)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"Ts must be a number of seconds > 0, got {Ts!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"Ts must be a finite number of seconds > 0, got {Ts!r}")
    return value


def _check_log(q: ArrayLike, name: str = "q") -> FloatArray:
    """(N, n) finite float64."""
    try:
        a = np.asarray(q, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InputError(f"{name} must be an array of floats: {e}") from None
    if a.ndim != 2 or a.shape[0] < 1 or a.shape[1] < 1:
        raise InputError(
            f"{name} must have shape (N, n_joints), one row per tick, got shape {a.shape} "
            "(for one joint pass q[:, None])"
        )
    if not np.isfinite(a).all():
        i, j = (int(v) for v in np.argwhere(~np.isfinite(a))[0])
        raise InputError(
            f"{name} has a non-finite value {a[i, j]} at row {i}, joint {j}; fill or cut the "
            "gaps first (the encoder has a sample at every tick)"
        )
    return a


def butterworth_lowpass(
    cutoff: float, Ts: float, order: int = BUTTERWORTH_ORDER
) -> tuple[FloatArray, FloatArray]:
    """Digital Butterworth low-pass (b, a) at ``cutoff`` [Hz] for the period Ts [s]
    (``scipy.signal.butter``, bilinear transform with pre-warping; a[0] = 1)."""
    Ts = _check_Ts(Ts)
    nyquist = 0.5 / Ts
    if not (isinstance(cutoff, int | float) and math.isfinite(cutoff) and 0 < cutoff < nyquist):
        raise InputError(
            f"cutoff must be a frequency in Hz with 0 < cutoff < Nyquist = {nyquist:g} Hz "
            f"(Ts = {Ts} s), got {cutoff!r}"
        )
    b, a = signal.butter(order, float(cutoff), btype="low", fs=1.0 / Ts)
    return np.asarray(b, dtype=np.float64), np.asarray(a, dtype=np.float64)


class DifferentiationFilter:
    """Online "differentiation + filtering" of the link encoder (Figure 15; module docstring).

    Args:
        Ts: tick period [s], > 0.
        cutoff: Butterworth cut-off [Hz], 0 < cutoff < 1/(2 Ts) (default 25 Hz).
        n: number of joints.

    ``step(q)`` returns (q, q̇, q̈) [rad, rad/s, rad/s²] for one tick, each (n,); per joint
    the filter state is kept in arrays (no Python loop over joints, no allocation with
    ``out=``).
    """

    def __init__(self, Ts: float, cutoff: float = DEFAULT_CUTOFF_HZ, n: int = 1):
        self.Ts = _check_Ts(Ts)
        if not isinstance(n, int | np.integer) or n < 1:
            raise InputError(f"n (number of joints) must be an integer >= 1, got {n!r}")
        self.n = int(n)
        self.cutoff = float(cutoff)
        self.b, self.a = butterworth_lowpass(cutoff, self.Ts)
        # (b0, b1, b2, a1, a2) / a0 and the biquads' states (s1, s2) per joint, (2, n)
        self._bq = np.concatenate([self.b, self.a[1:]]) / self.a[0]
        self._velocity = np.zeros((2, self.n))
        self._acceleration = np.zeros((2, self.n))
        self._q = np.zeros(self.n)
        self._dq = np.zeros(self.n)
        self._ddq = np.zeros(self.n)
        self._started = np.zeros(1, dtype=np.bool_)

    @property
    def dq(self) -> FloatArray:
        """The last q̇ [rad/s] (n,): the filter's own buffer, overwritten at the next tick."""
        return self._dq

    @property
    def ddq(self) -> FloatArray:
        """The last q̈ [rad/s²] (n,): the filter's own buffer, overwritten at the next tick."""
        return self._ddq

    @property
    def kernel_state(self) -> tuple[object, ...]:
        """The filter's coefficients and state in the argument order of
        :func:`~sea_multilink.estimation.observer_kernels.differentiation_tick` after q:
        (Ts, bq, s_velocity, s_acceleration, q, q̇, q̈, started), for compiled callers. The
        arrays are the filter's own and are only ever updated in place."""
        return (
            self.Ts, self._bq, self._velocity, self._acceleration, self._q, self._dq,
            self._ddq, self._started,
        )  # fmt: skip

    def reset(self) -> None:
        """Forget the past: the next tick starts again at rest."""
        self._velocity[:] = 0.0
        self._acceleration[:] = 0.0
        self._dq[:] = 0.0
        self._ddq[:] = 0.0
        self._started[0] = False

    def step(
        self, q: ArrayLike, out: tuple[FloatArray, FloatArray, FloatArray] | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """One tick of the link encoder q [rad], (n,).

        Returns:
            (q, q̇, q̈) [rad, rad/s, rad/s²], each (n,): written into ``out`` (three float64
            arrays of shape (n,)) if given, else new arrays.
        """
        try:
            x = np.asarray(q, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise InputError(f"q must be an array of floats: {e}") from None
        if x.shape != (self.n,):
            raise InputError(f"q must have shape ({self.n},), got shape {x.shape}")
        if not math.isfinite(x.dot(x)) and not np.isfinite(x).all():
            raise InputError(f"q has non-finite entries: {x.tolist()}")
        if out is None:
            out = (np.empty(self.n), np.empty(self.n), np.empty(self.n))
        elif len(out) != 3 or any(
            not isinstance(o, np.ndarray) or o.shape != (self.n,) or o.dtype != np.float64
            for o in out
        ):
            raise InputError(f"out must be three float64 arrays of shape ({self.n},)")
        for dst, src in zip(out, self.step_unchecked(x), strict=True):
            np.copyto(dst, src)
        return out

    def step_unchecked(self, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`step` without input checks, for inner loops (q: float64 (n,)); returns the
        filter's own (q, q̇, q̈) buffers, overwritten at the next tick."""
        observer_kernels.differentiation_tick(q, *self.kernel_state)
        return self._q, self._dq, self._ddq


def differentiate_filter_batch(
    q: ArrayLike, Ts: float, cutoff: float = DEFAULT_CUTOFF_HZ
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:class:`DifferentiationFilter` over a whole log, vectorised (``scipy.signal.lfilter``).

    Args:
        q: link encoder [rad], (N, n).
        Ts: tick period [s]. cutoff: Butterworth cut-off [Hz].

    Returns:
        (q, q̇, q̈) [rad, rad/s, rad/s²], each (N, n): the numbers the per-tick filter gives.
    """
    Q = _check_log(q)
    Ts = _check_Ts(Ts)
    b, a = butterworth_lowpass(cutoff, Ts)
    raw = np.diff(Q, axis=0, prepend=Q[:1]) / Ts
    dq = signal.lfilter(b, a, raw, axis=0)
    raw = np.diff(dq, axis=0, prepend=dq[:1]) / Ts
    ddq = signal.lfilter(b, a, raw, axis=0)
    return Q.copy(), dq, ddq


def savgol_window_length(window_s: float, Ts: float, polyorder: int = 3) -> int:
    """Samples in a Savitzky–Golay window of ``window_s`` [s]: L = 2m + 1 with
    m = floor(window_s / (2 Ts)), so that L·Ts is within one tick of window_s (0.05 s at
    2 ms: 25 samples).

    Raises InputError if L would not exceed ``polyorder`` + 1 (no smoothing left)."""
    Ts = _check_Ts(Ts)
    if not (isinstance(window_s, int | float) and math.isfinite(window_s) and window_s > 0):
        raise InputError(f"window_s must be a duration in seconds > 0, got {window_s!r}")
    half = math.floor(window_s / (2.0 * Ts) + 1e-9)
    length = 2 * half + 1
    if length <= polyorder + 1:
        raise InputError(
            f"window_s = {window_s} s is {length} samples at Ts = {Ts} s; a Savitzky–Golay fit "
            f"of order {polyorder} needs more than {polyorder + 1}: use window_s >= "
            f"{(polyorder + 2 + (polyorder % 2)) * Ts:g} s"
        )
    return length


def offline_smooth(
    q: ArrayLike, Ts: float, window_s: float = DEFAULT_WINDOW_S, polyorder: int = 3
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The paper's "offline smooth" (Figure 15): zero-phase Savitzky–Golay fits of the encoder.

    Each sample's window of :func:`savgol_window_length` samples is fitted by a polynomial of
    order ``polyorder`` (least squares) and the fit's value and first two derivatives are
    taken at the window's centre (``scipy.signal.savgol_filter``, deriv = 0, 1, 2,
    delta = Ts; the first and last half windows use the fit of the end window,
    mode ``"interp"``). Non-causal: no delay; polynomials up to ``polyorder`` pass exactly.

    Args:
        q: link encoder [rad], (N, n), finite, N >= the window length.
        Ts: tick period [s]. window_s: window span [s] (default 50 ms).
        polyorder: order of the local polynomial, >= 2 (q̈ is its second derivative).

    Returns:
        (q, q̇, q̈) [rad, rad/s, rad/s²], each (N, n).
    """
    Q = _check_log(q)
    if not isinstance(polyorder, int | np.integer) or polyorder < 2:
        raise InputError(f"polyorder must be an integer >= 2 (q̈ is needed), got {polyorder!r}")
    length = savgol_window_length(window_s, Ts, int(polyorder))
    N = Q.shape[0]
    if length > N:
        raise InputError(
            f"q has {N} samples, fewer than the Savitzky–Golay window of {length} samples "
            f"({window_s} s at Ts = {Ts} s); give a longer log or a shorter window_s"
        )
    Ts = float(Ts)
    out = tuple(
        np.asarray(
            signal.savgol_filter(Q, length, int(polyorder), deriv=d, delta=Ts, axis=0),
            dtype=np.float64,
        )
        for d in (0, 1, 2)
    )
    return out[0], out[1], out[2]
