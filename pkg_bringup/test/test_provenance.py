"""Runs that say where they came from: the bag's custom_data and MCAP metadata name the
scenario, law and every parameter, and --from-bag repeats a lockstep run bit for bit."""

import json
import os
import subprocess
from pathlib import Path

import yaml
from mcap.reader import make_reader
from pkg_common.domains import private_domain

ROOT = Path(__file__).resolve().parents[2]


def experiment(*args):
    env = {**os.environ, "ROS_DOMAIN_ID": str(private_domain())}
    return subprocess.run(["bash", str(ROOT / "scripts" / "run_experiment.sh"), *map(str, args)],
                          capture_output=True, text=True, timeout=240, env=env)


def messages(bag: Path, topic: str) -> list[bytes]:
    found = []
    for path in sorted(bag.glob("*.mcap")):
        with open(path, "rb") as handle:
            found += [m.data for _, c, m in make_reader(handle).iter_messages(topics=[topic])]
    return found


def test_a_bag_says_how_it_was_made_and_from_bag_repeats_it_bit_for_bit(tmp_path):
    first = experiment("--scenario", "friction_disturbance", "--law", "fpt_svd", "--duration",
                       "1", "--param", "controller:fpt_svd.K:=15.0", "--param",
                       "disturbance:seed:=7", "--out", tmp_path / "first")
    assert first.returncode == 0, first.stderr
    # read as rosbag2 writes it: metadata.yaml's custom_data, strings only
    info = yaml.safe_load((tmp_path / "first" / "metadata.yaml").read_text())
    custom = info["rosbag2_bagfile_information"]["custom_data"]
    assert (custom["scenario"], custom["law"], custom["sync"], custom["duration"]) == (
        "friction_disturbance", "fpt_svd", "lockstep", "1.0")
    assert all(isinstance(v, str) for v in custom.values())
    controller = json.loads(custom["parameters.controller"])
    assert controller["fpt_svd.K"] == 15.0 and controller["law"] == "fpt_svd"
    assert json.loads(custom["parameters.disturbance"])["seed"] == 7
    assert json.loads(custom["machine"])["cores"] >= 1 and custom["lab_version"]
    # and in the MCAP file itself, by mcap's own reader
    mcap = next((tmp_path / "first").glob("*.mcap"))
    with open(mcap, "rb") as handle:
        records = {r.name: r.metadata for r in make_reader(handle).iter_metadata()}
    assert records["adaptive_control_lab.provenance"] == custom
    # the analysis prints it
    assert "made by: friction_disturbance / fpt_svd / lockstep" in first.stderr
    again = experiment("--from-bag", tmp_path / "first", "--out", tmp_path / "again")
    assert again.returncode == 0, again.stderr
    for topic in ("/joint_states", "/joint_commands", "/disturbance"):
        assert messages(tmp_path / "again", topic) == messages(tmp_path / "first", topic), topic
    repeated = yaml.safe_load((tmp_path / "again" / "metadata.yaml").read_text())[
        "rosbag2_bagfile_information"]["custom_data"]
    assert json.loads(repeated["parameters.controller"])["fpt_svd.K"] == 15.0
    assert "--from-bag" in repeated["command"]


def test_from_bag_refuses_a_bag_that_does_not_say_how_it_was_made(tmp_path):
    bag = next(p for p in sorted((ROOT / "tests" / "realbags").iterdir()) if p.is_dir())
    done = experiment("--from-bag", bag, "--out", tmp_path / "run")
    assert done.returncode == 2, done.stderr
    assert "does not say how it was made" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "run").exists()
