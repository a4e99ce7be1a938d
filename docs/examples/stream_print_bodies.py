#!/usr/bin/env python3
"""Prints each rigid body's name and pose from the ZeroMQ stream (docs/streams.md).

  python3 stream_print_bodies.py [ENDPOINT [FRAMES]]   (default tcp://127.0.0.1:5555, forever)
Needs pyzmq (Debian: python3-zmq).
"""
import json, struct, sys, zmq

sub = zmq.Context().socket(zmq.SUB)
sub.connect(sys.argv[1] if len(sys.argv) > 1 else "tcp://127.0.0.1:5555")
sub.setsockopt(zmq.SUBSCRIBE, b"frame")
sub.setsockopt(zmq.SUBSCRIBE, b"description")
names, left = [], int(sys.argv[2]) if len(sys.argv) > 2 else -1
while left != 0:
    topic, payload = sub.recv_multipart()
    if topic == b"description":
        names = json.loads(payload)["bodies"]
        continue
    magic, schema, header_bytes, frame, _, _, _, markers, bodies, _, _ = \
        struct.unpack_from("<4sHHqqqqIIII", payload)
    assert magic == b"MCAP" and schema == 1, "not a schema 1 frame"
    for i in range(bodies):
        body_id, state, _, x, y, z, qw, qx, qy, qz, _ = struct.unpack_from(
            "<HBBffffffff", payload, header_bytes + 16 * markers + 36 * i)
        name = names[body_id] if body_id < len(names) else f"body {body_id}"
        print(f"{frame} {name}: state {state} position_m ({x:.4f} {y:.4f} {z:.4f}) "
              f"world_from_body wxyz ({qw:.4f} {qx:.4f} {qy:.4f} {qz:.4f})")
    left -= 1
