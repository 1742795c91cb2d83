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
