"""What comes from outside is data, never an instruction (issue 33), end to end: a live change
made from another shell is recorded and repeated bit for bit; a run claims its --out; a bag's
custom_data cannot choose a file, a folder or a priority; a link where the lab writes is
refused. Each case asserts the exit code, the line naming the cause, no traceback, and that
every file outside the folder given is unchanged (its hash)."""

import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from pkg_bringup.checks import prepare_out
from pkg_bringup.provenance import Repeat
from pkg_bringup.repeats import compare_repeat, recorded_changes
from pkg_common.domains import private_domain
from rostest_util import wait_until

ROOT = Path(__file__).resolve().parents[2]


def env(domain=None) -> dict:
    return {**os.environ, "ROS_DOMAIN_ID": str(domain or private_domain()),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}


def script(name, *args, timeout=240, cwd=None, domain=None):
    return subprocess.run(["bash", str(ROOT / "scripts" / name), *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=env(domain),
                          cwd=cwd)


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def tree(folder: Path) -> dict:
    return {str(p.relative_to(folder)): digest(p) for p in sorted(folder.rglob("*"))
            if p.is_file() and not p.is_symlink()}


def messages(bag: Path, topics) -> list:
    """(topic, log_time, data) of every message, by mcap's own reader (not ours)."""
    out = []
    for file in sorted(bag.glob("*.mcap")):
        with open(file, "rb") as handle:
            for _, channel, message in make_reader(handle).iter_messages(topics=list(topics)):
                out.append((channel.topic, message.log_time, message.data))
    return sorted(out, key=lambda m: (m[0], m[1]))


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory):
    """A 0.3 s lockstep run of the graph."""
    out = tmp_path_factory.mktemp("small") / "run"
    done = script("run_experiment.sh", "--scenario", "exact", "--law", "slotine_li",
                  "--duration", 0.3, "--out", out)
    assert done.returncode == 0, done.stderr
    return out


def with_custom_data(bag: Path, folder: Path, change) -> Path:
    """A copy of ``bag`` whose metadata.yaml custom_data is ``change(custom_data)``."""
    copy = folder / "copy"
    shutil.copytree(bag, copy, ignore=shutil.ignore_patterns("analysis", ".run.lock"))
    meta = yaml.safe_load((copy / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    info["custom_data"] = change(dict(info["custom_data"]))
    (copy / "metadata.yaml").write_text(yaml.safe_dump(meta))
    return copy


def test_a_live_switch_and_gain_change_repeat_bit_for_bit(tmp_path):
    domain = private_domain()
    out, again = tmp_path / "live", tmp_path / "again"
    run = subprocess.Popen(["bash", str(ROOT / "scripts" / "run_experiment.sh"), "--scenario",
                            "friction", "--law", "fpt_svd", "--duration", "30", "--out",
                            str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True, env=env(domain))
    try:
        log = out / "logs" / "plant.log"
        wait_until(lambda: run.poll() is not None or (log.exists() and "starting" in
                                                        log.read_text()), 60, "the start")
        for change in ("law:=slotine_li", "slotine_li.kd:=1000.0"):  # from another shell
            done = script("set_param.sh", "controller", change, domain=domain)
            assert done.returncode == 0, done.stderr
        _, stderr = run.communicate(timeout=240)
    finally:
        run.kill()
    assert run.returncode == 0, stderr
    # rclpy's /parameter_events recorded too, from many publishers, and no loss claimed
    # (a sequence check across publishers once failed such a run with "62 skipped"); a
    # machine under load may still make the verdict name a recorder that did not run
    assert "experiment: failed" not in stderr and "lacks" not in stderr, stderr
    assert len(messages(out, ["/parameter_events"])) >= 2
    changes = recorded_changes(out)
    assert [list(c) for _, c in changes] == [["law"], ["slotine_li.kd"]]
    assert 0 < changes[0][0] < changes[1][0] < 30e9
    controller_log = (out / "logs" / "controller.log").read_text()
    assert controller_log.count("takes effect at the state of t=") == 2
    repeat = script("run_experiment.sh", "--from-bag", out, "--out", again)
    assert repeat.returncode == 0, repeat.stderr
    assert "2 live change(s) made again at their recorded steps" in repeat.stderr
    assert "equal " + str(out) + "'s, bit for bit" in repeat.stderr
    assert "experiment: failed" not in repeat.stderr and "Traceback" not in repeat.stderr
    assert "the repeat differs" not in repeat.stderr
    compared = ("/joint_states", "/joint_commands")
    first, second = messages(out, compared), messages(again, compared)
    assert len(first) >= 60000 and first == second  # by mcap's reader, byte for byte
    assert recorded_changes(again) == changes  # the repeat records them too
    # a repeat that does not make the changes is never a silent ok
    plain = tmp_path / "plain"
    done = script("run_experiment.sh", "--scenario", "friction", "--law", "fpt_svd",
                  "--duration", "30", "--out", plain)
    assert done.returncode == 0, done.stderr
    found = compare_repeat(out, plain, Repeat("friction", "fpt_svd", "lockstep", 30.0, {},
                                              changes, []), "lockstep", True)
    assert found[0][0] == "degraded" and "messages differ, the first on" in found[0][1]


def test_a_second_run_into_a_claimed_out_is_refused_and_touches_nothing(tmp_path):
    out = tmp_path / "run"
    claim = prepare_out(out)  # a run writing there
    (out / "logs").mkdir()
    (out / "logs" / "controller.log").write_text("the first run's\n")
    before = tree(out)
    try:
        done = script("run_experiment.sh", "--scenario", "exact", "--law", "fpt_svd",
                      "--duration", 0.3, "--out", out)
    finally:
        claim.release()
    assert done.returncode == 2, done.stderr
    assert f"--out {out} is in use by another run (pid {os.getpid()})" in done.stderr
    assert "Traceback" not in done.stderr and tree(out) == before


def test_a_link_as_out_or_where_a_log_goes_is_refused(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    (tmp_path / "linked").symlink_to(tmp_path / "elsewhere", target_is_directory=True)
    done = script("run_experiment.sh", "--scenario", "exact", "--law", "fpt_svd",
                  "--duration", 0.3, "--out", tmp_path / "linked")
    assert done.returncode == 2 and "is a symbolic link" in done.stderr, done.stderr
    out = tmp_path / "run"
    (out / "logs").mkdir(parents=True)
    (out / "logs" / "provenance.json").symlink_to(victim)
    done = script("run_experiment.sh", "--scenario", "exact", "--law", "fpt_svd",
                  "--duration", 0.3, "--out", out)
    assert done.returncode == 2, done.stderr
    assert "provenance.json is a symbolic link; refusing" in done.stderr
    assert "Traceback" not in done.stderr and victim.read_text() == "precious\n"
    out = tmp_path / "status"
    (out / "logs").mkdir(parents=True)
    for node in ("plant", "controller"):  # the nodes' own status files, planted as links
        (out / "logs" / f"{node}.status.json").symlink_to(victim)
    done = script("run_experiment.sh", "--scenario", "exact", "--law", "fpt_svd",
                  "--duration", 0.3, "--out", out)
    for node in ("plant", "controller"):
        log = (out / "logs" / f"{node}.log").read_text()
        assert f"{node}.status.json is a symbolic link; refusing" in log, log
    assert "Traceback" not in done.stderr and victim.read_text() == "precious\n"


@pytest.mark.parametrize("case, change, line", [
    ("a scenario path", lambda c: c | {"scenario": "{tmp}/evil"},
     "which is not a registered scenario"),
    ("a list", lambda c: ["scenario", "exact"], "custom_data is a list, not a mapping"),
    ("parameters not JSON", lambda c: c | {"parameters.plant": "{oops"},
     "parameters.plant is not JSON"),
    ("a duration abc", lambda c: c | {"duration": "abc"}, "'abc' is not a number of seconds"),
    ("a law not here", lambda c: c | {"law": "../../bin/sh"}, "is not registered here"),
])
def test_from_bag_refuses_a_hostile_custom_data_in_one_line(small_bag, tmp_path, case, change,
                                                            line):
    (tmp_path / "evil.yaml").write_text("plant:\n  ros__parameters:\n    fifo_priority: 99\n")
    bag = with_custom_data(small_bag, tmp_path, lambda c: _fill(change(c), tmp_path))
    before = tree(tmp_path)
    done = script("run_experiment.sh", "--from-bag", bag, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert line in done.stderr and "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert tree(tmp_path) == before  # nothing written anywhere, not even beside the bag
    assert not (tmp_path / "evil-slotine_li").exists() and not (tmp_path / "runs").exists()


def _fill(custom, tmp_path):
    if isinstance(custom, dict):
        return {k: v.replace("{tmp}", str(tmp_path)) for k, v in custom.items()}
    return custom


def test_from_bag_never_raises_scheduling_and_analysis_takes_a_bad_custom_data(small_bag,
                                                                               tmp_path):
    import json

    def prioritised(custom):
        plant = json.loads(custom["parameters.plant"]) | {"fifo_priority": 99}
        return custom | {"parameters.plant": json.dumps(plant)}

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    bag = with_custom_data(small_bag, tmp_path / "a", prioritised)
    out = tmp_path / "again"
    done = script("run_experiment.sh", "--from-bag", bag, "--out", out)
    assert done.returncode == 0, done.stderr
    assert "the bag's plant fifo_priority = 99 is not applied" in done.stderr
    given = json.loads(json.loads((out / "logs" / "provenance.json").read_text())
                       ["parameters.plant"])
    assert given["fifo_priority"] == 0
    listed = with_custom_data(small_bag, tmp_path / "b", lambda c: ["scenario", "exact"])
    analysed = script("analyze.sh", listed, "--out", tmp_path / "analysis", "--no-figures")
    assert analysed.returncode == 0, analysed.stderr
    assert "custom_data is a list, not a mapping of strings" in analysed.stderr
    assert "Traceback" not in analysed.stderr


def test_terminal_escapes_in_a_bag_are_printed_escaped(small_bag, tmp_path):
    hostile = "\x1b]0;owned\x07\x1b[2Jexact"
    bag = with_custom_data(small_bag, tmp_path, lambda c: c | {"scenario": hostile})
    for done in (script("analyze.sh", bag, "--out", tmp_path / "analysis", "--no-figures"),
                 script("bag.sh", "info", bag),
                 script("run_experiment.sh", "--from-bag", bag, "--out", tmp_path / "x")):
        assert "\x1b" not in done.stdout + done.stderr
    assert "\\x1b]0;owned\\x07" in done.stderr and done.returncode == 2


def test_reindex_and_export_never_write_through_a_link(small_bag, tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    before = digest(victim)
    bag = tmp_path / "bag"
    shutil.copytree(small_bag, bag, ignore=shutil.ignore_patterns("analysis"))
    (bag / "metadata.yaml").unlink()
    (bag / "metadata.yaml").symlink_to(victim)
    done = script("bag.sh", "reindex", bag)
    assert done.returncode == 2, done.stderr
    assert f"{bag / 'metadata.yaml'} is a symbolic link; refusing" in done.stderr
    tables = tmp_path / "tables"
    tables.mkdir()
    (tables / "joint_states.csv").symlink_to(victim)
    done = script("bag.sh", "export", small_bag, "--csv", tables)
    assert done.returncode == 2 and "joint_states.csv is a symbolic link" in done.stderr
    analysis = tmp_path / "analysis"
    analysis.mkdir()
    (analysis / "report.md").symlink_to(victim)
    done = script("analyze.sh", small_bag, "--out", analysis, "--no-figures")
    assert done.returncode == 2 and "report.md is a symbolic link" in done.stderr
    assert "Traceback" not in done.stderr and digest(victim) == before


def test_export_writes_one_table_per_topic_whatever_the_names(tmp_path):
    from pkg_common.messages import joint_state
    from pkg_mcap.bag_writer import BagWriter
    from rclpy.serialization import serialize_message

    topics = ["/a/b", "/a_b", "/nul\x00here", "/" + "long" * 80]
    writer = BagWriter(tmp_path / "bag")
    for k, topic in enumerate(topics):
        writer.add_topic(topic, "sensor_msgs/msg/JointState")
        writer.write(topic, serialize_message(joint_state(
            1000, ("pendulum_1", "pendulum_2", "cart"), (float(k),) * 3, (0.0,) * 3,
            (0.0,) * 3)), 1000)
    writer.close()
    done = subprocess.run([sys.executable, "-m", "pkg_mcap.bag_tools", "export",
                           str(tmp_path / "bag"), "--csv", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    files = sorted((tmp_path / "out").glob("*.csv"))
    assert len(files) == 4, done.stderr
    assert "/a/b and /a_b map to the same file name: written as a_b__" in done.stderr
    assert "/nul\\x00here: written as nul_here" in done.stderr
    assert "Traceback" not in done.stderr
    firsts = sorted(f.read_text().splitlines()[1].split(",")[1] for f in files)
    assert firsts == ["0.0", "1.0", "2.0", "3.0"]  # each topic's own values, none lost


def test_a_realtime_repeat_of_live_changes_says_it_is_not_exact(tmp_path):
    """A bag with a recorded live change (made here by the schedule, as a repeat makes it),
    repeated in realtime: --from-bag says in one line that the change is not made at exactly
    its step, and the verdict names it (unless the run failed on a machine that did not keep
    real time, which the verdict then says)."""
    import json

    out = tmp_path / "scheduled"
    done = script("run_experiment.sh", "--scenario", "friction", "--law", "fpt_svd",
                  "--duration", 0.5, "--out", out, "--param",
                  "controller:repeat_changes:='[[200000000,{\"law\":\"slotine_li\"}]]'")
    assert done.returncode == 0, done.stderr
    assert recorded_changes(out) == [(200_000_000, {"law": "slotine_li"})]
    bag = with_custom_data(out, tmp_path, lambda c: c | {"sync": "realtime"})
    provenance = json.loads((out / "logs" / "provenance.json").read_text())
    assert "repeat_changes" in provenance["parameters.controller"]  # recorded, not repeated:
    again = script("run_experiment.sh", "--from-bag", bag, "--out", tmp_path / "again")
    assert "1 live change(s) made again at their recorded steps: t=0.200 s law = " \
           "'slotine_li'; in realtime each at the first state at or after its stamp, so not " \
           "repeated exactly" in again.stderr, again.stderr
    verdict = [line for line in again.stderr.splitlines()
               if line.startswith(("experiment: ok", "experiment: degraded",
                                   "experiment: failed"))]
    assert len(verdict) == 1 and not verdict[0].startswith("experiment: ok"), again.stderr
    if again.returncode == 0:
        assert "live change(s) were not made at exactly their recorded steps" in verdict[0]
    else:
        assert "did not keep real time" in again.stderr, again.stderr
    assert "Traceback" not in again.stderr


def test_from_bag_of_nothing_says_no_such_bag(tmp_path):
    done = script("run_experiment.sh", "--from-bag", tmp_path / "nope")
    assert done.returncode == 2 and "no such bag" in done.stderr
    assert "does not say how it was made" not in done.stderr


def test_a_bag_shorter_than_its_run_is_said_so(small_bag, tmp_path):
    """A run killed half-way leaves a complete-looking bag of part of the run (the recorder
    closes it on the SIGTERM it gets from its dying parent); the analysis says how much."""
    bag = with_custom_data(small_bag, tmp_path, lambda c: c | {"duration": "20.0"})
    done = script("analyze.sh", bag, "--out", tmp_path / "analysis", "--no-figures")
    assert done.returncode == 0, done.stderr
    assert "holds t <= 0.299 s of its run's 20 s: the run ended early" in done.stderr
    whole = script("analyze.sh", small_bag, "--out", tmp_path / "whole", "--no-figures")
    assert "ended early" not in whole.stderr
