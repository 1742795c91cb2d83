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
