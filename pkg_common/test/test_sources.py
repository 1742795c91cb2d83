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


def test_a_stranger_that_catches_up_is_a_clash_and_two_writers_before_any_message_are_refused():
    chain = SequenceChain()
    chain.accept(10, alone=True)
    assert chain.accept(11, alone=False)  # the stranger's 11 came first: it is taken...
    assert not chain.accept(11, alone=False) and chain.clashes == 1  # ...and ours collides
    empty = SequenceChain()
    assert not empty.accept(1, alone=False) and empty.last is None
    empty.restart()
    assert empty.accept(1, alone=True)
