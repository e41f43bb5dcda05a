"""``rig-sim``: the simulator served over the UDP wire protocol, as a separate process.

Lockstep with the host, so that a run is reproducible whatever the host's speed:

1. wait for a start datagram from an allowed host (default 127.0.0.1); its source address
   becomes the session's peer; reset the simulation to the initial pose; send tick 0;
2. wait for the command of the current tick from the peer; apply it, advance one Ts, send
   the next tick. A datagram from another address, failing the format's checks, not a
   command, or with another tick's sequence number is counted and dropped, never applied;
3. if no valid command comes within ``command_timeout`` [s], hold the last command for one
   tick (counted, and flagged in the next measurement) and advance, as a real device's own
   clock would;
4. a repeated start from the peer resends the current tick (nothing is reset: a host that
   restarts binds a new port, which is another peer, so it waits for the idle timeout);
5. a stop from the peer, or ``idle_timeout`` [s] without a valid command, ends the session
   (zero torque); the server waits for the next start.

A SimDriver does the simulation, so the numbers are those of the in-process path.
"""

from __future__ import annotations

import contextlib
import socket
import sys
import time
from collections.abc import Callable

import numpy as np

from sea_multilink.rig.driver import FloatArray
from sea_multilink.rig.protocol import COMMAND, FLAG_HELD, START, STOP, WireFormat
from sea_multilink.rig.sim_driver import SimDriver
from sea_multilink.robot import SeaRobot


class SimServer:
    """Serve a :class:`SimDriver` on UDP ``host:port`` (port 0: any free one).

    Args:
        robot, q0, contacts, seed: the simulated rig (see :class:`SimDriver`).
        host: address to bind (default loopback).
        allow: the address a start is accepted from (default: the bind address's loopback).
        command_timeout: wait for a tick's command before holding the last one [s].
        idle_timeout: end a session after this long without a valid command [s].
    """

    def __init__(
        self,
        robot: SeaRobot,
        *,
        q0: FloatArray | None = None,
        contacts: bool = True,
        seed: int | None = None,
        host: str = "127.0.0.1",
        port: int = 0,
        allow: str = "127.0.0.1",
        command_timeout: float = 0.02,
        idle_timeout: float = 2.0,
    ):
        self.driver = SimDriver(robot, q0, contacts=contacts, seed=seed)
        self.wire = WireFormat(robot.n, len(robot.sensor_names))
        self.allow = socket.gethostbyname(allow)
        self.command_timeout, self.idle_timeout = command_timeout, idle_timeout
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self._last_packet = b""
        self._closed = False
        self.counts = {"sessions": 0, "commands": 0, "held": 0, "dropped": 0}

    @property
    def port(self) -> int:
        return int(self.sock.getsockname()[1])

    def _send_tick(self, peer: tuple[str, int], seq: int, held: bool = False) -> None:
        meas = self.driver.read()
        flags = FLAG_HELD if held else 0
        self._last_packet = self.wire.measurement(seq, round(self.driver.t * 1e9), meas, flags)
        self._resend(peer)

    def _resend(self, peer: tuple[str, int]) -> None:
        with contextlib.suppress(OSError):  # host gone: the idle timeout ends the session
            self.sock.sendto(self._last_packet, peer)

    def serve_forever(self, log: Callable[[str], None] | None = None) -> None:
        """Serve sessions until the process is stopped."""
        say = log or (lambda s: print(s, file=sys.stderr, flush=True))
        # one tick first: compiling or loading the kernels takes seconds, not in a session
        self.driver.open()
        self.driver.read()
        self.driver.write(np.zeros(self.driver.robot.n))
        say(f"rig-sim: serving {self.driver.robot.config.name} on udp://"
            f"{self.sock.getsockname()[0]}:{self.port}")  # fmt: skip
        try:
            while True:
                peer = self._wait_start()
                self.counts["sessions"] += 1
                say(f"rig-sim: session from {peer[0]}:{peer[1]}")
                self._session(peer)
                say(f"rig-sim: session ended after {self.driver.counters()['ticks']} ticks "
                    f"({self.counts})")  # fmt: skip
        except OSError:
            if not self._closed:
                raise

    def close(self) -> None:
        """Stop serving (from another thread): closes the socket."""
        self._closed = True
        self.sock.close()

    def _wait_start(self) -> tuple[str, int]:
        self.sock.settimeout(None)
        while True:
            data, addr = self.sock.recvfrom(2048)
            packet = self.wire.decode(data)
            if addr[0] == self.allow and not isinstance(packet, str) and packet.kind == START:
                return addr
            self.counts["dropped"] += 1

    def _session(self, peer: tuple[str, int]) -> None:
        drv = self.driver
        drv.open()
        seq = 0
        self._send_tick(peer, seq)
        last_valid = time.monotonic()
        tick_start = time.monotonic()
        while True:
            now = time.monotonic()
            if now - last_valid > self.idle_timeout:
                drv.write(np.zeros(drv.robot.n))
                return
            wait = tick_start + self.command_timeout - now
            if wait <= 0:  # no command in time: hold the last one for this tick
                self.counts["held"] += 1
                seq += 1
                self._send_tick(peer, seq, held=True)  # read() holds the unanswered command
                tick_start = time.monotonic()
                continue
            self.sock.settimeout(wait)
            try:
                data, addr = self.sock.recvfrom(2048)
            except TimeoutError:
                continue
            packet = self.wire.decode(data)
            if addr != peer or isinstance(packet, str):
                self.counts["dropped"] += 1
                continue
            if packet.kind == STOP:
                drv.write(np.zeros(drv.robot.n))
                return
            if packet.kind == START:  # a repeated start: the host missed the tick, resend it
                self._resend(peer)
                continue
            if packet.kind != COMMAND or packet.seq != seq:
                self.counts["dropped"] += 1
                continue
            last_valid = time.monotonic()
            tau = self.wire.read_command(packet)
            if not np.isfinite(tau).all():
                self.counts["dropped"] += 1
                continue
            self.counts["commands"] += 1
            drv.write(tau)
            seq += 1
            self._send_tick(peer, seq)
            tick_start = time.monotonic()
