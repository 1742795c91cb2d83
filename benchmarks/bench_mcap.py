"""Recorder throughput without loss (target >= 20,000 messages/s) and the analysis of a 20 s
run (target <= 2 s), measured in one run."""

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


def main() -> None:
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
