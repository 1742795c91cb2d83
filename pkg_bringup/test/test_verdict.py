"""The run's verdict from hand-written status files: a realtime run whose plant did not keep
its own period is said to say more about the machine than the law."""

import json

from pkg_bringup.verdict import LATE_DEGRADED_PCT, MACHINE_BEHIND_PCT, judge


def logs_with(tmp_path, late_pct: float, failure: str | None = None):
    plant = {"realtime": {"late": round(late_pct * 20), "late_pct": late_pct,
                          "answered_pct": 95.0, "stale": 3, "period_median_ms": 1.0,
                          "period_p99_ms": 1.2},
             "inputs": {"/joint_commands": {"outages": 0, "longest_gap_s": 0.004}},
             "counts": {"refused": 0}}
    if failure:
        plant["failure"] = failure
    (tmp_path / "plant.status.json").write_text(json.dumps(plant))
    return tmp_path


def test_a_run_on_time_is_ok_and_a_late_one_degraded(tmp_path):
    assert judge(0, "", logs_with(tmp_path, 0.3)).line() == "ok"
    late = judge(0, "", logs_with(tmp_path, 5.0))
    assert late.kind == "degraded" and late.reasons == [
        f"5.00 % of periods late (over {LATE_DEGRADED_PCT} %)"]


def test_a_failed_run_whose_plant_fell_behind_blames_the_machine_too(tmp_path):
    failed = judge(1, "plant", logs_with(tmp_path, 93.27, "state left its bounds"))
    assert failed.kind == "failed" and failed.reasons[0] == "state left its bounds"
    assert "late in 93.27 % of its periods" in failed.reasons[1]
    assert "did not keep real time" in failed.reasons[1]
    on_time = judge(1, "plant", logs_with(tmp_path, MACHINE_BEHIND_PCT, "state left"))
    assert on_time.reasons == ["state left"]


def test_a_finished_run_whose_plant_fell_behind_is_degraded_by_the_machine(tmp_path):
    behind = judge(0, "", logs_with(tmp_path, 40.0))
    assert behind.kind == "degraded" and len(behind.reasons) == 1
    assert "did not keep real time" in behind.reasons[0]


def test_a_recorder_that_did_not_run_is_named(tmp_path):
    """The recorder logs each time it did not run for long (stopped, starved); a run that
    finished with every message is then degraded, naming the recorder."""
    logs = logs_with(tmp_path, 0.3)
    (logs / "recorder.log").write_text(
        "[WARN] [1.0] [recorder]: recorder: did not run for 3.004 s (stopped, or starved of "
        "CPU); messages ...\n[WARN] [2.0] [recorder]: recorder: did not run for 0.512 s "
        "(stopped, or starved of CPU); messages ...\n")
    named = judge(0, "", logs)
    assert named.kind == "degraded"
    assert named.reasons == ["the recorder did not run for 3.00 s (2 time(s)), nothing lost"]


def test_an_observer_in_realtime_reads_by_udp_alone(tmp_path, monkeypatch):
    from pkg_common import discovery

    monkeypatch.setattr(discovery, "PROFILE_DIR", tmp_path / "profiles")
    for extra in ({}, {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}):
        own, observer = dict(extra), {**extra, discovery.TRANSPORT_VARIABLE: "udp"}
        discovery.configure_environment(own)
        discovery.configure_environment(observer)
        text = open(observer[discovery.PROFILES_VARIABLE]).read()
        assert "<type>SHM</type>" not in text and "<type>UDPv4</type>" in text
        assert "<useBuiltinTransports>false</useBuiltinTransports>" in text
        again = dict(observer)  # a child of the observer keeps its choice
        discovery.configure_environment(again)
        assert again[discovery.PROFILES_VARIABLE] == observer[discovery.PROFILES_VARIABLE]
    assert oct((tmp_path / "profiles").stat().st_mode & 0o777) == "0o700"


def test_an_interrupted_run_says_so_and_points_to_no_missing_log(tmp_path):
    interrupted = judge(130, "interrupted", logs_with(tmp_path, 0.3))
    assert interrupted.kind == "failed"
    assert interrupted.reasons == ["interrupted (Ctrl-C, SIGTERM or SIGHUP)"]
    assert "interrupted.log" not in interrupted.line()


def lockstep_logs(tmp_path, stall: dict, stops: dict | None = None):
    (tmp_path / "plant.status.json").write_text(json.dumps(
        {"sync": "lockstep", "counts": {"refused": 0}, "own_stalls": [stall]}))
    if stops is not None:
        (tmp_path / "stops.json").write_text(json.dumps(stops))
    return tmp_path


GAP = {"s": 2.01, "ended": 102.0, "starved_s": 0.004, "step": 2720,
       "awaiting": {"/joint_commands": "'/controller' (GID 01.0f)"}}


def test_a_plant_held_by_a_stopped_controller_names_the_controller(tmp_path):
    """A gap of the plant's lockstep loop, neither stopped nor starved, while the controller
    was seen stopped: a wait for the controller's command (Fast DDS held the plant's writer on
    the stopped reader's shared memory), not the plant's own stall."""
    held = judge(0, "", lockstep_logs(tmp_path, GAP, {"controller": [[100.0, 102.0]]}))
    assert held.kind == "degraded"
    assert held.reasons == [
        "the plant waited 2.01 s for /joint_commands (from '/controller' (GID 01.0f)) at step "
        "2720 while the controller was stopped", "stopped by a signal: the controller for 2.00 s"]


def test_a_plant_stopped_or_starved_itself_is_named_as_the_one_that_did_not_run(tmp_path):
    stopped = judge(0, "", lockstep_logs(tmp_path, GAP, {"plant": [[100.0, 102.0]]}))
    assert stopped.reasons[0] == "the plant itself did not run for 2.01 s (1 time(s))"
    starved = {**GAP, "starved_s": 1.9}  # runnable, waiting for a CPU, for most of the gap
    both = judge(0, "", lockstep_logs(tmp_path, starved, {"controller": [[100.0, 102.0]]}))
    assert both.reasons[0] == "the plant itself did not run for 2.01 s (1 time(s))"
    (tmp_path / "stops.json").unlink()  # nobody seen stopped: nothing else to blame
    alone = judge(0, "", lockstep_logs(tmp_path, GAP))
    assert alone.reasons == ["the plant itself did not run for 2.01 s (1 time(s))"]
    other_time = judge(0, "", lockstep_logs(tmp_path, GAP, {"controller": [[10.0, 12.0]]}))
    assert other_time.reasons[0] == "the plant itself did not run for 2.01 s (1 time(s))"


def test_a_failed_run_names_the_subscriber_that_stopped(tmp_path):
    """A recorder stopped for 2 s whose writer then failed at the end (messages never
    acknowledged): the failed verdict names the writer's error and the recorder."""
    logs = lockstep_logs(tmp_path, GAP, {"recorder": [[100.0, 102.0]]})
    (logs / "plant.status.json").write_text(json.dumps({"sync": "lockstep"}))
    (logs / "disturbance.log").write_text(
        "[ERROR] [3.0] [disturbance]: disturbance: messages on /disturbance not acknowledged\n")
    (logs / "recorder.log").write_text(
        "[WARN] [1.0] [recorder]: recorder: did not run for 2.004 s (stopped, or starved of "
        "CPU); messages ...\n")
    failed = judge(1, "disturbance", logs)
    assert failed.kind == "failed" and failed.reasons == [
        "disturbance: messages on /disturbance not acknowledged",
        "the recorder did not run for 2.00 s (1 time(s)), nothing lost",
        "stopped by a signal: the recorder for 2.00 s"]


def test_a_recorder_starved_of_cpu_is_named_so(tmp_path):
    """The recorder's own line carries the kernel's run-queue wait (schedstat): a gap spent
    mostly runnable is starvation, which the verdict says; the machine's doing, not a stop."""
    from pkg_common.runner import stall_line

    logs = logs_with(tmp_path, 0.3)
    (logs / "recorder.log").write_text("[WARN] [1.0] [recorder]: " + stall_line(
        "recorder", 1.104, 1.02) + "; messages ...\n")
    assert judge(0, "", logs).reasons == [
        "the recorder did not run for 1.10 s (1 time(s)), starved of CPU, nothing lost"]
    (logs / "recorder.log").write_text("[WARN] [1.0] [recorder]: " + stall_line(
        "recorder", 1.104, 0.01) + "; messages ...\n")
    assert judge(0, "", logs).reasons == [
        "the recorder did not run for 1.10 s (1 time(s)), nothing lost"]


def test_an_observer_stopped_before_it_could_time_itself_is_named_from_proc(tmp_path):
    """A recorder SIGSTOPped while it was still starting has no first drain to measure its
    gap from, so its log says nothing (CI, 2026-12-18); the orchestrator saw it stopped, and
    the verdict names it as its own line would."""
    logs = lockstep_logs(tmp_path, GAP, {"recorder": [[100.0, 103.06]]})
    (logs / "plant.status.json").write_text(json.dumps({"sync": "lockstep"}))
    (logs / "recorder.log").write_text("[INFO] [1.0] [recorder]: recorder: writing x\n")
    assert judge(0, "", logs).reasons == [
        "the recorder did not run for 3.06 s (1 time(s)), nothing lost",
        "stopped by a signal: the recorder for 3.06 s"]


REALTIME_GAP = {"s": 2.002, "ended": 102.0, "step": 10, "limit_s": 0.5}
OWN_GAP_FAILURE = ("the plant itself did not run for 2.002 s at t=0.010 s (stopped, or starved "
                   "of CPU), longer than outage_limit=0.5 s: the run's timing is lost")


def realtime_failure_logs(tmp_path, stops: dict | None):
    logs = logs_with(tmp_path, 0.0, OWN_GAP_FAILURE)
    plant = json.loads((logs / "plant.status.json").read_text())
    (logs / "plant.status.json").write_text(json.dumps({**plant, "own_stalls": [REALTIME_GAP]}))
    if stops is not None:
        (logs / "stops.json").write_text(json.dumps(stops))
    return logs


def test_a_realtime_plant_held_by_a_stopped_controller_fails_naming_the_controller(tmp_path):
    """CI, 2026-12-21: a controller SIGSTOPped 10 ms into a realtime run held the plant's
    loop 2.0 s inside Fast DDS (its writer on the stopped reader's shared memory). The plant
    can only say that it did not run; the orchestrator saw the controller stopped over the
    gap, so the verdict says the controller's stop held the plant."""
    held = judge(1, "plant", realtime_failure_logs(tmp_path, {"controller": [[99.9, 101.98]]}))
    assert held.kind == "failed"
    assert held.reasons == [
        "the plant was held 2.00 s in the middleware at step 10 while the controller was "
        "stopped, longer than outage_limit=0.5 s: the run's timing is lost",
        "stopped by a signal: the controller for 2.08 s"]


def test_a_realtime_plant_that_did_not_run_itself_keeps_its_own_words(tmp_path):
    for stops in (None, {"plant": [[99.9, 101.98]]}, {"controller": [[90.0, 91.0]]}):
        own = judge(1, "plant", realtime_failure_logs(tmp_path, stops))
        assert own.kind == "failed" and own.reasons[0] == OWN_GAP_FAILURE, (stops, own.reasons)
        (tmp_path / "stops.json").unlink(missing_ok=True)
