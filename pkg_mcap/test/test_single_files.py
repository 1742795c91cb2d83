"""rosbag2's single storage files, as `ros2 bag` takes them: a ``.db3`` or ``.mcap`` file given
by its path, and a folder holding one storage file without metadata.yaml, for info, export,
reindex, analyze.sh and replay_node. The SQLite3 bag is written by rosbags (not ours), and its
message counts are checked against the metadata.yaml rosbags wrote beside it."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from rostest_util import rosbags_sqlite_bag, run_module

ROOT = Path(__file__).resolve().parents[2]
TALKER = ROOT / "tests" / "realbags" / "talker"  # rosbag2's own, copied into the repository


def tool(*args, module="pkg_mcap.bag_tools"):
    return subprocess.run([sys.executable, "-m", module, *map(str, args)],
                          capture_output=True, text=True, timeout=180)


@pytest.fixture(scope="module")
def sqlite_bag(tmp_path_factory):
    folder = tmp_path_factory.mktemp("db3") / "bag"
    rosbags_sqlite_bag(folder, 300, lambda n: (["pendulum_1", "pendulum_2", "cart"],
                                               [0.6 - n * 1e-3, -0.4, 0.0], [0.0] * 3,
                                               [0.0] * 3), chatter_every=3)
    return folder


def listed_counts(folder: Path) -> dict:
    info = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return {t["topic_metadata"]["name"]: t["message_count"]
            for t in info["topics_with_message_count"]}, info["message_count"]


def test_info_of_a_db3_given_as_a_file_counts_as_its_metadata_does(sqlite_bag):
    (db3,) = sqlite_bag.glob("*.db3")
    counts, total = listed_counts(sqlite_bag)
    done = tool("info", db3)
    assert done.returncode == 0, done.stderr
    assert "Storage id:        sqlite3" in done.stdout and "State:             complete" in \
        done.stdout
    assert f"Messages:          {total}" in done.stdout
    for topic, count in counts.items():
        assert f"Topic: {topic} | Type:" in done.stdout and f"| Count: {count} |" in \
            done.stdout.split(f"Topic: {topic} ")[1].splitlines()[0]
    assert not list(sqlite_bag.glob("*-journal")) and not list(sqlite_bag.glob("*-wal"))


def test_a_folder_with_one_storage_file_and_no_metadata_is_a_bag(sqlite_bag, tmp_path):
    (db3,) = sqlite_bag.glob("*.db3")
    alone = tmp_path / "alone"
    alone.mkdir()
    shutil.copy(db3, alone)
    _, total = listed_counts(sqlite_bag)
    done = tool("info", alone)
    assert done.returncode == 0 and f"Messages:          {total}" in done.stdout, done.stderr
    assert "has no metadata.yaml: reading its 1 .db3 file(s)" in done.stdout
    mcap_alone = tmp_path / "mcap_alone"
    mcap_alone.mkdir()
    shutil.copy(TALKER / "talker.mcap", mcap_alone)
    done = tool("info", mcap_alone)
    assert done.returncode == 0 and "Messages:          20" in done.stdout, done.stderr


def test_export_reindex_and_analysis_take_a_storage_file(sqlite_bag, tmp_path):
    (db3,) = sqlite_bag.glob("*.db3")
    done = tool("export", db3, "--csv", tmp_path / "csv")
    assert done.returncode == 0, done.stderr
    rows = (tmp_path / "csv" / "chatter.csv").read_text().splitlines()
    assert len(rows) == 1 + 100 and rows[1].endswith("hi 0")
    done = tool("reindex", db3)
    assert done.returncode == 0 and "complete" in done.stderr, done.stderr
    done = tool(db3, "--out", tmp_path / "analysis", "--no-figures",
                module="pkg_analysis.analyze")
    assert done.returncode == 0, done.stderr
    assert "analysed bag: 300 states" in done.stderr, done.stderr  # the file's stem
    done = tool("info", TALKER / "talker.mcap")
    assert done.returncode == 0 and "State:             complete" in done.stdout


def test_replay_takes_a_db3_file(sqlite_bag, ros_domain):
    (db3,) = sqlite_bag.glob("*.db3")
    done = run_module("pkg_mcap.replay_node", "-p", f"bag:={db3}", "-p", "rate:=10.0",
                      "-p", "discovery_timeout:=0.5", timeout=120)
    assert done.returncode == 0, done.stderr
    assert "replay: done, 400 messages published" in done.stdout + done.stderr
