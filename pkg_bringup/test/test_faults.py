"""Faults and strangers, end to end: each case ends in one clear verdict, never a quiet wrong
answer. Every case asserts the exit code, the line that names the cause, no traceback, no
process left and, where it matters, what the bag holds. Realtime runs are short, and their
assertions hold on a loaded machine (an outage on purpose is 2-40 times the timeout)."""

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from pkg_bringup.processes import SAMPLE_PERIOD_S
from pkg_common.domains import DomainLock, participants, private_domain
from pkg_mcap.reader import read_bag
from rostest_util import set_aside_while_behind, start_module, verdict, wait_until

ROOT = Path(__file__).resolve().parents[2]
STRANGER = Path(__file__).with_name("stranger.py")


def start_run(out: Path, domain: int, *args) -> subprocess.Popen:
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    return subprocess.Popen(
        ["bash", str(ROOT / "scripts" / "run_experiment.sh"), "--out", str(out),
         *map(str, args)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def wait_started(out: Path, proc: subprocess.Popen, timeout: float = 60,
                 line: str = "starting") -> None:
    log = out / "logs" / "plant.log"
    wait_until(lambda: proc.poll() is not None or (
        log.exists() and line in log.read_text()), timeout, "the plant to start")
    assert proc.poll() is None, proc.communicate()


def finish(proc: subprocess.Popen, timeout: float = 90) -> tuple[int, str]:
    _, err = proc.communicate(timeout=timeout)
    return proc.returncode, err


def no_process_left(out: Path) -> bool:
    mine = str(out)
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if mine in cmdline.read_bytes().decode(errors="replace"):
                return False
        except OSError:
            continue
    return True


def node_pid(out: Path, module: str) -> int:
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            text = cmdline.read_bytes().decode(errors="replace")
        except OSError:
            continue
        if module in text and str(out) in text:
            return int(cmdline.parent.name)
    raise AssertionError(f"no {module} of {out} running")


def pid_in_domain(domain: int, module: str) -> int:
    """The process running ``module`` in ``domain`` (its environment says which): nodes
    whose command line does not name the run's folder (the disturbance, the live view)."""
    for environ in Path("/proc").glob("[0-9]*/environ"):
        try:
            text = environ.read_bytes()
            cmdline = (environ.parent / "cmdline").read_bytes().decode(errors="replace")
        except OSError:
            continue
        if module in cmdline and f"ROS_DOMAIN_ID={domain}\0".encode() in text:
            return int(environ.parent.name)
    raise AssertionError(f"no {module} running in ROS_DOMAIN_ID={domain}")


def run_with_a_node_stopped(out: Path, module: str, stop_s: float, *args,
                            into_s: float = 0.0) -> tuple[int, str]:
    """A run of ``args`` into ``out`` whose ``module`` node is SIGSTOPped for ``stop_s``,
    ``into_s`` after the plant starts; (exit code, stderr)."""
    domain = private_domain()
    proc = start_run(out, domain, *args)
    wait_started(out, proc)
    if into_s:
        threading.Event().wait(into_s)  # into the loop: "starting" is logged before it
    pid = pid_in_domain(domain, module)
    os.kill(pid, signal.SIGSTOP)
    try:
        threading.Event().wait(stop_s)  # the stall under test, not a synchronisation
    finally:
        os.kill(pid, signal.SIGCONT)
    return finish(proc, timeout=180)


def plant_late_pct(out: Path) -> float | None:
    try:
        return json.loads((out / "logs" / "plant.status.json").read_text())["realtime"][
            "late_pct"]
    except (OSError, ValueError, KeyError, TypeError):
        return None  # no realtime figures: nothing to say about the machine


def kept_real_time(attempt, check, tmp_path: Path) -> None:
    """``check(*attempt(out))``, an attempt spoiled by a machine that did not keep real time
    set aside (``rostest_util.set_aside_while_behind``); attempt n runs into ``run<n>``."""
    set_aside_while_behind(lambda n: check(*attempt(tmp_path / f"run{n}")),
                           lambda n: plant_late_pct(tmp_path / f"run{n}"))


def test_a_realtime_run_with_a_disturbance_starts_and_finishes(tmp_path):
    def attempt(out):
        return out, *finish(start_run(out, private_domain(), "--scenario", "disturbance",
                                      "--law", "slotine_li", "--sync", "realtime",
                                      "--duration", 2))

    def check(out, code, err):
        assert code == 0, err
        assert "Traceback" not in err and "inf" + "x" not in err
        assert verdict(err).split()[1].rstrip(":") in ("ok", "degraded")
        assert "answered in their period" in err and "## Run verdict" in \
            (out / "analysis" / "report.md").read_text()
        bag = read_bag(out)
        # every state once (state 0 is re-sent until the command path has matched)
        assert len(set(bag["/joint_states"].stamp)) == 2000 and len(bag["/disturbance"]) > 1900
        assert no_process_left(out)

    kept_real_time(attempt, check, tmp_path)


def stop_the_controller(seconds: float):
    """An attempt: a realtime run whose controller is SIGSTOPped for ``seconds``."""
    def attempt(out: Path) -> tuple[Path, int, str]:
        proc = start_run(out, private_domain(), "--scenario", "friction", "--law", "fpt_svd",
                         "--sync", "realtime", "--duration", 4)
        wait_started(out, proc, line="realtime loop running")  # silence counts from here
        pid = node_pid(out, "pkg_controllers.controller_node")
        os.kill(pid, signal.SIGSTOP)
        try:
            proc.wait(timeout=seconds)
        except subprocess.TimeoutExpired:
            pass
        finally:
            os.kill(pid, signal.SIGCONT)
        return out, *finish(proc)
    return attempt


def test_a_controller_stopped_for_2_s_fails_the_realtime_run_with_the_outage_named(tmp_path):
    def check(out, code, err):
        assert code == 1, err
        line = verdict(err)
        assert "longer than outage_limit=0.5 s" in line, line
        if line.startswith("experiment: failed: the plant was held"):
            # Fast DDS held the plant's writer on the stopped controller's shared memory
            # (docs/faults.md): the verdict names the controller's stop as the cause
            assert "in the middleware at step" in line and "while the controller was " \
                "stopped" in line and "stopped by a signal: the controller for" in line, line
        else:
            assert line.startswith("experiment: failed: /joint_commands silent for"), line
            assert "outage: /joint_commands silent for more than command_timeout=0.05 s" in \
                (out / "logs" / "plant.log").read_text()
        assert "Traceback" not in err and no_process_left(out)

    kept_real_time(stop_the_controller(2.0), check, tmp_path)


def test_a_controller_stopped_for_0_1_s_passes_with_the_outage_logged(tmp_path):
    def check(out, code, err):
        assert code == 0, err
        line = verdict(err)
        assert line.startswith("experiment: degraded:") and \
            "outage(s) of /joint_commands" in line
        log = (out / "logs" / "plant.log").read_text()
        assert "outage: /joint_commands silent" in log and "outage over: /joint_commands" in log
        # Resumed, the controller answers the newest state, not each of the ~100 queued in
        # turn (each answer to an old state is too old to use and would prolong the outage).
        status = json.loads((out / "logs" / "controller.status.json").read_text())
        assert status["passed_over"] >= 50, status
        # The held drive's x (observe_applied) is built ahead of time too: a kernel that is
        # not imported numba mid-run, and the 0.65 s it took failed the run.
        for node in ("plant", "controller"):
            text = (out / "logs" / f"{node}.log").read_text()
            assert f"{node}: the numeric core ran ahead of time" in text, text[-1500:]
        assert "Traceback" not in err and no_process_left(out)

    kept_real_time(stop_the_controller(0.1), check, tmp_path)


# The stranger tests are about strangers, not outages: on a loaded machine the controller can
# lag past the default outage_limit of 0.5 s (CI, 2026-12-17: both runs failed at 1.1 s of
# "/joint_commands ... arrived too old", before the stranger was even found), so they give it 3 s.
# Nor about what a held drive does to the pendulum: a lag, or a stranger whose numbers caught up
# with the controller's (the plant then refuses every command until it leaves), holds the drive,
# and in CI (2026-12-17) that took pendulum_1 1 rad off its path, so that the controller's
# max_error ended the run before the recorder named the second publisher. With max_error aside,
# the next CI run found the stranger's 777 N·m applied for 124 steps: pkg_common.sources now
# treats such an input as compromised.
OUTAGES_ASIDE = ("--param", "plant:outage_limit:=3.0", "--param", "controller:max_error:=0.0")


def with_a_stranger(topic: str):
    """An attempt: a realtime run with stranger.py publishing on ``topic`` for 2 s;
    (out, the stranger's CompletedProcess, exit code, stderr)."""
    def attempt(out: Path):
        domain = private_domain()
        proc = start_run(out, domain, "--scenario", "friction", "--law", "fpt_svd", "--sync",
                         "realtime", "--duration", 4, *OUTAGES_ASIDE)
        wait_started(out, proc)
        stranger = subprocess.run([sys.executable, str(STRANGER), topic, "2"],
                                  capture_output=True, text=True, timeout=30,
                                  env={**os.environ, "ROS_DOMAIN_ID": str(domain)})
        return out, stranger, *finish(proc)
    return attempt


def test_a_strangers_commands_never_drive_the_plant(tmp_path):
    """A second publisher answers every state with 777 N·m: refused and named by the plant;
    the recorder, which heard both, fails the run (the bag mixes them)."""
    def check(out, stranger, code, err):
        assert "stranger sent" in stranger.stdout, stranger.stderr
        sent = int(stranger.stdout.split()[-1])
        assert code == 1 and sent > 500, (sent, err)
        assert "a second publisher on /joint_commands: node '/stranger'" in \
            (out / "logs" / "plant.log").read_text()
        assert "/joint_commands has 2 publishers" in verdict(err)
        bag = read_bag(out)
        applied = bag["/joint_states"].field("effort")
        commands = bag["/joint_commands"].field("effort")
        assert np.isclose(commands, 777.0).all(axis=1).sum() > 0  # the bag heard the stranger
        assert not np.isclose(applied, 777.0).any()  # and the plant never applied it
        assert "Traceback" not in err and no_process_left(out)

    kept_real_time(with_a_stranger("/joint_commands"), check, tmp_path)


def test_a_strangers_states_are_not_answered(tmp_path):
    def check(out, _stranger, code, err):
        assert code == 1, err  # the recorder heard both publishers
        log = (out / "logs" / "controller.log").read_text()
        assert "a second publisher on /joint_states: node '/stranger'" in log
        assert "from strangers 0" not in log and "from strangers" in log
        # an invented state (stamped 0) answered mid-run would have restarted the law
        assert "went back in time" not in log
        bag = read_bag(out)
        invented = np.isclose(bag["/joint_states"].field("position"), 3.0).all(axis=1)
        assert invented.sum() > 500, "the bag should hold the stranger's invented states"
        assert "Traceback" not in err and no_process_left(out)

    kept_real_time(with_a_stranger("/joint_states"), check, tmp_path)


def test_a_second_graph_or_another_participant_in_the_domain_is_refused(tmp_path, ros_domain):
    busy = DomainLock(ros_domain)  # another run holds the domain
    try:
        code, err = finish(start_run(tmp_path / "a", ros_domain, "--scenario", "exact", "--law",
                                     "slotine_li", "--duration", 1), timeout=60)
    finally:
        busy.release()
    assert code == 2 and f"ROS_DOMAIN_ID={ros_domain} is in use by another run" in err
    assert not (tmp_path / "a").exists()
    controller = start_module("pkg_controllers.controller_node")
    try:
        wait_until(lambda: controller.pid in participants(ros_domain), 20, "its sockets")
        code, err = finish(start_run(tmp_path / "b", ros_domain, "--scenario", "exact",
                                     "--law", "slotine_li", "--duration", 1), timeout=60)
    finally:
        controller.send_signal(signal.SIGINT)
        controller.wait(timeout=20)
    assert code == 2 and "already has ROS participants that are not part of this run" in err
    assert "controller_node" in err and "Traceback" not in err
    assert not (tmp_path / "b").exists()


def test_a_killed_node_is_named_by_its_signal(tmp_path):
    out = tmp_path / "run"
    proc = start_run(out, private_domain(), "--scenario", "exact", "--law", "slotine_li",
                     "--duration", 20)
    wait_started(out, proc)
    os.kill(node_pid(out, "pkg_controllers.controller_node"), signal.SIGKILL)
    code, err = finish(proc)
    assert code == 1 and "controller: was killed by SIGKILL before the plant finished" in err
    assert "a recorder among them" not in err and no_process_left(out)


def test_a_full_disk_stops_the_recorder_in_one_line_and_keeps_what_was_written(tmp_path):
    """A 3 MB tmpfs (root may mount one here): a 20 s run needs about 7 MB."""
    small = tmp_path / "small"
    small.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3M", "tmpfs", str(small)], check=True,
                   capture_output=True)
    try:
        out = small / "run"
        code, err = finish(start_run(out, private_domain(), "--scenario", "friction", "--law",
                                     "slotine_li", "--duration", 20))
        assert code == 1, err
        assert f"failed: recorder: no space left on {small} after" in verdict(err)
        assert "Traceback" not in err and "FATAL" not in err
        assert "Traceback" not in (out / "logs" / "recorder.log").read_text()
        bag = read_bag(out)  # what reached the disk stays readable
        assert bag.truncated and len(bag["/joint_states"]) > 1000
        assert no_process_left(out)
    finally:
        subprocess.run(["umount", str(small)], check=True)


def test_a_recorder_stopped_in_realtime_does_not_hold_the_loop_and_is_named(tmp_path):
    """Observers take the graph's messages by UDP in realtime (pkg_common.discovery): a
    recorder SIGSTOPped for 3 s held the controller's commands for 2.0 s (an outage) and made
    the plant late in 28 % of its periods when it read from shared memory. Now the loop runs
    on, the bag loses nothing (the writers' histories hold 10 s), and the verdict names the
    recorder."""
    def attempt(out):
        return out, *run_with_a_node_stopped(out, "pkg_mcap.recorder_node", 3.0, "--scenario",
                                             "friction", "--law", "fpt_svd", "--sync",
                                             "realtime", "--duration", 8)

    def check(out, code, err):
        assert code == 0, err
        line = verdict(err)
        # The recorder's own clock times a stop from its last drain (>= 3 s). Stopped before
        # its first drain, it is named from /proc, looked at every SAMPLE_PERIOD_S: the first
        # look that sees it stopped can come a period late (two, on a busy machine).
        stopped = float(line.split("the recorder did not run for ")[1].split(" s")[0])
        assert 3.0 - 2 * SAMPLE_PERIOD_S <= stopped < 4.0, line
        gap = float(err.split("/joint_commands: ")[1].split("longest gap between messages ")[1]
                    .split(" ms")[0])
        assert gap < 1000, err  # 2,001 ms when the recorder's reader held the writers
        states = read_bag(out)["/joint_states"].once()  # state 0 re-sent until answered
        assert len(states) == 8000 and "Traceback" not in err

    kept_real_time(attempt, check, tmp_path)


def test_a_plant_stopped_in_realtime_names_itself_not_its_inputs(tmp_path):
    """SIGSTOP of the plant for 2 s in realtime once failed as `/joint_commands silent for
    2.001 s`: the plant, on resuming, now sees its own gap first and names itself."""
    out = tmp_path / "run"
    code, err = run_with_a_node_stopped(out, "pkg_plant.plant_node", 2.0, "--scenario",
                                        "friction", "--law", "fpt_svd", "--sync", "realtime",
                                        "--duration", 8, into_s=1.0)
    assert code == 1, err
    line = verdict(err)
    assert line.startswith("experiment: failed: the plant itself did not run for 2."), line
    assert "/joint_commands silent" not in line and "Traceback" not in err
    assert no_process_left(out)


@pytest.mark.parametrize("module, named", [
    ("pkg_plant.plant_node", "the plant itself did not run for 2."),
    ("pkg_controllers.controller_node", "s for /joint_commands at step"),
])
def test_a_node_stopped_in_lockstep_is_named(tmp_path, module, named):
    """Lockstep waits for a stopped node, so the run ends well; its verdict names the node
    that stopped: the plant its own stall, or the input it waited for and its publisher."""
    out = tmp_path / "run"
    code, err = run_with_a_node_stopped(out, module, 2.0, "--scenario", "friction", "--law",
                                        "fpt_svd", "--duration", 20, into_s=1.0)
    assert code == 0, err
    line = verdict(err)
    assert line.startswith("experiment: degraded: ") and named in line, line
    if "controller" in module:
        assert "(from '/controller'" in line, line
    states = read_bag(out)["/joint_states"].once()  # a waiting plant re-sends its state
    assert len(states) == 20000 and "Traceback" not in err


def run_with_a_node_killed(out: Path, module: str, *args, into_s: float = 1.0):
    domain = private_domain()
    proc = start_run(out, domain, *args)
    wait_started(out, proc)
    threading.Event().wait(into_s)  # into the run: the moment under test
    os.kill(pid_in_domain(domain, module), signal.SIGKILL)
    return finish(proc, timeout=180)


MODULES = {"plant": "pkg_plant.plant_node", "controller": "pkg_controllers.controller_node",
           "disturbance": "pkg_disturbance.disturbance_node",
           "recorder": "pkg_mcap.recorder_node", "live_view": "pkg_viz.live_view_node"}
# what the verdict line must hold when that node is stopped for 2 s (any of the texts)
NAMED_WHEN_STOPPED = {
    ("plant", "lockstep"): ("experiment: degraded: the plant itself did not run for 2.",),
    ("plant", "realtime"): ("experiment: failed: the plant itself did not run for 2.",),
    ("controller", "lockstep"): ("s for /joint_commands at step",),
    ("controller", "realtime"): ("[publisher: '/controller'",),
    ("disturbance", "lockstep"): ("the disturbance did not run for 2.",),
    ("disturbance", "realtime"): ("the disturbance did not run for 2.", "[publisher: "
                                  "'/disturbance'"),
    ("recorder", "lockstep"): ("the recorder did not run for 2.",),
    ("recorder", "realtime"): ("the recorder did not run for 2.",),
    ("live_view", "lockstep"): ("the live view did not run for 2.",),
    ("live_view", "realtime"): ("the live view did not run for 2.",)}


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


CASES = [(node, action) for node in MODULES for action in ("stopped", "killed")]


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
@pytest.mark.parametrize("node, action", CASES)
def test_the_verdict_names_the_node_that_stopped_or_died(tmp_path, node, action, mode):
    """Each node of a watched graph, SIGSTOPped for 2 s or SIGKILLed, in either mode: the
    verdict's line names that node (20 cases)."""
    args = ["--scenario", "friction_disturbance", "--law", "fpt_svd", "--sync", mode,
            "--duration", 20 if mode == "lockstep" else 6]
    if node == "live_view":
        args += ["--view", _free_port()]

    def attempt(out):
        if action == "stopped":
            return out, *run_with_a_node_stopped(out, MODULES[node], 2.0, *args, into_s=1.0)
        return out, *run_with_a_node_killed(out, MODULES[node], *args)

    def check(out, code, err):
        line = verdict(err)
        if action == "killed":
            expected = ("the live view was killed by SIGKILL",) if node == "live_view" else \
                (f"experiment: failed: {node}: was killed by SIGKILL",)
        else:
            expected = NAMED_WHEN_STOPPED[node, mode]
        assert any(text in line for text in expected), line
        assert "Traceback" not in err and no_process_left(out)

    if mode == "realtime":
        kept_real_time(attempt, check, tmp_path)
    else:
        check(*attempt(tmp_path / "run"))
