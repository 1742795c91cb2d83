"""Realtime watchdogs without ROS: outages of an input, stale_action, the realtime stamp rule,
and a drive held at effort_limit. Times are passed in, so every case is exact."""

from pkg_plant.params import PlantConfig
from pkg_plant.protocol import PlantRun
from pkg_plant.run_settings import RunSettings
from pkg_plant.stepper import ZERO3, PlantState, PlantStepper
from pkg_plant.watchdog import InputWatch

MS = 1_000_000  # ns
HOLD = (5.0, -5.0, 1.0)


def realtime_run(**settings) -> PlantRun:
    return PlantRun(PlantStepper(PlantConfig()),
                    RunSettings(sync="realtime", **settings).validate(),
                    PlantState.make((0.6, -0.4, 0.0)))


def test_an_outage_starts_after_the_timeout_ends_with_its_length_and_is_fatal_past_the_limit():
    watch = InputWatch("/joint_commands", timeout_s=0.05, limit_s=0.5)
    watch.start(0)
    watch.heard(10 * MS, 0)
    assert watch.check(60 * MS, 0.06) is None  # silent 50 ms: not more than the timeout
    start = watch.check(61 * MS, 0.061)
    assert start.kind == "start" and start.last_stamp_ns == 0
    assert watch.check(100 * MS, 0.1) is None  # one log line per outage
    watch.heard(130 * MS, 120 * MS)
    end = watch.check(131 * MS, 0.131)
    assert end.kind == "end" and abs(end.silence_s - 0.120) < 1e-12  # 10 ms -> 130 ms
    assert (watch.outages, watch.longest_s) == (1, end.silence_s)
    assert watch.check(620 * MS, 0.62).kind == "start"  # silent 490 ms: a second outage
    fatal = watch.check(631 * MS, 0.631)
    assert fatal.kind == "fatal" and fatal.silence_s > 0.5 and "outage_limit=0.5" in \
        fatal.describe(0.05, 0.5)


def test_commands_that_arrive_too_old_are_an_outage_that_says_the_sender_lags():
    """A controller 200 ms behind: from t = 0.2 s its answers (to the state 200 ms earlier)
    keep arriving, none is usable. The failure says how many came and how far behind, not
    merely that the input fell silent."""
    run = realtime_run()
    run.start_watches(0)
    events, sent = [], 0
    for n in range(1000):  # the plant at t_n = n ms
        if n >= 200:
            run.offer_command((n - 200) * MS, HOLD, now_ns=n * MS)
            sent += 1
        _, _, found = run.realtime_inputs(now_ns=n * MS)
        events += found
        if any(e.kind == "fatal" for e in found):
            break
        run.advance(ZERO3, ZERO3)
    start, fatal = events
    assert start.kind == "start" and start.too_old == 0  # at 51 ms nothing had come at all
    assert "arrived meanwhile" not in start.describe(0.05, 0.5)
    assert fatal.kind == "fatal" and fatal.too_old == sent and sent > 250
    assert fatal.newest_too_old_ns == (n - 200) * MS
    text = fatal.describe(0.05, 0.5)
    assert f"{sent} arrived meanwhile, each too old to use" in text and "200 ms behind" in text


def test_hold_keeps_the_last_command_in_an_outage_zero_drops_it_and_a_disturbance_is_dropped():
    for action, expected in (("hold", HOLD), ("zero", ZERO3)):
        run = realtime_run(stale_action=action, use_disturbance=True)
        run.start_watches(0)
        assert run.offer_command(0, HOLD, now_ns=0) is None
        assert run.offer_disturbance(0, (1.0, 2.0, 3.0), now_ns=0) is None
        drive, disturbance, events = run.realtime_inputs(now_ns=1 * MS)
        assert (drive, disturbance, events) == (HOLD, (1.0, 2.0, 3.0), [])
        drive, disturbance, events = run.realtime_inputs(now_ns=51 * MS)
        assert {e.kind for e in events} == {"start"} and len(events) == 2
        assert drive == expected and disturbance == ZERO3


def test_realtime_commands_only_for_recent_states_on_the_step_grid():
    run = realtime_run()
    for _ in range(100):
        run.advance(ZERO3, ZERO3)  # the plant is at t_n = 100 ms
    t_ns = run.t_ns
    assert "ahead" in run.offer_command(t_ns + MS, HOLD)
    assert "step grid" in run.offer_command(t_ns - 1, HOLD)
    stale = run.counts["stale"]
    assert run.offer_command(t_ns - 51 * MS, HOLD) is None  # older than command_timeout
    assert run.counts["stale"] == stale + 1 and run.command is None
    assert run.offer_command(t_ns - 2 * MS, HOLD) is None and run.command == (t_ns - 2 * MS, HOLD)
    assert run.offer_command(t_ns - 3 * MS, (9.0, 9.0, 9.0)) is None  # overtaken: not held
    assert run.command == (t_ns - 2 * MS, HOLD)


def test_a_drive_at_effort_limit_longer_than_saturation_limit_fails_naming_the_axle():
    run = PlantRun(PlantStepper(PlantConfig()),
                   RunSettings(effort_limit=50.0, saturation_limit=0.01).validate(),
                   PlantState.make((0.6, -0.4, 0.0)))
    outs = [run.advance((0.0, 80.0, 0.0), ZERO3) for _ in range(11)]
    assert all(not out.finished for out in outs[:10])  # 10 steps = 0.01 s: not longer
    assert outs[10].finished and "pendulum_2" in outs[10].failure
    assert "saturation_limit=0.01" in outs[10].failure
    fresh = PlantRun(PlantStepper(PlantConfig()),
                     RunSettings(effort_limit=50.0, saturation_limit=0.01).validate(),
                     PlantState.make((0.6, -0.4, 0.0)))
    for n in range(40):  # at the limit every other step only: never 11 in a row
        assert not fresh.advance((0.0, 80.0 if n % 2 else 0.0, 0.0), ZERO3).finished
