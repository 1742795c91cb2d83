"""TimedPlayer without ROS: messages go out at their log time scaled by rate, and the player
accounts for how well its caller kept pace (the most at once, the longest gap)."""

from pkg_mcap.player import TimedPlayer
from pkg_mcap.reader import RawMessage


def messages(count: int, period_ns: int = 1_000_000) -> list[RawMessage]:
    return [RawMessage(i * period_ns, "/joint_states", "sensor_msgs/msg/JointState", b"",
                       False) for i in range(count)]


def test_one_message_per_period_when_called_every_period():
    player = TimedPlayer(messages(100), rate=1.0)
    player.start(10.0)
    rounds = [len(player.due(10.0 + k * 1e-3 + 1e-7)) for k in range(100)]  # just after
    assert rounds == [1] * 100 and player.finished
    assert player.largest_burst == 1 and abs(player.longest_gap - 1e-3) < 1e-6


def test_a_caller_stalled_for_12_ms_gets_12_at_once_and_the_gap_is_told():
    player = TimedPlayer(messages(100), rate=1.0)
    player.start(0.0)
    for k in range(10):
        player.due(k * 1e-3 + 1e-7)
    assert len(player.due(0.021 + 1e-7)) == 12  # the messages of 10..21 ms
    assert player.largest_burst == 12 and abs(player.longest_gap - 0.012) < 1e-6


def test_rate_scales_the_schedule():
    player = TimedPlayer(messages(10), rate=2.0)
    player.start(0.0)
    assert len(player.due(0.002 + 1e-7)) == 5  # 4 ms of the bag in 2 ms, and the first at 0
