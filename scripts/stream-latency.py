#!/usr/bin/env python3
"""The streams' latency on the simulator (docs/streams.md#latency).

  python3 scripts/stream-latency.py [MOCAP] [SECONDS]   (default build/release/apps/mocap, 30 s)

Starts `mocap live --default-rig --source sim --scene props --zmq ...`, reads
the ZeroMQ stream with pyzmq for SECONDS after a 3 s warm-up, and prints the
median and 99th percentile of: set complete -> sent, exposure -> sent and
sent -> received (this client, same host), in microseconds.
"""
import os
import socket
import struct
import subprocess
import sys
import tempfile
import time

import zmq

HEADER = struct.Struct("<4sHHqqqqIIII")


def percentiles(values):
    s = sorted(values)
    return s[len(s) // 2], s[min(len(s) - 1, len(s) * 99 // 100)]


def main():
    mocap = sys.argv[1] if len(sys.argv) > 1 else "build/release/apps/mocap"
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 30.0
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with tempfile.TemporaryDirectory() as sessions:
        live = subprocess.Popen([mocap, "live", "--default-rig", "--source", "sim", "--scene",
                                 "props", "--port", "0", "--sessions", sessions, "--zmq",
                                 f"tcp://127.0.0.1:{port}"], stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, text=True)
        live.stdout.readline()  # "open http://..."
        sub = zmq.Context().socket(zmq.SUB)
        sub.connect(f"tcp://127.0.0.1:{port}")
        sub.subscribe(b"frame")
        complete, exposure, transport = [], [], []
        start = time.monotonic()
        while time.monotonic() - start < seconds + 3:
            _, payload = sub.recv_multipart()
            received = time.clock_gettime_ns(time.CLOCK_MONOTONIC) // 1000
            if time.monotonic() - start < 3:
                continue  # the simulator's first seconds (scene set-up)
            _, _, _, _, exposure_us, complete_us, sent_us, *_ = HEADER.unpack_from(payload)
            complete.append(sent_us - complete_us)
            exposure.append(sent_us - exposure_us)
            transport.append(received - sent_us)
        live.send_signal(2)
        live.wait(60)
    print(f"{len(complete)} frame sets in {seconds:g} s ({os.cpu_count()} cores)")
    for name, values in (("set complete -> sent", complete), ("exposure -> sent", exposure),
                         ("sent -> received (pyzmq)", transport)):
        median, p99 = percentiles(values)
        print(f"{name}: median {median} us, p99 {p99} us")


if __name__ == "__main__":
    sys.exit(main())
