"""franky-sim as a real process on a loopback address, for the end-to-end tests.

Each server gets its own address in 127.0.0.0/8 (never 127.0.0.1, whose port
1337 another program may hold), is waited for until its TCP port answers, and
is stopped (SIGTERM, then SIGKILL) when the test is done.
"""

from __future__ import annotations

import os
import random
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

PORT = 1337  # libfranka's command port, which franky-sim binds on its address
START_TIMEOUT = 60.0  # [s]: MuJoCo's start on a loaded 2-core machine


def _free_address() -> str:
    """A loopback address whose port 1337 nobody holds."""
    rng = random.Random(os.getpid() * 7919 + time.monotonic_ns())
    for _ in range(50):
        addr = f"127.{rng.randrange(10, 250)}.{rng.randrange(0, 256)}.{rng.randrange(2, 250)}"
        with socket.socket() as s:
            try:
                s.bind((addr, PORT))
            except OSError:
                continue
        return addr
    raise RuntimeError("no free loopback address for franky-sim")


class FrankySim:
    """A running franky-sim (MuJoCo) on `address`; `kill()` ends it at once."""

    def __init__(self, log_dir: Path):
        self.address = _free_address()
        self.log = open(Path(log_dir) / f"franky-sim-{self.address}.log", "w")
        code = "from franky_sim.run_server import main; main()"
        self.proc = subprocess.Popen([sys.executable, "-c", code, "-s", "mujoco", "--hostname", self.address],
                                     stdin=subprocess.DEVNULL, stdout=self.log, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        deadline = time.monotonic() + START_TIMEOUT
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"franky-sim exited with {self.proc.returncode}; see {self.log.name}")
            with socket.socket() as s:
                s.settimeout(0.5)
                if s.connect_ex((self.address, PORT)) == 0:
                    return
            time.sleep(0.2)
        self.stop()
        raise RuntimeError(f"franky-sim did not answer on {self.address}:{PORT} within {START_TIMEOUT:g} s")

    def kill(self):
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(10)

    def stop(self):
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.kill()
        self.log.close()
