"""Recorder throughput without loss (target >= 20,000 messages/s), the analysis of a 20 s
run (target <= 2 s), and the readers under hostile files: each shape at two sizes, its time
and peak RSS and their ratio (linear: about 2x for 2x), measured in one run.

    python -m benchmarks.bench_mcap [hostile]   # hostile: only the hostile shapes"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import rclpy
from pkg_analysis.analyze import analyse
from pkg_common.messages import graph_qos, joint_state, ns_to_stamp
from pkg_common.names import JOINT_NAMES
from pkg_controllers.closed_loop import run_closed_loop
from pkg_controllers.laws import ControllerConfig, make_law
from pkg_mcap.bag_writer import BagWriter
from pkg_mcap.reader import read_bag
from pkg_plant.params import ROUGH_MODEL, PlantConfig
from pkg_plant.stepper import PlantState, PlantStepper
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState


def lossless_at(rate: int, seconds: float = 2.0, burst: int = 100) -> tuple[float, int, int]:
    """Publish ``rate`` messages/s for ``seconds`` to a recorder; (achieved rate, sent, kept)."""
    n = int(rate * seconds)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "bag"
        proc = subprocess.Popen([sys.executable, "-m", "pkg_mcap.recorder_node", "--ros-args",
                                 "-p", f"output:={folder}", "-p", "topics:=[/bench]"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        context = rclpy.Context()
        rclpy.init(context=context)
        node = Node("bench_talker", context=context)
        # A deep publisher history: DDS acknowledges in batches, and with keep-last 1000 a
        # writer at tens of kHz overwrites samples before they are acknowledged. Here the
        # recorder is what is measured.
        pub = node.create_publisher(JointState, "/bench", graph_qos(depth=200000))
        pause = threading.Event()
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            pause.wait(0.05)  # discovery runs in the middleware's own threads
        msgs = [joint_state(i * 1000, JOINT_NAMES, (i, 0, 0), (0, 0, 0), (0, 0, 0))
                for i in range(burst)]
        t0 = time.perf_counter()
        for b in range(n // burst):
            for m in msgs:
                pub.publish(m)
            ahead = t0 + (b + 1) * burst / rate - time.perf_counter()
            if ahead > 0:
                pause.wait(ahead)  # rate keeping
        achieved = n / (time.perf_counter() - t0)
        pub.wait_for_all_acked(Duration(seconds=30))
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        return achieved, n, len(read_bag(folder)["/bench"])


def synthetic_run(folder: Path, duration: float = 20.0) -> None:
    """A 20 s bag of the graph's topics, written from the in-process loop."""
    r = run_closed_loop(PlantStepper(PlantConfig(friction_enabled=True)),
                        make_law(ControllerConfig(law="fpt_svd", estimate=ROUGH_MODEL)),
                        PlantState.make((0.6, -0.4, 0.0)), duration)
    w = BagWriter(folder)
    for topic in ("/joint_states", "/joint_commands", "/plant/friction", "/disturbance",
                  "/controller/reference", "/controller/internals"):
        w.add_topic(topic, "sensor_msgs/msg/JointState")
    w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    names = ["law_fpt_svd", *r.internals]
    for n in range(len(r.t)):
        t = n * 1_000_000
        w.write("/joint_states", serialize_message(joint_state(t, JOINT_NAMES, r.q[n], r.qd[n],
                                                               r.effort[n])), t, t)
        w.write("/joint_commands", serialize_message(joint_state(t, JOINT_NAMES, (), (),
                                                                 r.effort[n])), t, t)
        w.write("/plant/friction", serialize_message(joint_state(
            t, JOINT_NAMES, r.bristle_state[n], (), r.friction[n])), t, t)
        w.write("/disturbance", serialize_message(joint_state(t, JOINT_NAMES, (), (),
                                                              r.disturbance[n])), t, t)
        w.write("/controller/reference", serialize_message(joint_state(
            t, JOINT_NAMES, r.q_nominal[n], r.qd_nominal[n], (0, 0, 0))), t, t)
        w.write("/controller/internals", serialize_message(joint_state(
            t, names, [1.0, *(v[n] for v in r.internals.values())])), t, t)
        w.write("/clock", serialize_message(Clock(clock=ns_to_stamp(t))), t)
    w.close()


def hostile_shapes(folder: Path) -> dict:
    """name -> (small file, large file, the command that reads it): the shapes of issue 34."""

    import lz4.frame
    import zstandard
    from mcap.writer import CompressionType, Writer

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "pkg_mcap" / "test"))
    from test_hostile_bags import chunk_record, fake_chunks, footer, header, wide_message

    def zeros(mib: int, declared: int | None = None) -> bytes:
        squeeze = zstandard.ZstdCompressor().compressobj()
        data = b"".join(squeeze.compress(bytes(1 << 20)) for _ in range(mib)) + squeeze.flush()
        return header() + chunk_record(b"", "zstd", data, declared or mib << 20) + footer()

    def many(count: int) -> bytes:
        from io import BytesIO

        stream = BytesIO()
        writer = Writer(stream, chunk_size=1 << 30, compression=CompressionType.ZSTD)
        writer.start(profile="", library="bench")
        channel = writer.register_channel("/x", "cdr", writer.register_schema("x", "", b""))
        for _ in range(count):
            writer.add_message(channel, 5, b"\x00\x01\x00\x00", 5)
        writer.finish()
        return stream.getvalue()

    lz4_liar = [header() + chunk_record(b"", "lz4", lz4.frame.compress(bytes(n << 20)), 100)
                + footer() for n in (150, 300)]
    shapes = {"zstd chunk honestly declaring 64 / 128 MiB of zeros": [zeros(64), zeros(128)],
              "zstd chunk declaring 3 / 6 GiB (over the cap)": [zeros(8, 3 << 30),
                                                                zeros(16, 6 << 30)],
              "lz4 chunk declaring 100 B, holding 150 / 300 MiB": lz4_liar,
              "one chunk of 1.5 / 3 million small messages": [many(1_500_000),
                                                              many(3_000_000)],
              "damage, then 10,000 / 20,000 fake chunk headers": [fake_chunks(10_000),
                                                                  fake_chunks(20_000)],
              "one message of 20,000 / 40,000 float64 fields": [wide_message(20_000),
                                                                  wide_message(40_000)]}
    out = {}
    for k, (name, (small, large)) in enumerate(shapes.items()):
        paths = []
        for size, data in (("small", small), ("large", large)):
            path = folder / f"{k}-{size}.mcap"
            path.write_bytes(data)
            paths.append(path)
        out[name] = (*paths, ["export", "--csv"] if "fields" in name else ["info"])
    return out


def measured(command: list, path: Path, folder: Path) -> tuple[float, float]:
    """(seconds, peak RSS MiB) of ``bag.sh COMMAND path`` in a process of its own (VmHWM)."""
    args = [*command[:1], str(path), *command[1:]]
    if command[0] == "export":
        args.append(str(folder / f"tables-{path.stem}"))
    code = ("import runpy, sys, atexit\n"
            "def hwm():\n"
            "    line = [l for l in open('/proc/self/status') if l.startswith('VmHWM')][0]\n"
            "    print('HWM', int(line.split()[1]) / 1024, file=sys.stderr)\n"
            "atexit.register(hwm)\n"
            f"sys.argv = ['bag.sh', *{args!r}]\n"
            "runpy.run_module('pkg_mcap.bag_tools', run_name='__main__')\n")
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=600)
    seconds = time.perf_counter() - t0
    rss = float(done.stderr.rsplit("HWM", 1)[1].split()[0])
    return seconds, rss


def hostile() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for name, (small, large, command) in hostile_shapes(Path(tmp)).items():
            (ts, rs), (tl, rl) = measured(command, small, Path(tmp)), \
                measured(command, large, Path(tmp))
            print(f"{name} ({small.stat().st_size / 1e6:.2f} / {large.stat().st_size / 1e6:.2f}"
                  f" MB, bag.sh {command[0]}): {ts:.2f} / {tl:.2f} s (x{tl / ts:.2f}), peak RSS "
                  f"{rs:.0f} / {rl:.0f} MiB (x{rl / rs:.2f})")


def main() -> None:
    if sys.argv[1:] == ["hostile"]:
        return hostile()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    best = 0.0
    for rate in (5000, 10000, 20000, 40000, 80000):
        achieved, sent, kept = lossless_at(rate)
        print(f"recorder at {rate:,}/s asked ({achieved:,.0f}/s sent): {kept} of {sent} in the "
              f"bag ({'no loss' if kept == sent else 'LOSS'})")
        if kept == sent:
            best = max(best, achieved)
    print(f"recorder: highest lossless rate {best:,.0f} messages/s (target >= 20,000/s: ratio "
          f"{best / 20000:.2f})")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "run20"
        synthetic_run(folder)
        t0 = time.perf_counter()
        analyse([folder], Path(tmp) / "out", make_figures=False, log=lambda m: None)
        tables = time.perf_counter() - t0
        t0 = time.perf_counter()
        analyse([folder], Path(tmp) / "out2", make_figures=True, log=lambda m: None)
        full = time.perf_counter() - t0
        read, crcs = check_cost(next(folder.glob("*.mcap")))
    print(f"analysis of a 20 s run (140,000 messages): metrics {tables:.2f} s (target <= 1 s: "
          f"ratio {1 / tables:.2f}); with the four figures {full:.2f} s")
    print(f"integrity checks of that bag: the CRC32s (every chunk's records, the data section, "
          f"the summary) take {1e3 * crcs:.1f} ms of the {1e3 * read:.1f} ms its file takes to "
          f"read and check ({100 * crcs / read:.1f} %)")
    hostile()


def check_cost(path: Path, repeat: int = 5) -> tuple[float, float]:
    """(seconds to read and check ``path``, seconds of CRC32 over the bytes the checks cover),
    best of ``repeat``."""
    import zlib

    from pkg_mcap.mcap_file import OP_CHUNK, _open_chunk, read_mcap

    data, chunks, pos = path.read_bytes(), [], 8
    while pos + 9 <= len(data):  # every chunk's uncompressed records: what the CRCs cover
        opcode, length = data[pos], int.from_bytes(data[pos + 1:pos + 9], "little")
        if opcode == OP_CHUNK:
            chunks.append(_open_chunk(data[pos + 9:pos + 9 + length])[2])
        pos += 9 + length
    read = min(_timed(lambda: read_mcap(path)) for _ in range(repeat))
    crcs = min(_timed(lambda: [zlib.crc32(c) for c in chunks] + [zlib.crc32(data)])
               for _ in range(repeat))
    return read, crcs


def _timed(work) -> float:
    t0 = time.perf_counter()
    work()
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
