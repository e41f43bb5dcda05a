"""Start ``sea-multilink rig-sim`` as a separate process on 127.0.0.1 for the rig tests."""

from __future__ import annotations

import os
import re
import selectors
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
START_TIMEOUT = 120.0  # [s] a loaded machine imports Pinocchio and numba slowly


class RigSim:
    """A rig-sim process serving ``robot`` on a free port (the OS picks it: --port 0)."""

    def __init__(self, robot: str, *args: str):
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        cmd = [sys.executable, "-m", "sea_multilink", "rig-sim", robot, "--port", "0", *args]
        self.proc = subprocess.Popen(
            cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, env=env, text=True
        )
        self.lines: list[str] = []
        self.port = self._wait_port()

    def _wait_port(self) -> int:
        assert self.proc.stderr is not None
        sel = selectors.DefaultSelector()
        sel.register(self.proc.stderr, selectors.EVENT_READ)
        end = time.monotonic() + START_TIMEOUT
        while time.monotonic() < end:
            if not sel.select(timeout=max(end - time.monotonic(), 0.0)):
                break
            line = self.proc.stderr.readline()
            if not line:
                break
            self.lines.append(line)
            m = re.search(r"serving .* on udp://127\.0\.0\.1:(\d+)", line)
            if m:
                return int(m.group(1))
        self.kill()
        raise RuntimeError(f"rig-sim did not start: {''.join(self.lines)}")

    @property
    def address(self) -> str:
        return f"udp://127.0.0.1:{self.port}"

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(timeout=10)
        if self.proc.stderr is not None:
            self.proc.stderr.close()
