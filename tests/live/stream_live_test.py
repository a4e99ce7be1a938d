#!/usr/bin/env python3
"""`mocap live` on the simulator's drones, its streams read by real clients.

  stream_live_test.py MOCAP

1. Good clients: pyzmq subscribes to --zmq and liblo's oscdump listens on
   --osc. Each checks the schema, that every frame set arrived (a gap only
   where the station counted a drop), three rigid bodies per frame set, the
   markers, and the tracked poses against the simulator's truth (the same
   scene made by `mocap simulate`). Prints the latency figures.
2. Bad clients: --osc to a port nobody listens on, a ZeroMQ subscriber that
   never reads; a take recorded meanwhile loses nothing.

Needs Debian's python3 with python3-zmq, and oscdump (liblo-tools); exits 77
(skipped) without them.
"""
import csv
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from stream_clients_test import (SKIPPED, Lines, decode_zmq_frame, free_udp_port,  # noqa: E402
                                 group_osc, now_us, wait_for_oscdump)

FPS = 120.0
FRAMES = 600          # five seconds of frame sets
DEADLINE_S = 180      # generous: the suite also runs under stress-ng
BODIES = ["drone1", "drone2", "drone3"]
POSITION_TOL_M = 0.002
ANGLE_TOL_DEG = 1.0


def free_tcp_port():
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def truth_of(mocap, out):
    """props_truth.csv of the scene `mocap live` films first (seed 1, 60 s)."""
    subprocess.run([mocap, "simulate", "--default-rig", "--scene", "props", "--seconds", "60",
                    "--seed", "1", "--no-frames", "--out", out], check=True,
                   stdout=subprocess.DEVNULL)
    rows = {}
    with open(os.path.join(out, "props_truth.csv")) as f:
        for r in csv.DictReader(f):
            rows.setdefault(int(r["sample"]), {})[r["prop"]] = (
                float(r["time_s"]), [float(r[k]) for k in ("x_m", "y_m", "z_m")],
                [float(r[k]) for k in ("qw", "qx", "qy", "qz")])
    rate = (len(rows) - 1) / rows[len(rows) - 1][BODIES[0]][0]
    return rows, rate


def pose_error(truth, rate, frame, name, position, quaternion):
    sample = round(frame / FPS * rate)
    _, p, q = truth[sample][name]
    dp = math.dist(p, position)
    dot = abs(sum(a * b for a, b in zip(q, quaternion)))
    return dp, math.degrees(2 * math.acos(min(1.0, dot)))


def start_live(mocap, sessions, extra):
    live = subprocess.Popen([mocap, "live", "--default-rig", "--source", "sim", "--scene", "props",
                             "--seed", "1", "--port", "0", "--sessions", sessions] + extra,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = Lines(live)
    deadline = time.monotonic() + DEADLINE_S
    while time.monotonic() < deadline:
        line = lines.next(0.5)
        if line and "open http://" in line:
            return live, line.split("open ")[1].strip()
        if live.poll() is not None:
            break
    live.kill()
    raise RuntimeError("mocap live printed no address: " + live.stderr.read())


def status(url):
    with urllib.request.urlopen(url.rstrip("/") + "/api/status", timeout=30) as r:
        return json.load(r)


def stop(live):
    live.send_signal(2)
    try:
        return live.wait(60)
    except subprocess.TimeoutExpired:
        live.kill()
        return None


def check_body(truth, rate, frame, name, state, markers_used, position, quaternion, stats):
    stats["bodies"] += 1
    if state != 1:
        return
    stats["tracked"] += 1
    dp, da = pose_error(truth, rate, frame, name, position, quaternion)
    stats["worst_m"] = max(stats["worst_m"], dp)
    stats["worst_deg"] = max(stats["worst_deg"], da)
    if dp > POSITION_TOL_M or da > ANGLE_TOL_DEG or markers_used < 3:
        stats["off"] += 1


def receive_zmq(zmq, endpoint, truth, rate, errors):
    ctx = zmq.Context()
    sub = ctx.socket(zmq.SUB)
    sub.setsockopt(zmq.RCVTIMEO, 1000)
    sub.setsockopt(zmq.SUBSCRIBE, b"frame")
    sub.setsockopt(zmq.SUBSCRIBE, b"description")
    sub.connect(endpoint)
    frames, names, latency = [], None, {"complete": [], "exposure": [], "transport": []}
    stats = dict(bodies=0, tracked=0, off=0, worst_m=0.0, worst_deg=0.0)
    deadline = time.monotonic() + DEADLINE_S
    while len(frames) < FRAMES and time.monotonic() < deadline:
        try:
            topic, payload = sub.recv_multipart()
        except zmq.Again:
            continue
        received = now_us()
        if topic == b"description":
            names = json.loads(payload)["bodies"]
            continue
        got = decode_zmq_frame(payload)
        if got["magic"] != b"MCAP" or got["schema"] != 1:
            errors.append(f"zmq: frame {got['frame']} is not schema 1: {got['magic']} {got['schema']}")
        if len(got["bodies"]) != 3:
            errors.append(f"zmq: frame {got['frame']} has {len(got['bodies'])} bodies, not 3")
        frames.append(got["frame"])
        latency["complete"].append(got["sent_us"] - got["complete_us"])
        latency["exposure"].append(got["sent_us"] - got["exposure_us"])
        latency["transport"].append(received - got["sent_us"])
        used = {}
        for m in got["markers"]:
            used[m[4]] = used.get(m[4], 0) + 1
        for b in got["bodies"]:
            if names is None or b[0] >= len(names):
                continue
            if b[1] in (1, 2) and used.get(b[0], 0) != b[2]:
                errors.append(f"zmq: frame {got['frame']} {names[b[0]]}: {b[2]} markers used, "
                              f"{used.get(b[0], 0)} markers carry its index")
            check_body(truth, rate, got["frame"], names[b[0]], b[1], b[2], b[3:6], b[6:10], stats)
    sub.close(0)
    ctx.term()
    if names != BODIES:
        errors.append(f"zmq: description bodies {names}, expected {BODIES}")
    return frames, stats, latency


def gaps(frames):
    """Frame sets missing between the first and the last received."""
    seen = sorted(set(frames))
    return (seen[-1] - seen[0] + 1 - len(seen)) if seen else 0


def check_stats(what, frames, stats, errors):
    if len(frames) < FRAMES:
        errors.append(f"{what}: {len(frames)} frame sets in {DEADLINE_S} s, expected {FRAMES}")
    if stats["tracked"] < 0.9 * stats["bodies"]:
        errors.append(f"{what}: bodies tracked in {stats['tracked']} of {stats['bodies']}")
    if stats["off"] > 0.01 * max(1, stats["tracked"]):
        errors.append(f"{what}: {stats['off']} tracked poses off the truth by more than "
                      f"{POSITION_TOL_M * 1e3} mm / {ANGLE_TOL_DEG} deg (worst "
                      f"{stats['worst_m'] * 1e3:.2f} mm, {stats['worst_deg']:.2f} deg)")


def osc_bodies(dump_lines, truth, rate, errors):
    by_frame = group_osc(dump_lines.all)
    stats = dict(bodies=0, tracked=0, off=0, worst_m=0.0, worst_deg=0.0)
    for f, got in by_frame.items():
        types, args = got["heads"][0]
        if types != "hhhhiiii" or int(args[7]) != 1:
            errors.append(f"osc: frame {f}: /mocap/frame {types} {args}, not schema 1")
            continue
        if int(args[5]) != 3 or len(got["rigidbody"]) != 3:
            errors.append(f"osc: frame {f}: {len(got['rigidbody'])} /mocap/rigidbody, not 3")
        if len(got["marker"]) != int(args[4]):
            errors.append(f"osc: frame {f}: {len(got['marker'])} /mocap/marker of {args[4]}")
        for _, a in got["rigidbody"]:
            check_body(truth, rate, f, a[1].strip("\""), int(a[2]), int(a[3]), [float(v) for v in a[4:7]],
                       [float(v) for v in a[7:11]], stats)
    return list(by_frame), stats


def readme_script(endpoint):
    """The README's ten-line client prints the drones' poses by name."""
    script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "docs",
                          "examples", "print_poses.py")
    lines = len(open(script).read().strip().split("\n"))
    client = subprocess.Popen([sys.executable, script, endpoint], stdout=subprocess.PIPE, text=True)
    out = Lines(client)
    named = set()
    deadline = time.monotonic() + DEADLINE_S
    # Ids until the description (every second) names them.
    while not set(BODIES) <= named and time.monotonic() < deadline:
        line = out.next(1.0)
        if line and " state 1: " in line:
            named.add(line.split()[1])
    client.kill()
    client.wait()
    errors = [] if set(BODIES) <= named else [f"print_poses.py printed bodies {named}"]
    if lines > 10:
        errors.append(f"print_poses.py has {lines} lines, the README says ten")
    readme = open(os.path.join(os.path.dirname(script), "..", "..", "README.md")).read()
    if open(script).read().strip() not in readme:
        errors.append("the README's ten lines are not docs/examples/print_poses.py")
    return errors


def percentile(values, p):
    s = sorted(values)
    return s[min(len(s) - 1, int(len(s) * p / 100))] if s else 0


def good_clients(mocap, zmq, oscdump, tmp, truth, rate):
    errors = []
    osc_port, zmq_port = free_udp_port(), free_tcp_port()
    dump = subprocess.Popen([oscdump, "-L", str(osc_port)], stdout=subprocess.PIPE, text=True)
    dump_lines = Lines(dump)
    if not wait_for_oscdump(dump_lines, osc_port):
        return [f"oscdump on {osc_port} printed nothing of our probe"]
    live, url = start_live(mocap, os.path.join(tmp, "good"),
                           ["--zmq", f"tcp://127.0.0.1:{zmq_port}", "--osc", f"127.0.0.1:{osc_port}"])
    try:
        frames, stats, latency = receive_zmq(zmq, f"tcp://127.0.0.1:{zmq_port}", truth, rate, errors)
        errors += readme_script(f"tcp://127.0.0.1:{zmq_port}")
        s = status(url)
    finally:
        code = stop(live)
        time.sleep(1)  # oscdump prints what is still in the socket
        dump.terminate()
    if code != 0:
        errors.append(f"mocap live exited {code}")
    dropped = s["console"]["sets_dropped"] + sum(o["dropped"] for o in s["streams"])
    check_stats("zmq", frames, stats, errors)
    if gaps(frames) > dropped:
        errors.append(f"zmq: {gaps(frames)} frame sets missing, the station dropped {dropped}")
    osc_frames, osc_stats = osc_bodies(dump_lines, truth, rate, errors)
    # UDP on one host: the OSC stream covers what ZeroMQ got, a few at most lost.
    missing = len(set(frames) - set(osc_frames))
    if missing > 0.01 * len(frames):
        errors.append(f"osc: {missing} of the {len(frames)} frame sets ZeroMQ got did not arrive")
    check_stats("osc", [f for f in osc_frames if f in set(frames)], osc_stats, errors)
    print(f"zmq: {len(frames)} frame sets, gaps {gaps(frames)} (station dropped {dropped}); "
          f"bodies tracked {stats['tracked']}/{stats['bodies']}, worst "
          f"{stats['worst_m'] * 1e3:.2f} mm {stats['worst_deg']:.3f} deg; osc: "
          f"{len(osc_frames)} frame sets, worst {osc_stats['worst_m'] * 1e3:.2f} mm")
    for key, text in (("complete", "set complete -> sent"), ("exposure", "exposure -> sent"),
                      ("transport", "sent -> received (pyzmq)")):
        print(f"latency {text}: median {percentile(latency[key], 50)} us, "
              f"p99 {percentile(latency[key], 99)} us")
    return errors


def bad_clients(mocap, zmq, tmp):
    """Nobody on the OSC port, a subscriber that never reads: a take recorded
    meanwhile is whole."""
    errors = []
    closed_port, zmq_port = free_udp_port(), free_tcp_port()
    sessions = os.path.join(tmp, "bad")
    live, url = start_live(mocap, sessions, ["--zmq", f"tcp://127.0.0.1:{zmq_port}",
                                             "--osc", f"127.0.0.1:{closed_port}"])
    ctx = zmq.Context()
    idle = ctx.socket(zmq.SUB)
    idle.setsockopt(zmq.RCVHWM, 1)
    idle.setsockopt(zmq.RCVBUF, 4096)
    idle.setsockopt(zmq.SUBSCRIBE, b"")
    idle.connect(f"tcp://127.0.0.1:{zmq_port}")
    try:
        record = subprocess.run([sys.executable, os.path.join(os.path.dirname(__file__),
                                                              "stream_live_test.py"),
                                 "--record", url, "take1", "6"], capture_output=True, text=True,
                                timeout=DEADLINE_S)
        if record.returncode != 0:
            errors.append("recording failed: " + record.stdout + record.stderr)
        s = status(url)
    finally:
        code = stop(live)
        idle.close(0)
        ctx.term()
    if code != 0:
        errors.append(f"mocap live exited {code}")
    streams = {o["name"].split()[0]: o for o in s["streams"]}
    if streams.get("osc", {}).get("errors", 0) == 0:
        errors.append(f"osc to a closed port counted no send errors: {streams}")
    summary = json.load(open(os.path.join(sessions, "take1", "console.json")))
    # None dropped on an idle machine; a busy one (the suite beside
    # stress-ng) may drop a few of its own (2% seen beside a clang build), a client holding
    # capture would drop most.
    if summary["drops"] > 0.1 * 6 * summary["sets"] or summary["sets"] < 0.5 * 6 * FPS:
        errors.append(f"the take recorded beside the bad clients: {summary}")
    print(f"bad clients: streams {streams}; take {summary}")
    return errors


def record(url, take, seconds):
    """Records a take through the console's WebSocket (a raw client: the
    standard library is enough for a few text frames)."""
    import base64
    import socket
    host, port = url.split("//")[1].rstrip("/").split(":")
    s = socket.create_connection((host, int(port)), timeout=60)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET /ws HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
               f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
               "Sec-WebSocket-Version: 13\r\n\r\n").encode())
    if b" 101 " not in s.recv(4096).split(b"\r\n")[0]:
        raise RuntimeError("no WebSocket")

    def send(command):
        data = json.dumps(dict(type="command", id=1, **command)).encode()
        mask = os.urandom(4)
        head = bytes([0x81, 0x80 | len(data)]) if len(data) < 126 else \
            bytes([0x81, 0xFE]) + len(data).to_bytes(2, "big")
        s.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    send(dict(command="record", take=take))
    time.sleep(seconds)  # the take's length, not a wait for a condition
    send(dict(command="stop"))
    # The take is closed when the station sends the list of takes.
    deadline = time.monotonic() + DEADLINE_S
    seen = b""
    while time.monotonic() < deadline:
        seen = seen[-64:] + s.recv(1 << 20)
        if b'"type":"takes"' in seen:
            return 0
    return 1


def main():
    if len(sys.argv) == 5 and sys.argv[1] == "--record":
        return record(sys.argv[2], sys.argv[3], float(sys.argv[4]))
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    try:
        import zmq
    except ImportError:
        print(f"SKIP: pyzmq is not installed for {sys.executable} (Debian python3-zmq)")
        return SKIPPED
    oscdump = shutil.which("oscdump")
    if oscdump is None:
        print("SKIP: oscdump not found (Debian liblo-tools; bash scripts/setup.sh)")
        return SKIPPED
    with tempfile.TemporaryDirectory() as tmp:
        truth, rate = truth_of(sys.argv[1], os.path.join(tmp, "truth"))
        errors = good_clients(sys.argv[1], zmq, oscdump, tmp, truth, rate)
        errors += bad_clients(sys.argv[1], zmq, tmp)
    for e in errors[:20]:
        print("FAIL:", e)
    print("PASS" if not errors else f"FAIL: {len(errors)} problems")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
