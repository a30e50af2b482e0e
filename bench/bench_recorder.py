"""Recorder benchmark: write speed, sustained rate over DDS without drops, resident size over time.

1. BagWriter alone (no DDS): GearState-sized messages per second and MB/s, per compression.
2. The recorder process recording /gear/state from a publisher process (reliable, loopback) at
   rising rates, 3 s each: received = published and no sequence gap means no drop.
3. Under load (``--load-seconds``, default 120 s): the simulator's chain at 1 kHz on every topic
   (gear_dynamics realtime, a GearState every 1 ms step; runway at 1 kHz; shimmy_damper answering
   each state with a torque: 1 kHz) and two CPU-bound processes beside, recorded with the
   recorder's defaults. The bag is then read back with mcap's streaming reader and mcap_ros2's
   decoder, not with the recorder's counters: the GearState.step numbers must be consecutive from
   step 0 and the torque, runway and speed-command sequence numbers in the file must have no gap
   (also printed: how many states have their torque, which the damper's own losses lower). A
   plain rclpy subscriber beside (the witness) counts its own gaps: what it loses too is the
   machine's load, not the recorder. ``--baseline EXE`` records the same run with another recorder
   side by side (e.g. main's, for an A/B under the same load). Prints the load (load average, the
   burners' and the recorders' CPU).
4. The recorder's resident set size (RSS) at 1 kHz sampled every 30 s up to 2.5 minutes, and the
   growth per minute (least squares over the last minute) extrapolated to 10 minutes (the issue asks for
   10 min; the bench keeps to ~3 min in all and says what it extrapolated).

Run: ``make bench`` (or ``.venv/bin/python bench/bench_recorder.py [--only load] [--load-seconds S]
[--baseline OTHER_RECORDER]`` with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a ROS_DOMAIN_ID of your own). Numbers vary with the
load of the machine; the printed lines say what was measured.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import psutil
import yaml

BIN = Path(sys.prefix) / "bin"
RATES = (1000, 2000, 3000, 5000)  # Hz, up to the first with drops
RATE_SECONDS = 3.0
RSS_RATE = 1000  # Hz
RSS_MINUTES = (0.5, 1.0, 1.5, 2.0, 2.5)  # samples; growth fitted over the last minute

PUBLISHER = textwrap.dedent("""
    import sys, time, rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
    from nlg_msgs.msg import GearState
    rate, seconds = float(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node('bench_publisher')
    pub = node.create_publisher(GearState, '/gear/state',
                                QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                                           reliability=ReliabilityPolicy.RELIABLE))
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    msg, k = GearState(), 0
    t0 = time.monotonic()
    while True:
        now = time.monotonic() - t0
        if now >= seconds:
            break
        due = int(now * rate) + 1
        while k < due:
            msg.step, msg.speed, msg.lateral_deflection = k, k * 1e-3, (k % 997) * 1e-6
            msg.header.stamp.sec, msg.header.stamp.nanosec = k // 1000, (k % 1000) * 1000000
            pub.publish(msg)
            k += 1
        time.sleep(0.0005)
    late = (time.monotonic() - t0) - seconds
    time.sleep(1.0)
    print(k, f'{late:.3f}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
""")


def writer_alone(tmp: Path) -> None:
    from nlg_msgs.msg import GearState
    from rclpy.serialization import serialize_message

    from nlg_sim_pkg.recording.bag_writer import BagWriter
    from nlg_sim_pkg.recording.message_definitions import DefinitionSource

    data = [serialize_message(GearState(step=k, speed=k * 1e-3, lateral_deflection=(k % 997) * 1e-6))
            for k in range(1000)]
    definition = DefinitionSource().full_text("nlg_msgs/msg/GearState")
    n = 100_000
    for compression in ("zstd", "lz4", "none"):
        bag = BagWriter(tmp / f"alone_{compression}", compression=compression, flush_interval=1.0)
        bag.add_topic("/gear/state", "nlg_msgs/msg/GearState", definition)
        t0 = time.perf_counter()
        for k in range(n):
            bag.write("/gear/state", data[k % 1000], k * 1000, k * 1000, k)
        totals = bag.close()
        dt = time.perf_counter() - t0
        print(f"bench_recorder: BagWriter alone, {compression:4s}: {n / dt:9.0f} msg/s, "
              f"{totals.payload_bytes / dt / 1e6:6.1f} MB/s of CDR, file {totals.file_bytes / 1e6:.2f} MB "
              f"({totals.file_bytes / totals.payload_bytes:.2f} of {totals.payload_bytes / 1e6:.1f} MB)")


def start_recorder(out: Path, log: Path, flush_interval: float = 1.0) -> subprocess.Popen:
    args = [str(BIN / "recorder"), "--ros-args", "-p", f"output_dir:={out}", "-p", "topics:=['/gear/state']",
            "-p", "topic_types:=['/gear/state=nlg_msgs/msg/GearState']", "-p", f"flush_interval:={flush_interval}"]
    return subprocess.Popen(args, stdout=open(log, "w"), stderr=subprocess.STDOUT)


def wait_recording(log: Path, proc: subprocess.Popen) -> None:
    deadline = time.monotonic() + 30
    while "recording /gear/state" not in log.read_text():
        if proc.poll() is not None or time.monotonic() > deadline:
            raise SystemExit(f"bench_recorder: recorder did not start:\n{log.read_text()}")
        time.sleep(0.05)


def finish(proc: subprocess.Popen, out: Path) -> dict:
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=30)
    return yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def sustained_rate(tmp: Path) -> None:
    best = None
    for rate in RATES:
        out, log = tmp / f"rate_{rate}", tmp / f"rate_{rate}.log"
        rec = start_recorder(out, log)
        wait_recording(log, rec)
        pub = subprocess.run([sys.executable, "-c", PUBLISHER, str(rate), str(RATE_SECONDS)], capture_output=True,
                             text=True, timeout=120)
        if pub.returncode != 0:
            raise SystemExit(f"bench_recorder: publisher failed:\n{pub.stderr[-2000:]}")
        published, late = int(pub.stdout.split()[0]), float(pub.stdout.split()[1])
        info = finish(rec, out)
        recorded = info["message_count"]
        gaps = int(info["custom_data"]["messages_dropped"])
        mb = sum(p.stat().st_size for p in out.iterdir()) / 1e6
        achieved = published / (RATE_SECONDS + max(0.0, late))
        ok = recorded == published and gaps == 0
        print(f"bench_recorder: {rate:6d} Hz asked, {achieved:7.0f} Hz published ({published} msgs): recorded "
              f"{recorded}, drops {published - recorded} (sequence gaps {gaps}), file {mb:.2f} MB "
              f"-> {'no drops' if ok else 'DROPS'}")
        if ok:
            payload = recorded * 156  # bytes of one GearState (CDR, empty frame_id)
            best = (achieved, payload / (RATE_SECONDS + max(0.0, late)) / 1e6)
        else:
            break
    if best:
        more = " (the highest rate tried: at least this)" if ok else ""
        print(f"bench_recorder: sustained without drops: {best[0]:.0f} msg/s, {best[1]:.2f} MB/s of CDR{more} "
              "(publisher and recorder in Python on the same 2 cores)")


def rss_over_time(tmp: Path) -> None:
    out, log = tmp / "rss", tmp / "rss.log"
    rec = start_recorder(out, log)
    wait_recording(log, rec)
    seconds = RSS_MINUTES[-1] * 60 + 2
    pub = subprocess.Popen([sys.executable, "-c", PUBLISHER, str(RSS_RATE), str(seconds)], stdout=subprocess.PIPE,
                           text=True)
    proc = psutil.Process(rec.pid)
    t0 = time.monotonic()
    samples = []
    for minutes in RSS_MINUTES:
        while time.monotonic() - t0 < minutes * 60 + 1.5:
            time.sleep(0.5)
        samples.append((minutes, proc.memory_info().rss / 2**20))
    published = int(pub.communicate(timeout=60)[0].split()[0])
    info = finish(rec, out)
    fit = [(m, r) for m, r in samples if m >= RSS_MINUTES[-1] - 1.0]
    mean_m = sum(m for m, _ in fit) / len(fit)
    mean_r = sum(r for _, r in fit) / len(fit)
    slope = sum((m - mean_m) * (r - mean_r) for m, r in fit) / sum((m - mean_m) ** 2 for m, _ in fit)
    at_1 = dict(samples)[1.0]
    rss = ", ".join(f"{r:.1f} MiB at {m:g} min" for m, r in samples)
    print(f"bench_recorder: RSS at {RSS_RATE} Hz: {rss}")
    last_m, last_r = samples[-1]
    at_10 = last_r + slope * (10 - last_m)
    print(f"bench_recorder: RSS growth {slope:+.2f} MiB/min over the last minute; extrapolated to 10 min: "
          f"{at_10:.1f} MiB ({at_10 - at_1:+.1f} MiB over the 1-min size); recorded "
          f"{info['message_count']} of {published} messages (sequence gaps {info['custom_data']['messages_dropped']})")


BURNER = "while True: pass"  # one CPU-bound process
WITNESS = textwrap.dedent("""
    # a second subscriber beside the recorder: the gaps it sees too were lost at the publisher
    import signal, rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
    from nlg_msgs.msg import GearState, RunwayExcitation, SpeedCommand
    rclpy.init()
    node = rclpy.create_node('bench_witness')
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE)
    gaps, last, stop = {}, {}, []
    def on(topic, info):
        seq = info['publication_sequence_number']
        if topic in last and seq > last[topic] + 1:
            gaps[topic] = gaps.get(topic, 0) + seq - last[topic] - 1
        last[topic] = seq
    for topic, cls in (('/runway/excitation', RunwayExcitation), ('/nlg/speed_command', SpeedCommand),
                       ('/gear/state', GearState)):
        node.create_subscription(cls, topic, lambda m, info, t=topic: on(t, info), qos)
    signal.signal(signal.SIGINT, lambda *a: stop.append(1))
    while not stop:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(' '.join(f'{t}={gaps.get(t, 0)}' for t in sorted(last)), flush=True)
""")


def node(name: str, cwd: Path, exe: Path | None = None, node_name: str = "", **values: object) -> subprocess.Popen:
    args = [str(exe or BIN / name), "--ros-args", *(["-r", f"__node:={node_name}"] if node_name else [])]
    for key, value in values.items():
        args += ["-p", f"{key}:={str(value).lower() if isinstance(value, bool) else value}"]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    log = cwd / f"{node_name or name}.log"
    return subprocess.Popen(args, cwd=cwd, env=env, stdout=open(log, "w"), stderr=subprocess.STDOUT)


def read_back(path: Path) -> dict[str, list[tuple[int, object]]]:
    """Every message of the file, by a streaming read (no summary needed): {topic: [(sequence, decoded)]}."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from mcap_ros2.decoder import DecoderFactory

    factory = DecoderFactory()
    schemas, channels, decoders, out = {}, {}, {}, {}
    with open(path, "rb") as f:
        for record in StreamReader(f, skip_magic=False).records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                channel = channels[record.channel_id]
                if channel.id not in decoders:
                    decoders[channel.id] = factory.decoder_for("cdr", schemas[channel.schema_id])
                out.setdefault(channel.topic, []).append((record.sequence, decoders[channel.id](record.data)))
    return out


def stamp(msg: object) -> tuple[int, int]:
    return (msg.header.stamp.sec, msg.header.stamp.nanosec)  # type: ignore[attr-defined]


def cpu_share(times: list, wall: float) -> str:
    """'N %' of a core between two psutil cpu_times samples."""
    return f"{(times[1].user + times[1].system - times[0].user - times[0].system) / wall * 100:.0f} %"


def check_bag(label: str, bag: Path, log: Path, info: dict, cpu: str, wall: float) -> None:
    """Read one recorder's bag back (streaming) and print what it holds and what it lost."""
    custom = info["custom_data"]
    for line in [line for line in log.read_text().splitlines() if "[WARN]" in line][:3]:
        print(f"bench_recorder: under load, {label} warned: {line[:300]}")
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    messages = read_back(next(bag.glob("*.mcap")))
    states = [m for _, m in messages.get("/gear/state", [])]
    steps = [m.step for m in states]
    step_gaps = sum(1 for a, b in zip(steps, steps[1:]) if b != a + 1)
    torque_stamps = {stamp(m) for _, m in messages.get("/gear/steering_torque", [])}
    answered = sum(1 for m in states if stamp(m) in torque_stamps)
    gaps = {t: sum(b - a - 1 for a, b in zip(seq, seq[1:]) if b > a + 1)
            for t in ("/gear/steering_torque", "/runway/excitation", "/nlg/speed_command")
            for seq in [[q for q, _ in messages.get(t, [])]]}
    lost = custom.get("messages_lost_before_recorder", "-")
    dropped = custom.get("messages_dropped_by_queue", "-")
    peak = f"{int(custom['cache_peak_bytes']) / 1e3:.1f} kB" if "cache_peak_bytes" in custom else "-"
    print(f"bench_recorder: under load, {label} (CPU {cpu} of a core): recorded "
          f"{', '.join(f'{t} {n}' for t, n in sorted(counts.items()))}; its counts: dropped {custom['messages_dropped']}"
          f" ({lost} lost before it, {dropped} by its queue), cache peak {peak}")
    ok = bool(steps) and steps[0] == 0 and step_gaps == 0 and not any(gaps.values())
    print(f"bench_recorder: under load, {label}, read back (mcap stream): GearState.step "
          f"{steps[0] if steps else '-'}..{steps[-1] if steps else '-'}, {len(steps)} states "
          f"({len(steps) / wall:.0f} /s), {step_gaps} breaks in the steps "
          f"({(steps[-1] - steps[0] + 1 - len(steps)) if steps else 0} states missing); sequence gaps in the file "
          f"{', '.join(f'{t} {n}' for t, n in gaps.items())} -> {'0 messages lost' if ok else 'LOST MESSAGES'}; "
          f"{answered} of {len(states)} states have their torque (the damper's own losses show here)")


def under_load(tmp: Path, seconds: float, baseline: Path | None) -> None:
    out = tmp / "load"
    out.mkdir()
    load_before = os.getloadavg()
    burners = [subprocess.Popen([sys.executable, "-c", BURNER]) for _ in range(2)]
    recorders = {"this recorder": node("recorder", out, output_dir=out / "bag")}
    if baseline is not None:  # side by side, same chain, same load
        recorders["baseline recorder"] = node("recorder", out, exe=baseline, node_name="recorder_baseline",
                                              output_dir=out / "bag_baseline")
    witness = subprocess.Popen([sys.executable, "-c", WITNESS], stdout=subprocess.PIPE, text=True)
    chain: list[subprocess.Popen] = []
    try:
        time.sleep(1.0)
        chain = [node("gear_dynamics", out, dt=0.001, publish_every=1, clock_mode="realtime",
                      min_subscribers=2 + len(recorders)),  # the recorders, the damper, the witness
                 node("shimmy_damper", out),
                 node("runway", out, rate=1000.0, seed=3),
                 node("speed_ramp", out, start_speed=0.0, end_speed=30.0, rate=0.25, min_subscribers=1 + len(recorders))]
        watched = {label: psutil.Process(p.pid) for label, p in recorders.items()}
        watched.update({f"burner {i + 1}": psutil.Process(b.pid) for i, b in enumerate(burners)})
        cpu0, t0 = {k: p.cpu_times() for k, p in watched.items()}, time.monotonic()
        time.sleep(seconds)
        cpu1, t1 = {k: p.cpu_times() for k, p in watched.items()}, time.monotonic()
        load_during = os.getloadavg()
        for proc in chain:  # the gear first (the damper answers its last states), then the rest, then the recorders
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=30)
            time.sleep(2.0 if proc is chain[0] else 0.0)
        time.sleep(1.0)
        infos = {label: finish(p, out / ("bag" if label == "this recorder" else "bag_baseline"))
                 for label, p in recorders.items()}
        witness.send_signal(signal.SIGINT)
        witnessed = witness.communicate(timeout=30)[0].strip()
    finally:
        for proc in [*burners, *chain, *recorders.values(), witness]:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    wall = t1 - t0
    cpu = {k: cpu_share([cpu0[k], cpu1[k]], wall) for k in watched}
    print(f"bench_recorder: under load, {wall:.0f} s: load average {load_before[0]:.2f} before, {load_during[0]:.2f} "
          f"during (1-min), {os.cpu_count()} cores; burners at {cpu['burner 1']}, {cpu['burner 2']} of a core; a "
          f"plain subscriber beside the recorders saw sequence gaps {witnessed or '(none received)'}")
    for label in recorders:
        bag = out / ("bag" if label == "this recorder" else "bag_baseline")
        log = out / ("recorder.log" if label == "this recorder" else "recorder_baseline.log")
        check_bag(label, bag, log, infos[label], cpu[label], wall)


def main() -> int:
    parser = argparse.ArgumentParser(description="recorder benchmark")
    parser.add_argument("--only", choices=("writer", "rate", "load", "rss"), help="run one part only")
    parser.add_argument("--load-seconds", type=float, default=120.0, help="duration of the run under load [s]")
    parser.add_argument("--baseline", type=Path, help="another recorder executable (e.g. main's "
                        "/work/main/.venv/bin/recorder) recording the same run under load side by side")
    args = parser.parse_args()
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
        print("bench_recorder: set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (make bench does)", file=sys.stderr)
        return 2
    if not args.load_seconds > 0:
        print("bench_recorder: --load-seconds must be > 0 s", file=sys.stderr)
        return 2
    if args.baseline is not None and not os.access(args.baseline, os.X_OK):
        print(f"bench_recorder: --baseline {args.baseline} is not an executable", file=sys.stderr)
        return 2
    t0 = time.monotonic()
    parts = {"writer": writer_alone, "rate": sustained_rate, "load": lambda tmp: under_load(tmp, args.load_seconds, args.baseline),
             "rss": rss_over_time}
    with tempfile.TemporaryDirectory(prefix="bench_recorder_") as tmp:
        for name, part in parts.items():
            if args.only in (None, name):
                part(Path(tmp))
    print(f"bench_recorder: done in {time.monotonic() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
