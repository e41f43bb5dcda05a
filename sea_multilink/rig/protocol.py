"""The rig's UDP wire format: one datagram per tick each way (byte layout in docs/rig.md).

Every datagram is little-endian: a 20-byte header, a body that depends on the kind, and the
CRC-32 (zlib.crc32) of everything before it::

    offset size  field
    0      2     magic b"SE"
    2      1     version (PROTOCOL_VERSION)
    3      1     kind: 1 measurement (device -> host), 2 command (host -> device),
                 3 start (host -> device), 4 stop (host -> device)
    4      1     n_joints
    5      1     n_sensors (accelerometers)
    6      2     flags: bit 0 (measurement) = the device held its last command over the
                 previous tick because this tick's command had not come in time; others 0
    8      4     sequence number (uint32): the tick; a command carries its measurement's
    12     8     timestamp (uint64) [ns]: device time of the tick (echoed by a command)

    measurement body: q (n × float64) [rad], θ (n × float64) [rad],
                      acc (3 n_sensors × float32) [m/s²], acc valid mask (uint32, bit s =
                      sensor s has a new sample), τ_ext_ref (n × float32) [N·m],
                      τ_ext_ref valid mask (uint32, bit j)
    command body:     τ_m (n × float32) [N·m]
    start, stop:      empty

Encoders travel as float64 (no loss); accelerometers, torque sensor and command as float32
(relative quantisation 2⁻²⁴ ≈ 6e-8, far below any of those sensors' noise). The masks limit a
device to 32 joints and 32 accelerometers.

:meth:`WireFormat.decode` checks, in this order: the length against the header's kind and
sizes, the magic and version, the checksum; a datagram failing any check is rejected with
the reason (counted by the drivers, never applied).
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sea_multilink.errors import InputError
from sea_multilink.measurement import Measurement

FloatArray = NDArray[np.float64]

PROTOCOL_VERSION = 1
MAGIC = b"SE"
MEASUREMENT, COMMAND, START, STOP = 1, 2, 3, 4
KINDS = {MEASUREMENT: "measurement", COMMAND: "command", START: "start", STOP: "stop"}
FLAG_HELD = 1  # measurement flag: the previous tick ran on a held command

_HEADER = struct.Struct("<2sBBBBHIQ")
_CRC = struct.Struct("<I")
_MASK = struct.Struct("<I")
HEADER_SIZE = _HEADER.size  # 20
CRC_SIZE = _CRC.size  # 4
MAX_CHANNELS = 32


@dataclass
class Packet:
    """A decoded datagram's header (the body stays in ``data``)."""

    kind: int
    seq: int
    t_ns: int
    data: bytes
    flags: int = 0


class WireFormat:
    """Encoder and checking decoder for a device of ``n`` joints and ``n_sensors``
    accelerometers."""

    def __init__(self, n: int, n_sensors: int):
        if not (1 <= n <= MAX_CHANNELS and 0 <= n_sensors <= MAX_CHANNELS):
            raise InputError(
                f"the wire format carries 1..{MAX_CHANNELS} joints and 0..{MAX_CHANNELS} "
                f"accelerometers, got {n} joints and {n_sensors} accelerometers"
            )
        self.n, self.ns = n, n_sensors
        self._meas_body = struct.Struct(f"<{2 * n}d{3 * n_sensors}fI{n}fI")
        self._cmd_body = struct.Struct(f"<{n}f")
        self.sizes = {
            MEASUREMENT: HEADER_SIZE + self._meas_body.size + CRC_SIZE,
            COMMAND: HEADER_SIZE + self._cmd_body.size + CRC_SIZE,
            START: HEADER_SIZE + CRC_SIZE,
            STOP: HEADER_SIZE + CRC_SIZE,
        }
        self._bits_n = 1 << np.arange(n, dtype=np.int64)
        self._bits_s = 1 << np.arange(n_sensors, dtype=np.int64)
        self._all_n, self._all_s = (1 << n) - 1, (1 << n_sensors) - 1  # masks: every sample

    # ------------------------------------------------------------------ encoding
    def _seal(self, kind: int, seq: int, t_ns: int, body: bytes, flags: int = 0) -> bytes:
        head = _HEADER.pack(MAGIC, PROTOCOL_VERSION, kind, self.n, self.ns, flags, seq, t_ns)
        data = head + body
        return data + _CRC.pack(zlib.crc32(data))

    def measurement(self, seq: int, t_ns: int, meas: Measurement, flags: int = 0) -> bytes:
        """The measurement datagram of tick ``seq`` at device time ``t_ns`` [ns]."""
        # plain floats into struct (a numpy array unpacked with * costs a numpy scalar each)
        acc_rows = meas.acc.tolist()
        ref = meas.tau_ext_ref.tolist()
        acc: list[float] = []
        acc_mask = ref_mask = 0
        for i, row in enumerate(acc_rows):
            if all(math.isfinite(a) for a in row):
                acc += row
                acc_mask |= 1 << i
            else:
                acc += (0.0, 0.0, 0.0)
        for j, r in enumerate(ref):
            if math.isfinite(r):
                ref_mask |= 1 << j
            else:
                ref[j] = 0.0
        body = self._meas_body.pack(
            *meas.q.tolist(), *meas.theta.tolist(), *acc, acc_mask, *ref, ref_mask
        )
        return self._seal(MEASUREMENT, seq, t_ns, body, flags)

    def command(self, seq: int, t_ns: int, tau_m: FloatArray) -> bytes:
        """The command datagram answering measurement ``seq`` (τ_m [N·m], (n,))."""
        return self._seal(COMMAND, seq, t_ns, self._cmd_body.pack(*tau_m.tolist()))

    def control(self, kind: int, seq: int = 0) -> bytes:
        """A start or stop datagram."""
        return self._seal(kind, seq, 0, b"")

    # ------------------------------------------------------------------ decoding
    def decode(self, data: bytes) -> Packet | str:
        """The packet, or the reason it is rejected: "length", "version" (magic or
        version), "checksum" or "shape" (joint or sensor count of another device)."""
        if len(data) < HEADER_SIZE + CRC_SIZE:
            return "length"
        magic, version, kind, n, ns, flags, seq, t_ns = _HEADER.unpack_from(data)
        if magic != MAGIC or version != PROTOCOL_VERSION:
            return "version"
        if len(data) != self.sizes.get(kind, -1):
            return "length"
        (crc,) = _CRC.unpack_from(data, len(data) - CRC_SIZE)
        if crc != zlib.crc32(memoryview(data)[: len(data) - CRC_SIZE]):
            return "checksum"
        if n != self.n or ns != self.ns:
            return "shape"
        return Packet(kind, seq, t_ns, data, flags)

    def read_measurement(self, packet: Packet, meas: Measurement) -> None:
        """Fill ``meas`` from a measurement packet (NaN where the masks say no sample)."""
        n, ns, data = self.n, self.ns, packet.data
        meas.t = packet.t_ns * 1e-9
        enc = np.frombuffer(data, "<f8", 2 * n, HEADER_SIZE)
        meas.q[:] = enc[:n]
        meas.theta[:] = enc[n:]
        i = HEADER_SIZE + 16 * n  # accelerometers, then their mask, then τ_ext_ref and its mask
        meas.acc[:] = np.frombuffer(data, "<f4", 3 * ns, i).reshape(ns, 3)
        (acc_mask,) = _MASK.unpack_from(data, i + 12 * ns)
        if acc_mask != self._all_s:
            meas.acc[(acc_mask & self._bits_s) == 0] = np.nan
        i += 12 * ns + 4
        meas.tau_ext_ref[:] = np.frombuffer(data, "<f4", n, i)
        (ref_mask,) = _MASK.unpack_from(data, i + 4 * n)
        if ref_mask != self._all_n:
            meas.tau_ext_ref[(ref_mask & self._bits_n) == 0] = np.nan

    def read_command(self, packet: Packet) -> FloatArray:
        """τ_m [N·m] (n,) of a command packet."""
        return np.array(self._cmd_body.unpack_from(packet.data, HEADER_SIZE), dtype=float)


def parse_address(text: str, default_host: str = "127.0.0.1") -> tuple[str, int]:
    """``udp://HOST:PORT`` or ``HOST:PORT`` or ``PORT`` -> (host, port)."""
    s = text.removeprefix("udp://")
    host, _, port = s.rpartition(":")
    try:
        p = int(port)
    except ValueError:
        p = -1
    if not 0 < p < 65536:
        raise InputError(
            f"address {text!r} is not udp://HOST:PORT with a port in 1..65535 "
            "(e.g. udp://127.0.0.1:9870)"
        )
    return host or default_host, p
