"""Recorder benchmark: write speed, sustained rate over DDS without drops, resident size over time.

1. BagWriter alone (no DDS): GearState-sized messages per second and MB/s, per compression.
2. The recorder process recording /gear/state from a publisher process (reliable, loopback) at
   rising rates, 3 s each: received = published and no sequence gap means no drop.
3. The recorder's resident set size (RSS) at 1 kHz sampled every 30 s up to 2.5 minutes, and the
   growth per minute (least squares over the last minute) extrapolated to 10 minutes (the issue asks for
   10 min; the bench keeps to ~3 min in all and says what it extrapolated).

Run: ``make bench`` (or ``.venv/bin/python bench/bench_recorder.py`` with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a ROS_DOMAIN_ID of your own). Numbers vary with the
load of the machine; the printed lines say what was measured.
"""
from __future__ import annotations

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


def main() -> int:
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
        print("bench_recorder: set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (make bench does)", file=sys.stderr)
        return 2
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="bench_recorder_") as tmp:
        writer_alone(Path(tmp))
        sustained_rate(Path(tmp))
        rss_over_time(Path(tmp))
    print(f"bench_recorder: done in {time.monotonic() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
