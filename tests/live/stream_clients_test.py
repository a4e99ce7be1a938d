#!/usr/bin/env python3
"""live.stream_clients: independent clients read the real-time streams.

  stream_clients_test.py LIVE_STREAM_PUBLISHER

Runs liblo's `oscdump` on a free UDP port and the test program
stream_publisher (tests/live/stream_publisher.cc) publishing to it and to a
ZeroMQ endpoint; a pyzmq SUB decodes the frames with `struct` as
docs/streams.md describes. Both must see every one of the 600 frame sets the
outputs sent (ZeroMQ: all of them; OSC: at least 99%, should the loopback
drop a datagram), with the counts, names and values the publisher's formulas
give, and schema version 1. The outputs must report all 600 offered and no
send error; a frame set an output dropped at its queue because the machine
was too busy (stress-ng) is the drop policy, counted and printed.

Needs Debian's python3 with python3-zmq, and oscdump (liblo-tools); exits 77
(ctest: skipped) when either is missing.
"""
import json
import queue
import shutil
import socket
import struct
import subprocess
import sys
import threading
import time

SKIPPED = 77
FRAMES = 600
RATE_HZ = 200
BIG_FRAMES = {f for f in range(FRAMES) if f % 150 == 75}  # 1500 markers: several OSC bundles
DEADLINE_S = 120  # generous: the suite also runs under stress-ng

HEADER = struct.Struct("<4sHHqqqqIIII")
MARKER = struct.Struct("<fffhh")
BODY = struct.Struct("<HBBffffffff")
JOINT = struct.Struct("<HHfff")
BODY_NAMES = ["wand", "head", "hand"]
JOINT_NAMES = ["hips", "spine", "neck", "head", "l_hand"]


def f32(value):
    """The float32 nearest `value`, as the publisher's static_cast<float> gives."""
    return struct.unpack("<f", struct.pack("<f", value))[0]


def expected_frame(f):
    """Frame set f as stream_publisher.cc builds it (same double arithmetic)."""
    count = 1500 if f % 150 == 75 else 20
    markers = [(i * 0.01 + f * 0.001, -i * 0.02, 1.0 + f * 0.0001,
                -1 if i % 5 == 4 else i, i % 4 - 1) for i in range(count)]
    bodies = []
    for k in range(3):
        w, x, y, z = 1.0, (f % 100) / 100.0, 0.5 * k, -(f % 50) / 50.0
        norm = (w * w + x * x + y * y + z * z) ** 0.5
        bodies.append((k, (f + k) % 4, 3 + k, k * 0.5 + f * 0.001, 1.0 - k * 0.25, 0.002 * f,
                       w / norm, x / norm, y / norm, z / norm, 0.0001 * k + 1e-6 * f))
    joints = [(j, j * 0.1, f * 0.001, 2.0 - j * 0.3) for j in range(5)]
    return markers, bodies, joints


def now_us():
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC) // 1000


class Lines:
    """A process's stdout lines, read by a thread of their own."""

    def __init__(self, process):
        self.lines = queue.Queue()
        self.all = []
        threading.Thread(target=self._read, args=(process.stdout,), daemon=True).start()

    def _read(self, stream):
        for line in stream:
            self.all.append(line.rstrip("\n"))
            self.lines.put(self.all[-1])

    def next(self, timeout_s):
        try:
            return self.lines.get(timeout=timeout_s)
        except queue.Empty:
            return None


def free_udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_oscdump(lines, port):
    """Sends an OSC message /probe until oscdump prints it: it is listening."""
    probe = b"/probe\0\0,\0\0\0"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            s.sendto(probe, ("127.0.0.1", port))
            line = lines.next(0.05)
            while line is not None:
                if "/probe" in line:
                    return True
                line = lines.next(0)
    return False


def decode_zmq_frame(payload):
    magic, schema, header_bytes, frame, exposure, complete, sent, nm, nb, nj, _ = \
        HEADER.unpack_from(payload)
    at = header_bytes
    markers = [MARKER.unpack_from(payload, at + i * MARKER.size) for i in range(nm)]
    at += nm * MARKER.size
    bodies = [BODY.unpack_from(payload, at + i * BODY.size) for i in range(nb)]
    at += nb * BODY.size
    joints = [JOINT.unpack_from(payload, at + i * JOINT.size) for i in range(nj)]
    at += nj * JOINT.size
    assert at == len(payload), f"frame {frame}: {len(payload)} bytes, the counts say {at}"
    return dict(magic=magic, schema=schema, frame=frame, exposure_us=exposure,
                complete_us=complete, sent_us=sent, markers=markers, bodies=bodies,
                joints=joints)


def check_zmq_frame(got, errors):
    f = got["frame"]
    markers, bodies, joints = expected_frame(f)
    problems = []
    if got["magic"] != b"MCAP" or got["schema"] != 1:
        problems.append(f"magic {got['magic']} schema {got['schema']}")
    if got["complete_us"] - got["exposure_us"] != 700 or got["sent_us"] < got["complete_us"]:
        problems.append("times")
    want_markers = [(f32(x), f32(y), f32(z), label, body) for x, y, z, label, body in markers]
    if got["markers"] != want_markers:
        problems.append(f"markers ({len(got['markers'])} of {len(markers)})")
    want_bodies = [b[:3] + tuple(f32(v) for v in b[3:]) for b in bodies]
    for got_body, want_body in zip(got["bodies"], want_bodies):
        if got_body != want_body:
            problems.append(f"body {got_body} != {want_body}")
            break
    if len(got["bodies"]) != len(want_bodies):
        problems.append(f"{len(got['bodies'])} bodies, not {len(want_bodies)}")
    want_joints = [(j, 0, f32(x), f32(y), f32(z)) for j, x, y, z in joints]
    if got["joints"] != want_joints:
        problems.append("joints")
    if problems:
        errors.append(f"zmq frame {f}: " + "; ".join(problems))


def receive_zmq(sub, publisher, publisher_lines, outputs, frames, descriptions, latencies_us):
    """Says "start" on the first message, then reads until every frame set came,
    or the publisher is done and 5 s pass without a message."""
    started = False
    deadline = time.monotonic() + DEADLINE_S
    last_message = time.monotonic()
    while len(frames) < FRAMES and time.monotonic() < deadline:
        if not sub.poll(100):
            if (time.monotonic() - last_message > 5 and
                    len(done_counts(publisher_lines.all)) == outputs):
                break
            continue
        topic, payload = sub.recv_multipart()
        received_us = now_us()
        last_message = time.monotonic()
        if not started:  # a warm-up frame set: the subscription is in place
            publisher.stdin.write("start\n")
            publisher.stdin.flush()
            started = True
        if topic == b"description":
            descriptions.append(json.loads(payload))
            continue
        frame = decode_zmq_frame(payload)
        if frame["frame"] < 0:
            continue
        latencies_us.append(received_us - frame["sent_us"])
        if frame["frame"] in frames:
            raise AssertionError(f"zmq frame {frame['frame']} came twice")
        frames[frame["frame"]] = frame
    return started


def done_counts(lines):
    """The publisher's "done osc udp://... published=P sent=S dropped=D errors=E"
    lines, as {"osc": {"published": P, ...}, "zmq": {...}}."""
    counts = {}
    for line in lines:
        if line.startswith("done "):
            words = line.split()
            counts[words[1]] = {k: int(v) for k, v in (w.split("=") for w in words[3:])}
    return counts


def group_osc(lines):
    """oscdump's lines by frame set: a /mocap/frame line opens a bundle."""
    frames = {}
    current = None
    for line in lines:
        parts = line.split()
        if len(parts) < 3 or not parts[1].startswith("/mocap/"):
            continue
        path, types, args = parts[1], parts[2], parts[3:]
        if path == "/mocap/frame":
            f = int(args[0])
            current = frames.setdefault(f, dict(heads=[], marker=[], rigidbody=[], joint=[]))
            current["heads"].append((types, args))
        elif current is not None:
            current[path[len("/mocap/"):]].append((types, args))
    return frames


def text(value):
    """A float as oscdump prints it (printf %f) from the float32 sent."""
    return "%f" % f32(value)


def check_osc_frame(f, got):
    """(wrong values, complete): a lost datagram makes a frame set incomplete,
    a message that came with other content than sent is wrong."""
    markers, bodies, joints = expected_frame(f)
    problems = []
    for types, args in got["heads"]:
        if types != "hhhhiiii" or [int(a) for a in args[4:]] != [len(markers), 3, 5, 1]:
            problems.append(f"/mocap/frame {types} {args}")
        elif int(args[2]) - int(args[1]) != 700 or int(args[3]) < int(args[2]):
            problems.append(f"/mocap/frame times {args}")
    want = {
        "marker": [("ifffii", [str(i), text(x), text(y), text(z), str(label), str(body)])
                   for i, (x, y, z, label, body) in enumerate(markers)],
        "rigidbody": [("isiiffffffff", [str(b[0]), f'"{BODY_NAMES[b[0]]}"', str(b[1]), str(b[2])] +
                       [text(v) for v in b[3:]]) for b in bodies],
        "joint": [("isfff", [str(j), f'"{JOINT_NAMES[j]}"', text(x), text(y), text(z)])
                  for j, x, y, z in joints],
    }
    complete = True
    for kind, wanted in want.items():
        seen = set()
        for types, args in got[kind]:
            index = int(args[0])
            if index in seen or index >= len(wanted) or (types, args) != wanted[index]:
                problems.append(f"/mocap/{kind} {types} {args[:6]}, sent {wanted[index:index + 1]}")
            seen.add(index)
        complete = complete and len(seen) == len(wanted)
    if f in BIG_FRAMES and complete and len(got["heads"]) < 2:
        problems.append(f"{len(markers)} markers in {len(got['heads'])} bundle(s)")
    return problems[:3], complete


def check_description(descriptions, errors):
    if not descriptions:
        errors.append("zmq: no description message")
        return
    d = descriptions[-1]
    if (d.get("schema") != 1 or d.get("bodies") != BODY_NAMES or d.get("joints") != JOINT_NAMES
            or len(d.get("markers", [])) != 1500 or d["markers"][7] != "M0007"):
        errors.append(f"zmq description {str(d)[:200]}")


def run(publisher_path, zmq, oscdump):
    port = free_udp_port()
    dump = subprocess.Popen([oscdump, "-L", str(port)], stdout=subprocess.PIPE, text=True)
    publisher = None
    try:
        dump_lines = Lines(dump)
        if not wait_for_oscdump(dump_lines, port):
            print(f"FAIL: oscdump on port {port} printed nothing of our probe")
            return 1
        publisher = subprocess.Popen(
            [publisher_path, "--osc", f"127.0.0.1:{port}", "--zmq", "tcp://127.0.0.1:*",
             "--frames", str(FRAMES), "--rate", str(RATE_HZ)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        publisher_lines = Lines(publisher)
        outputs = []
        while (line := publisher_lines.next(30)) not in ("ready", None):
            outputs.append(line.split(" ", 1)[1])
        endpoints = [o.split(" ", 1)[1] for o in outputs if o.startswith("zmq ")]
        if not endpoints:
            print(f"FAIL: the publisher did not start: {publisher_lines.all}")
            return 1
        endpoint = endpoints[0]
        print(f"publisher: {outputs}; oscdump on {port}")

        context = zmq.Context()
        sub = context.socket(zmq.SUB)
        sub.setsockopt(zmq.LINGER, 0)
        sub.setsockopt(zmq.SUBSCRIBE, b"frame")
        sub.setsockopt(zmq.SUBSCRIBE, b"description")
        sub.connect(endpoint)
        zmq_frames, descriptions, latencies_us = {}, [], []
        started = receive_zmq(sub, publisher, publisher_lines, len(outputs), zmq_frames,
                              descriptions, latencies_us)
        sub.close()
        context.term()

        deadline = time.monotonic() + 60
        while len(done_counts(publisher_lines.all)) < len(outputs) and time.monotonic() < deadline:
            time.sleep(0.1)
        done = done_counts(publisher_lines.all)
        # What oscdump still has to print: until every frame set is there, or 10 s.
        deadline = time.monotonic() + 10
        while (time.monotonic() < deadline and
               len([f for f in group_osc(list(dump_lines.all)) if f >= 0]) < FRAMES):
            time.sleep(0.1)
        result = check(started, zmq_frames, descriptions, latencies_us, done,
                       group_osc(list(dump_lines.all)))
        publisher.stdin.close()
        if publisher.wait(60) != 0:
            print(f"FAIL: the publisher exited with {publisher.returncode}")
            result = 1
        return result
    finally:
        if publisher is not None and publisher.returncode is None:
            publisher.stdin.close()
            try:
                publisher.wait(30)
            except subprocess.TimeoutExpired:
                publisher.kill()
        dump.terminate()
        dump.wait(30)


def check_counts(done, errors):
    """The outputs' own counts of frame sets 0..N-1: all offered, none failed.
    A frame set dropped at an output's queue (the machine too busy to send
    it in time) is the drop policy, counted, not a loss."""
    for kind in ("osc", "zmq"):
        c = done.get(kind)
        if c is None:
            errors.append(f"{kind}: the publisher reported no counts")
            continue
        print(f"publisher {kind}: {c}")
        if (c["published"] != FRAMES or c["sent"] + c["dropped"] + c["errors"] != FRAMES
                or c["errors"] != 0 or c["sent"] == 0):
            errors.append(f"{kind}: the output's counts {c}")
        if c["dropped"]:
            print(f"{kind}: {c['dropped']} frame sets dropped at the output's queue (a busy machine)")


def check(started, zmq_frames, descriptions, latencies_us, done, osc_frames):
    errors = []
    if not started:
        errors.append("zmq: no message at all (the publisher never started)")
    check_counts(done, errors)
    sent = {kind: done.get(kind, {}).get("sent", FRAMES) for kind in ("osc", "zmq")}
    if len(zmq_frames) != sent["zmq"]:  # TCP on localhost: every frame set sent arrives
        missing = sorted(set(range(FRAMES)) - set(zmq_frames))
        errors.append(f"zmq: {len(zmq_frames)} frame sets came of {sent['zmq']} sent; "
                      f"missing {missing[:10]}")
    for f in sorted(zmq_frames):
        check_zmq_frame(zmq_frames[f], errors)
    check_description(descriptions, errors)
    if latencies_us:
        ordered = sorted(latencies_us)
        print(f"zmq: sent to received, CLOCK_MONOTONIC: median {ordered[len(ordered) // 2]} us, "
              f"max {ordered[-1]} us")
        if ordered[0] < 0:
            errors.append(f"zmq: received before sent ({ordered[0]} us): not one clock")

    complete = 0
    for f in range(FRAMES):
        if f not in osc_frames:
            continue
        problems, whole = check_osc_frame(f, osc_frames[f])
        complete += whole and not problems
        if problems:
            errors.append(f"osc frame {f}: " + "; ".join(problems))
        elif not whole:
            print(f"osc frame {f}: incomplete (a datagram lost)")
    print(f"osc: {complete} frame sets complete of {sent['osc']} sent; "
          f"zmq: {len(zmq_frames)} of {sent['zmq']}")
    if complete < sent["osc"] * 0.99:  # UDP: allowed to lose 1%
        errors.append(f"osc: only {complete} frame sets complete of {sent['osc']} sent")
    for e in errors[:20]:
        print("FAIL:", e)
    return 1 if errors else 0


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    try:
        import zmq
    except ImportError:
        print(f"SKIP: pyzmq is not installed for {sys.executable} (Debian python3-zmq; "
              "bash scripts/setup.sh)")
        return SKIPPED
    oscdump = shutil.which("oscdump")
    if oscdump is None:
        print("SKIP: oscdump not found (Debian liblo-tools; bash scripts/setup.sh)")
        return SKIPPED
    return run(sys.argv[1], zmq, oscdump)


if __name__ == "__main__":
    sys.exit(main())
