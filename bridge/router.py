"""`gesturearm router`: a Zenoh router that client-mode nodes meet through.

A zenoh-python session opened in router mode, listening on the endpoints given
(default `tcp/127.0.0.1:7447`). It routes samples and liveliness between its
clients; nodes on other hosts connect with `--mode client --connect ENDPOINT`.
"""

from __future__ import annotations

import signal
import threading
import time

import zenoh

from bridge.transport import TransportConfig, TransportError

DEFAULT_LISTEN = "tcp/127.0.0.1:7447"


def open_router(config: TransportConfig) -> zenoh.Session:
    """Open a router-mode session (listen endpoints default to DEFAULT_LISTEN)."""
    cfg = TransportConfig(mode="router", connect=list(config.connect),
                          listen=list(config.listen) or [DEFAULT_LISTEN], cell=config.cell,
                          zenoh_config=config.zenoh_config, lease_ms=config.lease_ms)
    try:
        return zenoh.open(cfg.to_zenoh())
    except TransportError:
        raise
    except Exception as exc:  # zenoh raises its own ZError (e.g. address in use)
        raise TransportError(f"cannot start the router on {cfg.listen}: {exc}") from exc


def run_router(config: TransportConfig, duration_s: float | None = None,
               ready: threading.Event | None = None) -> None:
    """Run a router until SIGINT/SIGTERM or `duration_s` seconds have passed."""
    stop = threading.Event()
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.set())
    session = open_router(config)
    try:
        print(f"router {session.zid()} listening on "
              f"{', '.join(config.listen or [DEFAULT_LISTEN])}", flush=True)
        if ready is not None:
            ready.set()
        deadline = None if duration_s is None else time.monotonic() + duration_s
        while not stop.is_set():
            timeout = 0.5 if deadline is None else max(0.0, min(0.5, deadline - time.monotonic()))
            stop.wait(timeout)
            if deadline is not None and time.monotonic() >= deadline:
                break
    finally:
        session.close()
