"""A real MQTT broker for tests and `bench bridge`: mosquitto where installed, else amqtt
(a Python broker, in the test extra), as a process of its own on a loopback port.
"""

from __future__ import annotations

import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path


class Broker:
    """`with Broker(port, tmp) as b:`; `b.stop()` / `b.start()` to take it away and back."""

    def __init__(self, port: int, workdir: Path):
        self.port = port
        self.workdir = Path(workdir)
        self.proc: subprocess.Popen | None = None
        self.available = True
        mosquitto = shutil.which("mosquitto")
        if mosquitto:
            cfg = self.workdir / "mosquitto.conf"
            cfg.write_text(f"listener {port} 127.0.0.1\nallow_anonymous true\n")
            self.cmd = [mosquitto, "-c", str(cfg)]
            self.kind = "mosquitto"
        else:
            cfg = self.workdir / "amqtt.yaml"
            cfg.write_text(f"listeners:\n  default:\n    type: tcp\n    bind: 127.0.0.1:{port}\n"
                           "plugins:\n  amqtt.plugins.authentication.AnonymousAuthPlugin:\n"
                           "    allow_anonymous: true\n")
            exe = Path(sys.executable).parent / "amqtt"
            self.cmd = [str(exe), "-c", str(cfg)]
            self.kind = "amqtt"
            self.available = exe.exists()

    def start(self, timeout_s: float = 20.0) -> None:
        """Start the broker and wait until it accepts connections."""
        self.proc = subprocess.Popen(self.cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.2):
                    return
            except OSError:
                if self.proc.poll() is not None:
                    break
                time.sleep(0.1)
        self.stop()
        raise RuntimeError(f"the {self.kind} broker did not start on port {self.port}")

    def stop(self) -> None:
        """Kill the broker (as a crash would)."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)
        self.proc = None

    def __enter__(self) -> Broker:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
