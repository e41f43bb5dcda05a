"""The sensors layer's low-pass filter (sea_multilink.sensors.lowpass): the simulator's
accelerometer channel against scipy.signal's analogue Butterworth, the calibration's filter
against the simulator's, order 1 unchanged, and the config's filter_order checked."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from scipy.signal import butter, freqs, ss2tf

from sea_multilink.config import load_config
from sea_multilink.errors import ConfigError
from sea_multilink.sensors.lowpass import discrete_lowpass, filter_settled
from sea_multilink.sim.sensors import SampledChannel

TS = 1e-4  # [s] a fine tick, so that the discretisation's own lag (Ts/2) is small
FC = 50.0  # [Hz]


def _channel(order: int, Ts: float = TS, fc: float = FC) -> SampledChannel:
    """A noise-free, unquantised, unsaturated channel sampled every tick."""
    return SampledChannel(
        1, Ts, rate=np.array([1 / Ts]), noise=np.zeros(1), resolution=np.zeros(1),
        range_=np.array([1e9]), latency=np.zeros(1), bandwidth=np.array([fc]),
        rng=np.random.default_rng(0), filter_order=order,
    )  # fmt: skip


def _run(ch: SampledChannel, x: np.ndarray, Ts: float = TS) -> np.ndarray:
    out, y = np.empty(1), np.empty(len(x))
    for k, v in enumerate(x):
        ch.step(k * Ts, np.array([v]), out)
        y[k] = out[0]
    return y


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("f", [5.0, 50.0, 150.0])
def test_frequency_response_is_the_analogue_butterworth(order: int, f: float) -> None:
    """Steady-state gain and phase of the simulated sensor for a sine of f [Hz] equal
    scipy.signal's analogue Butterworth of the same order at ``bandwidth``; the tolerance is
    what the exact discretisation adds: the input held over the tick ending at the sample
    leads by half a tick (phase ω Ts / 2), and the hold's gain sinc(f Ts) differs from 1 by
    (π f Ts)² / 6 at most."""
    w = 2 * math.pi * f
    b, a = butter(order, 2 * math.pi * FC, analog=True)
    _, H = freqs(b, a, worN=[w])
    n_settle = int(10 / min(f, FC) / TS)  # ten periods of the slower of the two
    n = n_settle + int(5 / f / TS)
    t = np.arange(n) * TS
    y = _run(_channel(order), np.sin(w * t))[n_settle:]
    tt = t[n_settle:]
    ok = np.isfinite(y)  # the channel's sample clock may skip a tick (floating-point time)
    assert ok.mean() > 0.99
    y, tt = y[ok], tt[ok]
    c = np.linalg.lstsq(np.column_stack([np.sin(w * tt), np.cos(w * tt)]), y, rcond=None)[0]
    gain, phase = math.hypot(*c), math.atan2(c[1], c[0])
    half_tick = w * TS / 2
    assert abs(gain / abs(H[0]) - 1) < 2 * (math.pi * f * TS) ** 2 + 1e-6, (gain, abs(H[0]))
    # the measured phase minus the analogue one is the half-tick lead, to 2 % of it
    lead = phase - float(np.angle(H[0]))
    assert abs(lead - half_tick) < 0.02 * half_tick + 1e-6, (lead, half_tick)


@pytest.mark.parametrize("order", [1, 2])
def test_calibrations_filter_is_the_simulators(order: int) -> None:
    """filter_settled (what calibration applies to its prediction) equals the simulated
    channel's output on a random signal (settled on its first sample), and its transfer
    function equals scipy.signal.ss2tf of the discrete state space."""
    Ts, fc = 0.002, 40.0
    x = np.random.default_rng(1).normal(size=400).cumsum()
    y_sim = _run(_channel(order, Ts, fc), x, Ts)
    assert np.all(np.isfinite(y_sim))
    lp = discrete_lowpass(fc, order, Ts)
    np.testing.assert_allclose(filter_settled(x, lp), y_sim, rtol=0, atol=1e-10)
    r = order
    C = np.eye(1, r)
    bz, az = ss2tf(lp.A[:r, :r], lp.B[:r, None], C, np.zeros((1, 1)))
    b, a = lp.transfer_function()
    np.testing.assert_allclose(a, az, atol=1e-12)
    # y_k = C (A s_{k-1} + B x_k): ss2tf's C (zI - A)⁻¹ B times z (its leading zero dropped)
    np.testing.assert_allclose(b, bz[0][1:], atol=1e-12)


def test_order_1_is_the_first_order_filter_to_the_last_bit() -> None:
    """filter_order 1 runs exactly the arithmetic of the first-order filter the simulator had:
    y_k = a y_{k-1} + (1 - a) x_k, a = exp(-2π f_c Ts), y_0 = x_0."""
    Ts, fc = 0.002, 250.0
    x = np.random.default_rng(2).normal(size=300)
    a = math.exp(-2 * math.pi * fc * Ts)
    expect = np.empty_like(x)
    expect[0] = x[0]
    for k in range(1, len(x)):
        expect[k] = a * expect[k - 1] + (1.0 - a) * x[k]
    step = 1e-12  # an unquantised channel rounds to 1e-12 (sim/sensors.py)
    np.testing.assert_array_equal(_run(_channel(1, Ts, fc), x, Ts), np.round(expect / step) * step)


def test_filter_order_default_and_bad_value(tmp_path) -> None:
    """Default 1; any other value than 1 or 2 is the project's ConfigError naming the file,
    the key, the value and what is allowed."""
    cfg = load_config("paper_rig")
    assert all(a.filter_order == 1 for a in cfg.accelerometers)
    assert cfg.path is not None
    data = yaml.safe_load(cfg.path.read_text())
    data["accelerometers"][0]["filter_order"] = 4
    data["urdf"] = str((cfg.path.parent / data["urdf"]).resolve())
    bad = tmp_path / "rig4.yaml"
    bad.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as e:
        load_config(bad)
    text = str(e.value)
    assert "rig4.yaml" in text and "accelerometers[0].filter_order" in text, text
    assert "4" in text and "1" in text and "2" in text, text
