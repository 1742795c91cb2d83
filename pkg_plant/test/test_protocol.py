"""The lockstep protocol without ROS: which inputs step the plant, and the early disturbance."""

import pytest
from pkg_plant.params import PlantConfig
from pkg_plant.protocol import PlantRun
from pkg_plant.run_settings import RunSettings
from pkg_plant.stepper import PlantState, PlantStepper

DT_NS = 1_000_000
KICK = (1.0, -2.0, 3.0)


def lockstep_run() -> PlantRun:
    return PlantRun(PlantStepper(PlantConfig()), RunSettings(use_disturbance=True),
                    PlantState.make((0.6, -0.4, 0.0)))


def test_a_disturbance_one_step_early_is_kept_for_its_step():
    run, other = lockstep_run(), lockstep_run()
    assert run.offer_disturbance(0, (0.0, 0.0, 0.0)) is None
    assert run.offer_disturbance(DT_NS, KICK) is None  # t_1's, while the plant is at t_0
    assert run.missing() == ["/joint_commands"]
    assert run.offer_command(0, (0.0, 0.0, 0.0)) is None and run.ready()
    assert run.take_lockstep_inputs() == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    run.advance((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    # step 1: the early disturbance is there; only the command is awaited
    assert run.missing() == ["/joint_commands"]
    run.offer_command(DT_NS, (5.0, 5.0, 5.0))
    assert run.ready() and run.take_lockstep_inputs() == ((5.0, 5.0, 5.0), KICK)
    # the same state as a plant given both inputs for each step as they come
    other.advance((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    run.advance((5.0, 5.0, 5.0), KICK)
    other.advance((5.0, 5.0, 5.0), KICK)
    assert run.state == other.state


def test_the_command_alone_does_not_step_a_disturbed_plant():
    run = lockstep_run()
    run.offer_disturbance(DT_NS, KICK)  # the next step's, not this one's
    run.offer_command(0, (0.0, 0.0, 0.0))
    assert not run.ready() and run.missing() == ["/disturbance"]


def test_a_disturbance_further_ahead_is_refused_and_a_late_one_dropped():
    run = lockstep_run()
    reason = run.offer_disturbance(2 * DT_NS, KICK)
    assert "more than one step ahead" in reason and "t_n=0 ns" in reason
    run.offer_disturbance(0, KICK)
    run.offer_command(0, (0.0, 0.0, 0.0))
    run.advance(*run.take_lockstep_inputs())
    assert run.offer_disturbance(0, (9.0, 9.0, 9.0)) is None  # t_0's again: already used
    run.offer_command(DT_NS, (0.0, 0.0, 0.0))
    assert not run.ready() and run.missing() == ["/disturbance"]


def test_a_command_ahead_is_still_refused():
    assert "ahead" in lockstep_run().offer_command(DT_NS, (0.0, 0.0, 0.0))


@pytest.mark.parametrize("use_disturbance", [False, True])
def test_without_disturbance_the_command_steps_alone(use_disturbance):
    run = PlantRun(PlantStepper(PlantConfig()), RunSettings(use_disturbance=use_disturbance),
                   PlantState.make((0.6, -0.4, 0.0)))
    run.offer_command(0, (0.0, 0.0, 0.0))
    assert run.ready() is not use_disturbance


def test_disturbances_off_the_step_grid_are_not_kept():
    run = lockstep_run()
    for stamp in (0, DT_NS // 3, DT_NS // 2, DT_NS):
        assert run.offer_disturbance(stamp, KICK) is None
    run.offer_command(0, (0.0, 0.0, 0.0))
    run.advance(*run.take_lockstep_inputs())
    assert list(run._disturbances) == [DT_NS]
