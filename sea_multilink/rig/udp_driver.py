"""The host end of the UDP wire protocol (:mod:`sea_multilink.rig.protocol`).

:class:`UdpDriver` binds to loopback (127.0.0.1, an ephemeral port) unless told otherwise
and talks to one configured device address. A datagram is dropped, counted by reason and
never used when it comes from any other address, fails the format's checks (length,
version, checksum, device shape), is not a measurement, or is out of sequence (its sequence
number is not above the last one accepted: a duplicate or a late, reordered packet). A
sequence number that jumps ahead is accepted; the ticks it skipped are counted as lost. A
measurement flagged "held" (the device ran the previous tick on its last command because ours
came late) is counted as ``device_held``.
"""

from __future__ import annotations

import socket
import time

import numpy as np

from sea_multilink.errors import InputError, RigConnectionError
from sea_multilink.measurement import Measurement
from sea_multilink.rig.driver import DeviceDescription, FloatArray
from sea_multilink.rig.protocol import (
    FLAG_HELD,
    MEASUREMENT,
    START,
    STOP,
    Packet,
    WireFormat,
    parse_address,
)


class UdpDriver:
    """A rig served over UDP (e.g. ``sea-multilink rig-sim`` or a microcontroller).

    Args:
        description: the device (joints, sensors); its shape must match the device's.
        address: the device, ``udp://HOST:PORT``.
        bind: local ``HOST:PORT`` (default 127.0.0.1, any free port).
        start_timeout: how long :meth:`open` waits for the first measurement [s].
    """

    def __init__(
        self,
        description: DeviceDescription,
        address: str,
        *,
        bind: str | None = None,
        start_timeout: float = 3.0,
    ):
        self.description = description
        self.wire = WireFormat(len(description.joints), len(description.sensors))
        host, port = parse_address(address)
        self.peer = (socket.gethostbyname(host), port)
        self.local = parse_address(bind) if bind is not None else ("127.0.0.1", 0)
        if bind is not None and self.local[1] == 0:
            raise InputError(f"bind address {bind!r} needs a port")
        self.start_timeout = start_timeout
        self._sock: socket.socket | None = None
        self._meas = description.empty_measurement()
        self._last_seq = -1
        self._last_t_ns = 0
        self._first: Packet | None = None
        self._counts = {
            "received": 0,
            "accepted": 0,
            "lost": 0,
            "device_held": 0,
            "dropped_peer": 0,
            "dropped_length": 0,
            "dropped_version": 0,
            "dropped_checksum": 0,
            "dropped_shape": 0,
            "dropped_kind": 0,
            "dropped_sequence": 0,
            "sent": 0,
            "send_failed": 0,
        }

    @property
    def local_address(self) -> tuple[str, int]:
        """The bound (host, port) (after :meth:`open`)."""
        assert self._sock is not None
        return self._sock.getsockname()  # type: ignore[no-any-return]

    def open(self) -> None:
        """Bind, send start until the device's first measurement (tick 0) arrives."""
        if self._sock is not None:
            return
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind(self.local)
        except OSError as e:
            sock.close()
            raise InputError(f"cannot bind UDP {self.local}: {e.strerror}") from None
        self._sock = sock
        self._last_seq = -1
        deadline = time.monotonic() + self.start_timeout
        while time.monotonic() < deadline:
            self._send(self.wire.control(START))
            packet = self._receive(min(0.2, max(deadline - time.monotonic(), 0.0)))
            if packet is not None:
                self._first = packet  # the first read returns it
                return
        self.close()
        raise RigConnectionError(
            f"no measurement from the device at udp://{self.peer[0]}:{self.peer[1]} within "
            f"{self.start_timeout} s of sending start (is rig-sim or the rig running there?)"
        )

    def _send(self, data: bytes) -> None:
        assert self._sock is not None
        try:
            self._sock.sendto(data, self.peer)
            self._counts["sent"] += 1
        except OSError:  # e.g. ECONNREFUSED reported for an earlier datagram: keep going,
            self._counts["send_failed"] += 1  # counted; the watchdog stops a dead link

    def _receive(self, timeout: float) -> Packet | None:
        """The next acceptable measurement packet within ``timeout`` [s], else None."""
        sock = self._sock
        assert sock is not None
        end = time.perf_counter() + timeout
        while True:
            remaining = end - time.perf_counter()
            if remaining <= 0:
                return None
            sock.settimeout(remaining)
            try:
                data, addr = sock.recvfrom(2048)
            except TimeoutError:
                return None
            except OSError:  # ICMP port unreachable from a dead device: same as no packet
                continue
            self._counts["received"] += 1
            if addr != self.peer:
                self._counts["dropped_peer"] += 1
                continue
            packet = self.wire.decode(data)
            if isinstance(packet, str):
                self._counts[f"dropped_{packet}"] += 1
                continue
            if packet.kind != MEASUREMENT:
                self._counts["dropped_kind"] += 1
                continue
            if packet.seq <= self._last_seq:
                self._counts["dropped_sequence"] += 1
                continue
            return packet

    def _accept(self, packet: Packet) -> None:
        if self._last_seq >= 0:
            self._counts["lost"] += packet.seq - self._last_seq - 1
        self._last_seq, self._last_t_ns = packet.seq, packet.t_ns
        self._counts["accepted"] += 1
        if packet.flags & FLAG_HELD:
            self._counts["device_held"] += 1
        self.wire.read_measurement(packet, self._meas)

    def read(self, timeout: float) -> Measurement | None:
        """The next measurement in sequence, or None if none within ``timeout`` [s]."""
        packet, self._first = self._first or self._receive(timeout), None
        if packet is None:
            return None
        self._accept(packet)
        return self._meas

    @property
    def seq(self) -> int:
        """Sequence number (tick) of the last measurement read."""
        return self._last_seq

    def write(self, tau_m: FloatArray) -> None:
        """Send τ_m [N·m] (n,) answering the last measurement."""
        self._send(self.wire.command(self._last_seq, self._last_t_ns, np.asarray(tau_m, float)))

    def close(self) -> None:
        """Command zero torque, send stop, close the socket (idempotent)."""
        if self._sock is None:
            return
        if self._last_seq >= 0:
            self.write(np.zeros(len(self.description.joints)))
        for _ in range(3):  # a stop is not acknowledged: a lost one must not matter
            self._send(self.wire.control(STOP, max(self._last_seq, 0)))
        self._sock.close()
        self._sock = None

    def counters(self) -> dict[str, int]:
        """Packets received, accepted, lost (sequence gaps), dropped by reason, sent."""
        return dict(self._counts)
