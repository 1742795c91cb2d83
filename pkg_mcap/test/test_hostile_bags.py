"""A small file may not claim much (issue 34): a chunk is decompressed to at most its declared
size, a declared size over the cap is damage, `info` counts without keeping messages, and the
search for a readable chunk after damage examines at most RESYNC_BUDGET times the file's bytes
(linear, whatever fake chunk headers follow). Bounds are asserted structurally (bytes
examined, messages held) or as a peak RSS far from the bound, never as a time."""

import struct
import subprocess
import sys
import zlib

import lz4.frame
import pytest
import zstandard
from mcap.writer import CompressionType, Writer
from pkg_mcap.mcap_file import MCAP_MAGIC, read_mcap

from pkg_mcap import mcap_file

MiB = 1 << 20


def chunk_record(records: bytes, compression: str, compressed: bytes, declared: int) -> bytes:
    name = compression.encode()
    body = struct.pack("<QQQI", 0, 10, declared, 0) + struct.pack("<I", len(name)) + name + \
        struct.pack("<Q", len(compressed)) + compressed
    return bytes([0x06]) + struct.pack("<Q", len(body)) + body


def header() -> bytes:
    body = struct.pack("<I", 4) + b"ros2" + struct.pack("<I", 4) + b"test"
    return MCAP_MAGIC + bytes([0x01]) + struct.pack("<Q", len(body)) + body


def footer() -> bytes:
    return bytes([0x02]) + struct.pack("<Q", 20) + struct.pack("<QQI", 0, 0, 0) + MCAP_MAGIC


def peak_rss_mb(path, keep: bool = False) -> tuple[float, str]:
    # VmHWM, not ru_maxrss: a child's ru_maxrss starts at its parent's (pytest's) across exec
    code = ("import sys\nfrom pkg_mcap.mcap_file import read_mcap\n"
            f"c = read_mcap(sys.argv[1], keep_messages={keep})\n"
            "hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')][0]\n"
            "print(int(hwm.split()[1]) / 1024)\n"
            "print(c.state(), c.message_count, '; '.join(d.describe() for d in c.damage))\n")
    done = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rss, state = done.stdout.splitlines()[:2]
    return float(rss), state


def test_a_chunk_declaring_gigabytes_is_damage_not_an_allocation(tmp_path):
    compressor = zstandard.ZstdCompressor().compressobj()
    zeros = bytes(MiB)
    compressed = b"".join(compressor.compress(zeros) for _ in range(512)) + compressor.flush()
    path = tmp_path / "bomb.mcap"  # 512 MiB of zeros, declared as 3 GiB, in a few KB
    path.write_bytes(header() + chunk_record(b"", "zstd", compressed, 3 << 30) + footer())
    assert path.stat().st_size < 100_000
    rss, state = peak_rss_mb(path)
    assert state.startswith("DAMAGED 0") and "declares 3221225472 uncompressed bytes" in state
    assert rss < 200  # the 512 MiB are never made


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_a_chunk_holding_more_than_it_declares_stops_at_its_declared_size(tmp_path,
                                                                          compression):
    data = bytes(300 * MiB)
    compressed = zstandard.compress(data) if compression == "zstd" else \
        lz4.frame.compress(data)
    path = tmp_path / "liar.mcap"
    path.write_bytes(header() + chunk_record(b"", compression, compressed, 100) + footer())
    rss, state = peak_rss_mb(path)
    assert state.startswith("DAMAGED 0") and "wrong uncompressed size" in state
    assert rss < 200  # decompressed to 101 bytes, not 300 MiB


def many_small_messages(path, count: int):
    with open(path, "wb") as stream:
        writer = Writer(stream, chunk_size=1 << 30, compression=CompressionType.ZSTD)
        writer.start(profile="", library="test")
        schema = writer.register_schema("x", "ros2msg", b"")
        channel = writer.register_channel("/x", "cdr", schema)
        for _ in range(count):
            writer.add_message(channel, 5, b"\x00\x01\x00\x00", 5, sequence=0)
        writer.finish()


def test_counting_holds_no_message_and_counts_as_reading_does(tmp_path):
    path = tmp_path / "many.mcap"
    many_small_messages(path, 300_000)
    counted, read = read_mcap(path, keep_messages=False), read_mcap(path)
    assert counted.messages == [] and counted.message_count == 300_000
    assert counted.state() == read.state() == "complete"
    assert counted.channel_counts() == read.channel_counts() == {1: 300_000}
    assert counted.tally.by_channel[1] == [300_000, 5, 5, 5, 5]
    kept_rss, _ = peak_rss_mb(path, keep=True)
    counted_rss, _ = peak_rss_mb(path, keep=False)
    assert counted_rss < kept_rss / 1.5, (counted_rss, kept_rss)


def fake_chunks(count: int) -> bytes:
    """Damage, then ``count`` fake chunk headers, each claiming to run to the end of the file
    with records that do not parse."""
    junk = b"\xff" * 64
    one = bytes([0x06]) + b"\x00" * 8  # its length is patched below
    body_head = struct.pack("<QQQI", 0, 1, 0, 0) + struct.pack("<I", 0) + struct.pack("<Q", 0)
    parts = [header(), junk]
    size = len(header()) + len(junk) + count * (len(one) + len(body_head)) + len(footer())
    at = len(header()) + len(junk)
    for _ in range(count):
        length = size - len(footer()) - (at + 9)
        data_len = length - 40
        head = struct.pack("<QQQI", 0, 1, data_len, 0) + struct.pack("<I", 0) + \
            struct.pack("<Q", data_len)
        parts.append(bytes([0x06]) + struct.pack("<Q", length) + head)
        at += 9 + len(head)
    return b"".join(parts) + footer()


def examined(path) -> int:
    seen = [0]
    original = mcap_file._chunk_records

    def counting(data, *args, **kwargs):
        seen[0] += len(data)
        return original(data, *args, **kwargs)

    mcap_file._chunk_records = counting
    try:
        contents = read_mcap(path)
    finally:
        mcap_file._chunk_records = original
    assert contents.state() == "DAMAGED"
    return seen[0]


def test_the_search_after_damage_is_linear_in_the_files_size(tmp_path):
    small, large = tmp_path / "small.mcap", tmp_path / "large.mcap"
    small.write_bytes(fake_chunks(2000))
    large.write_bytes(fake_chunks(4000))
    work = {p: examined(p) for p in (small, large)}
    for path, n in work.items():
        assert n <= mcap_file.RESYNC_BUDGET * path.stat().st_size
    # quadratic would be 4x for twice the bytes; bounded, it is at most about 2x
    assert work[large] <= 2.2 * work[small], work
    assert zlib.crc32(b"") == 0  # (the fake chunks carry CRC 0: no CRC to compute)


def wide_message(fields: int) -> bytes:
    """An MCAP file of one message whose schema has ``fields`` float64 fields (0, 1, ...)."""
    from io import BytesIO

    stream = BytesIO()
    writer = Writer(stream)
    writer.start(profile="ros2", library="test")
    schema = writer.register_schema("x/msg/Wide", "ros2msg", "\n".join(
        f"float64 f{i}" for i in range(fields)).encode())
    channel = writer.register_channel("/wide", "cdr", schema)
    writer.add_message(channel, 1, b"\x00\x01\x00\x00" + struct.pack(
        f"<{fields}d", *range(fields)), 1)
    writer.finish()
    return stream.getvalue()


def test_a_schema_of_twenty_thousand_fields_exports_whole(tmp_path):
    """mcap-ros2-support's parser checked duplicate names with list.count per name (quadratic);
    pkg_mcap.export makes the check a count by Counter: the same refusals, in linear time."""
    from mcap_ros2._vendor.rosidl_adapter.parser import parse_message_string

    from pkg_mcap import export  # noqa: F401 - applies the linear check

    fields = 20_000
    path = tmp_path / "wide.mcap"
    path.write_bytes(wide_message(fields))
    done = subprocess.run([sys.executable, "-m", "pkg_mcap.bag_tools", "export", str(path),
                           "--csv", str(tmp_path / "out")], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    header, row = (tmp_path / "out" / "wide.csv").read_text().splitlines()
    assert header.split(",")[1:4] == ["f0", "f1", "f2"] and len(header.split(",")) == 20_001
    assert row.split(",")[-1] == repr(float(fields - 1))
    with pytest.raises(ValueError, match="duplicate names: x"):
        parse_message_string("a", "B", "float64 x\nint8 y\nfloat64 x\n")
    with pytest.raises(ValueError, match="duplicate names: K"):
        parse_message_string("a", "B", "int8 K=1\nint8 K=2\n")
