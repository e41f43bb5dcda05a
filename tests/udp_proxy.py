"""A UDP proxy between the runner (host) and rig-sim (device) that drops, reorders and
corrupts datagrams on purpose (rig tests)."""

from __future__ import annotations

import socket
import threading
from collections.abc import Callable


class Proxy:
    """Host <-> proxy front (127.0.0.1:front_port) <-> proxy back <-> device.

    Args:
        device: (host, port) of the device.
        drop: f(direction, index) -> True to drop that datagram; direction "up" (host to
            device) or "down" (device to host), index counts datagrams of that direction.
        hold: f(index) -> True to hold that device datagram and deliver it after the next
            one (reordering).
    """

    def __init__(
        self,
        device: tuple[str, int],
        drop: Callable[[str, int], bool] | None = None,
        hold: Callable[[int], bool] | None = None,
    ):
        self.device = device
        self.drop = drop or (lambda d, i: False)
        self.hold = hold or (lambda i: False)
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind(("127.0.0.1", 0))
        self.host: tuple[str, int] | None = None
        self.counts = {"up": 0, "down": 0, "dropped": 0, "held": 0}
        self.last_up: bytes | None = None  # the last datagram the host sent
        self.last_command: bytes | None = None  # the last command datagram (kind byte 2)
        self.last_down: bytes | None = None
        self._held: bytes | None = None
        self._stop = threading.Event()
        self._threads = [
            threading.Thread(target=self._up, daemon=True),
            threading.Thread(target=self._down, daemon=True),
        ]
        for t in self._threads:
            t.start()

    @property
    def address(self) -> str:
        return f"udp://127.0.0.1:{self.front.getsockname()[1]}"

    def _up(self) -> None:
        self.front.settimeout(0.05)
        while not self._stop.is_set():
            try:
                data, addr = self.front.recvfrom(4096)
            except (TimeoutError, OSError):
                continue
            self.host = addr
            self.last_up = data
            if len(data) > 3 and data[3] == 2:
                self.last_command = data
            i = self.counts["up"]
            self.counts["up"] += 1
            if self.drop("up", i):
                self.counts["dropped"] += 1
                continue
            self.back.sendto(data, self.device)

    def _down(self) -> None:
        self.back.settimeout(0.05)
        while not self._stop.is_set():
            try:
                data, _ = self.back.recvfrom(4096)
            except (TimeoutError, OSError):
                continue
            i = self.counts["down"]
            self.counts["down"] += 1
            self.last_down = data
            if self.drop("down", i) or self.host is None:
                self.counts["dropped"] += 1
                continue
            if self._held is None and self.hold(i):
                self._held = data
                self.counts["held"] += 1
                continue
            self.to_host(data)
            if self._held is not None:
                self.to_host(self._held)
                self._held = None

    def to_host(self, data: bytes) -> None:
        """Send a datagram to the host from the device's (proxied) address."""
        assert self.host is not None
        self.front.sendto(data, self.host)

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2)
        self.front.close()
        self.back.close()
