import json, struct, sys, zmq  # Debian: python3-zmq. Prints each rigid body's pose, live (docs/streams.md)
sub = zmq.Context().socket(zmq.SUB); sub.connect((sys.argv[1:] or ["tcp://127.0.0.1:5555"])[0]); sub.subscribe(b"")
names = {}
while True:
    topic, m = sub.recv_multipart()
    if topic == b"description": names = dict(enumerate(json.loads(m)["bodies"])); continue
    _, _, head, frame, *_, markers, bodies, _, _ = struct.unpack_from("<4sHHqqqqIIII", m)
    for i in range(bodies):
        body, state, used, x, y, z, *q, _ = struct.unpack_from("<HBBffffffff", m, head + 16 * markers + 36 * i)
        print(f"{frame} {names.get(body, body)} state {state}: {x:.4f} {y:.4f} {z:.4f} m, q {q[0]:.4f} {q[1]:.4f} {q[2]:.4f} {q[3]:.4f}", flush=True)
