"""plant:command_delay: the command answering state n acts from step n + k on (k = delay / dt),
the first k steps on zero. Checked against a loop built here by hand, step by step."""

import numpy as np
import pytest
from pkg_common.validation import ParameterError
from pkg_controllers.closed_loop import run_closed_loop
from pkg_controllers.law_runner import LawRunner
from pkg_controllers.laws import ControllerConfig, make_law
from pkg_plant.params import ROUGH_MODEL, PlantConfig
from pkg_plant.run_settings import RunSettings
from pkg_plant.stepper import ZERO3, PlantState, PlantStepper

DT, STEPS = 0.001, 400


def law():
    return make_law(ControllerConfig(law="fpt_svd", estimate=ROUGH_MODEL))


def by_hand(k: int) -> np.ndarray:
    """States of a plant that applies at step n the answer to state n - k (zero before)."""
    stepper, runner = PlantStepper(PlantConfig(friction_enabled=True)), LawRunner(law(), 1e5, DT)
    state, answers, applied, q = PlantState.make((0.6, -0.4, 0.0)), [], ZERO3, []
    for n in range(STEPS):
        q.append(state.q)
        answers.append(runner.answer(n * 1_000_000, state.q, state.qd,
                                     applied if n else None).effort)
        applied = answers[n - k] if n >= k else ZERO3
        state = stepper.step(state, applied, ZERO3, DT).state
    return np.array(q)


def law_alone(k: int) -> np.ndarray:
    """As ``by_hand``, with the law's own update and nothing else: it never hears the drive
    that acted (what ``observe_applied:=false`` means)."""
    stepper, fpt = PlantStepper(PlantConfig(friction_enabled=True)), law()
    state, answers, q = PlantState.make((0.6, -0.4, 0.0)), [], []
    fpt.reset(0.0, state.q, state.qd)
    for n in range(STEPS):
        q.append(state.q)
        answers.append(fpt.update(n * 1_000_000 / 1e9, DT, state.q, state.qd).effort)  # t_n
        state = stepper.step(state, answers[n - k] if n >= k else ZERO3, ZERO3, DT).state
    return np.array(q)


def loop(delay: float, observe_applied: bool = True, compiled: bool = True):
    settings = RunSettings(duration=STEPS * DT, dt=DT, command_delay=delay)
    return run_closed_loop(PlantStepper(PlantConfig(friction_enabled=True)), law(),
                           PlantState.make((0.6, -0.4, 0.0)), STEPS * DT, settings=settings,
                           observe_applied=observe_applied, compiled=compiled)


@pytest.mark.parametrize("k", [1, 7])
def test_the_nodes_plant_delays_the_command_as_the_hand_built_loop(k):
    """PlantRun's delay (the step-by-step loop, as the plant node steps) against the loop
    built here by hand."""
    result = loop(k * DT, compiled=False)
    assert np.array_equal(result.q, by_hand(k))
    assert np.all(result.effort[:k] == 0.0)


@pytest.mark.parametrize("k", [0, 1, 7])
def test_k_steps_of_delay_equal_a_plant_applying_command_n_minus_k(k):
    result = loop(k * DT)
    assert np.array_equal(result.q, by_hand(k))
    if k:
        assert not np.array_equal(result.q, loop(0.0).q)  # the delay changes the run
        assert np.all(result.effort[:k] == 0.0)  # the drive applied before the first arrives


@pytest.mark.parametrize("k", [0, 3])
def test_observe_applied_off_leaves_the_law_to_its_own_commands(k):
    off = loop(k * DT, observe_applied=False)
    assert np.array_equal(off.q, law_alone(k))
    if k:  # FPT/SVD hears the delayed drive and continues from it: another run
        assert not np.array_equal(off.q, loop(k * DT).q)
    else:  # in lockstep without delay the drive that acted is the law's own command
        assert np.array_equal(off.q, loop(0.0).q)


def test_a_delay_that_is_not_a_whole_number_of_steps_is_refused():
    with pytest.raises(ParameterError, match="command_delay"):
        RunSettings(dt=DT, command_delay=0.0015).validate()
    with pytest.raises(ParameterError, match="command_delay"):
        RunSettings(dt=DT, command_delay=-0.001).validate()


def test_the_delay_is_a_sweep_knob_on_the_local_cluster(tmp_path):
    from pkg_bringup.sweep import Axis, Spec, run_sweep

    spec = Spec(("fpt_svd",), (Axis.parse("plant:command_delay=0:0.004:3"),
                               Axis.parse("controller:observe_applied=0:1:2")), "friction",
                0.4, 0.2, 1.0)
    rows = run_sweep(spec, tmp_path, workers=1, log=lambda m: None)
    assert [(row["plant:command_delay"], row["controller:observe_applied"]) for row in rows] \
        == [(0.0, 0.0), (0.0, 1.0), (0.002, 0.0), (0.002, 1.0), (0.004, 0.0), (0.004, 1.0)]
    rms = [row["rms_1"] for row in rows]
    assert rms[0] == rms[1]  # no delay: the drive heard is the law's own command
    assert len(set(rms[1:])) == 5  # each delay and each rule its own error


def test_a_switch_is_varied_as_0_and_1_only(tmp_path):
    from pkg_bringup.checks import ExperimentError
    from pkg_bringup.sweep import Axis, Spec, point_values

    spec = Spec(("fpt_svd",), (Axis.parse("controller:observe_applied=0:2:3"),), "friction",
                0.4, 0.2, 1.0)
    assert point_values(spec, "fpt_svd", {"controller:observe_applied": 0.0})[
        "controller"]["observe_applied"] is False
    with pytest.raises(ExperimentError, match="a switch takes 0 .off. and 1 .on., not 2"):
        point_values(spec, "fpt_svd", {"controller:observe_applied": 2.0})


def test_the_lockstep_graph_with_a_delay_equals_the_in_process_loop(ros_context, tmp_path):
    from pkg_mcap.reader import read_bag
    from rostest_util import record_lockstep_run

    record_lockstep_run(ros_context, tmp_path / "bag", law="fpt_svd", duration=0.3,
                        command_delay=0.005, friction=True)
    settings = RunSettings(duration=0.3, dt=DT, command_delay=0.005)
    oracle = run_closed_loop(PlantStepper(PlantConfig(friction_enabled=True)), law(),
                             PlantState.make((0.6, -0.4, 0.0)), 0.3, settings=settings)
    states = read_bag(tmp_path / "bag")["/joint_states"].once()
    assert np.array_equal(states.field("position"), oracle.q)
    # a state's effort is the drive applied over the step that led to it (oracle: from it)
    assert np.array_equal(states.field("effort")[1:], oracle.effort[:-1])
