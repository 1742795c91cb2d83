"""The publication-sequence chain that tells an input's own publisher from a stranger."""

from pkg_common.sources import SequenceChain


def test_alone_the_chain_follows_its_publisher_even_across_lost_numbers():
    chain = SequenceChain()
    assert [chain.accept(n, alone=True) for n in (5, 6, 9, 10)] == [True] * 4
    assert chain.refused == 0


def test_beside_a_stranger_only_the_next_number_is_accepted():
    chain = SequenceChain()
    assert chain.accept(500, alone=True)
    # a stranger's writer starts at 1, interleaved with our 501, 502, ...
    taken = [n for n in (1, 501, 2, 502, 3, 503, 900) if chain.accept(n, alone=False)]
    assert taken == [501, 502, 503] and chain.refused == 4


def test_a_stranger_that_catches_up_compromises_the_input_until_it_leaves():
    """CI, 2026-12-17: a stranger answering every state caught up with a controller that
    answered only the newest; after the clash, whichever came first of the two numbers was
    taken, and the stranger's 777 N·m drove the plant for 124 steps."""
    chain = SequenceChain()
    assert chain.accept(100, alone=True)
    ours, theirs = iter(range(101, 200)), iter(range(97, 200))
    taken = []
    # two of theirs for each of ours: 97 98 [101] 99 100 [102] 101 102: the clash
    for _ in range(6):
        for number in (next(theirs), next(theirs), next(ours)):
            if chain.accept(number, alone=False):
                taken.append(number)
    assert taken == [101, 102] and chain.compromised and chain.clashes == 1
    # nothing is told apart any more: neither the next of ours nor of theirs
    assert not chain.accept(chain.last + 1, alone=False)
    chain.restart()  # only our publisher is left (SingleSource checks its GID)
    assert chain.accept(150, alone=True) and chain.accept(151, alone=False)


def test_a_stranger_ahead_of_the_chain_is_caught_when_ours_reaches_it():
    chain = SequenceChain()
    assert chain.accept(10, alone=True)
    assert not chain.accept(11 + 5, alone=False)  # a stranger that began long before
    taken = [n for n in (11, 12, 13, 14, 15) if chain.accept(n, alone=False)]
    assert taken == [11, 12, 13, 14, 15]
    # ours is at 15, the stranger's last was 16: its 17 and our 16 cannot be told apart
    assert not chain.accept(16, alone=False) and chain.compromised


def test_two_writers_before_any_message_are_refused():
    empty = SequenceChain()
    assert not empty.accept(1, alone=False) and empty.last is None
    empty.restart()
    assert empty.accept(1, alone=True)


def _wait(predicate, what: str, timeout: float = 10.0) -> None:
    import time

    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.01)  # polling the graph's state, bounded


def test_newest_only_answers_the_newest_of_a_backlog_and_still_refuses_a_stranger(ros_context):
    """Messages queued while the node was busy reach the callback as one, the newest; each is
    still checked against the chain, so a stranger's queued among them are refused."""
    from pkg_common.messages import graph_qos, joint_state, stamp_to_ns
    from pkg_common.runner import make_executor
    from pkg_common.sources import SingleSource
    from rclpy.duration import Duration
    from rclpy.node import Node
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    topic, names = "/backlog", ("a",)
    sender, stranger_node = (Node(n, context=ros_context) for n in ("sender", "stranger"))
    receiver = Node("receiver", context=ros_context)
    got = []
    source = SingleSource(receiver, JointState, topic, lambda data: got.append(
        stamp_to_ns(deserialize_message(data, JointState).header.stamp)), graph_qos(),
        newest_only=True)
    own = sender.create_publisher(JointState, topic, graph_qos())
    executor = make_executor(ros_context)
    executor.add_node(receiver)
    try:
        _wait(lambda: source.publisher_count() == 1, "the sender to match")

        def send(publisher, stamps):
            for stamp in stamps:
                publisher.publish(joint_state(stamp, names, (0.0,)))
            assert publisher.wait_for_all_acked(timeout=Duration(seconds=10))

        send(own, range(1, 11))  # ten queued before the receiver spins
        executor.spin_once(timeout_sec=5.0)
        assert got == [10] and source.skipped == 9 and source.chain.last == 10
        stranger = stranger_node.create_publisher(JointState, topic, graph_qos())
        _wait(lambda: source.publisher_count() == 2, "the stranger to match")
        for ours in (range(11, 15), range(15, 21)):
            send(stranger, [999])
            send(own, ours)
        executor.spin_once(timeout_sec=5.0)
        for _ in range(3):  # anything still announced: nothing more may reach the callback
            executor.spin_once(timeout_sec=0.05)
        assert got == [10, 20], got
        assert source.skipped == 9 + 9 and source.chain.refused == 2 and source.chain.last == 20
    finally:
        executor.shutdown()
        for node in (sender, stranger_node, receiver):
            node.destroy_node()
