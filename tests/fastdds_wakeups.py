"""python tests/fastdds_wakeups.py N: publish N messages on /wake_test (reliable), one every
0.5 ms, once a reader in another process matched, and print how often this process's Fast DDS
event thread was switched in meanwhile ("wakeups K in S s"). The lab's environment is set first, as
every node sets it, so FASTRTPS_DEFAULT_PROFILES_FILE is the lab's profile unless the caller
named another."""

from __future__ import annotations

import os
import sys
import threading
import time

PERIOD_S = 0.0005  # between two samples: the event thread has run meanwhile


def event_thread_switches() -> int:
    total = 0
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/comm") as comm:
                if not comm.read().startswith("dds.ev"):
                    continue
            with open(f"/proc/self/task/{tid}/status") as status:
                total += sum(int(line.split()[1]) for line in status
                             if line.startswith(("voluntary_ctxt", "nonvoluntary_ctxt")))
        except OSError:  # a thread that just ended
            pass
    return total


def main(count: int) -> None:
    from pkg_common.runner import set_default_environment

    set_default_environment()
    import rclpy
    from pkg_common.messages import graph_qos
    from std_msgs.msg import Int32

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("waker", context=context)
    pub = node.create_publisher(Int32, "/wake_test", graph_qos())
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)  # discovery: polled, bounded
    if pub.get_subscription_count() < 1:
        raise SystemExit("no reader on /wake_test within 30 s")
    msg = Int32()
    pace = threading.Event()  # never set: wait() paces, as a lockstep step does (~0.4 ms)
    before, started = event_thread_switches(), time.monotonic()
    for i in range(count):
        msg.data = i
        pub.publish(msg)
        pace.wait(PERIOD_S)
    elapsed = time.monotonic() - started
    print(f"wakeups {event_thread_switches() - before} in {elapsed:.3f} s", flush=True)
    node.destroy_node()
    rclpy.try_shutdown(context=context)


if __name__ == "__main__":
    main(int(sys.argv[1]))
