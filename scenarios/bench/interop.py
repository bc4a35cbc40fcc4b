"""`bench bridge`'s interop part: MQTT latency through a local broker, CDR encoding.

MQTT: a publisher process puts HandStates on Zenoh at 100 Hz; `gesturearm mqtt-bridge` (a
process of its own) forwards them as protobuf to a local broker; this process receives
them with paho (latency = receive time - the HandState's stamp, one clock) and, at the
same time, over Zenoh (the control path's latency while the MQTT bridge runs beside it).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

from bridge.messages import HandState
from bridge.transport import free_tcp_port
from scenarios.bench.broker import Broker
from scenarios.paths import PROJECT_ROOT
from scenarios.report import p50_p99


def cdr_encode_us(n: int) -> dict:
    """One detected hand as a CDR geometry_msgs/PoseStamped [us]."""
    from bridge.ros2 import RosCdr

    cdr = RosCdr()
    h = HandState(time.time_ns(), 1, "right", True, (0.5, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0), "palm", 0.9, 0.9)
    t = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        cdr.pose(h)
        t[i] = time.perf_counter() - t0
    return p50_p99(t * 1e6)


def mqtt_latency(spawn, stream_zenoh, n: int) -> dict:
    """MQTT and Zenoh latency side by side [us], or why it could not be measured."""
    import paho.mqtt.client as mqtt

    from bridge.proto import from_protobuf

    with tempfile.TemporaryDirectory() as tmp:
        broker = Broker(free_tcp_port(), tmp)
        if not broker.available:
            return {"skipped": "no MQTT broker here (mosquitto, or amqtt from the test extra)"}
        broker.start()
        proc, port = spawn(100.0, n)
        bridge = subprocess.Popen(
            [sys.executable, "-m", "scenarios.cli", "mqtt-bridge", "--broker", f"127.0.0.1:{broker.port}",
             "--connect", f"tcp/127.0.0.1:{port}", "--cell", "bench", "--duration", "120"],
            cwd=PROJECT_ROOT, stdout=subprocess.PIPE, text=True,
            env={**os.environ, "PYTHONPATH": str(PROJECT_ROOT)})
        lat: list[float] = []
        done = threading.Event()

        def on_message(_c, _u, m):
            h = from_protobuf("HandState", m.payload)
            lat.append((time.time_ns() - h.stamp_ns) / 1e3)
            if h.seq == n:
                done.set()

        client = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, client_id=f"bench-{time.time_ns()}")
        client.on_message = on_message
        client.on_connect = lambda c, *_: c.subscribe("gesturearm/bench/perception/hand/right")
        try:
            bridge.stdout.readline()  # running
            client.connect("127.0.0.1", broker.port)
            client.loop_start()
            time.sleep(1.0)  # the bridge's and this client's subscriptions reach the broker
            zenoh = stream_zenoh(proc, port, n, done)
        finally:
            client.loop_stop()
            bridge.kill()
            bridge.wait(timeout=10)
            proc.kill()
            proc.wait(timeout=10)
            broker.stop()
    arr = np.array(lat[len(lat) // 20:]) if lat else np.array([np.nan])
    return {"mqtt_latency_us": p50_p99(arr), "received": [len(lat), n], "broker": broker.kind,
            "zenoh_latency_us_beside": zenoh["latency_us"],
            "path": "Zenoh -> gesturearm mqtt-bridge -> broker -> paho client, 100 Hz, protobuf"}
