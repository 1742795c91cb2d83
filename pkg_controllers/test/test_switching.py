"""A law switched on a running controller (set_param.sh controller law:=...): bumpless. The
new law is seeded from the last command and the command blends over switch_blend. Measured
on the in-process loop the node shares (LawRunner + the plant's protocol), FPT/SVD ->
Slotine-Li -> FPT/SVD under friction with the rough model."""

import numpy as np
import pytest
from pkg_controllers.law_runner import LawRunner
from pkg_controllers.laws import ControllerConfig, make_law
from pkg_plant.params import ROUGH_MODEL, PlantConfig
from pkg_plant.protocol import PlantRun
from pkg_plant.run_settings import RunSettings
from pkg_plant.stepper import ZERO3, PlantState, PlantStepper

DT, STEPS = 0.001, 3400
SWITCHES = {1500: "slotine_li", 2600: "fpt_svd"}
WINDOW = 500  # steps looked at before and after a switch (no longer than the gap)


class WithoutSeed:
    """A law as it was before seeding: everything but ``seed``."""

    def __init__(self, law):
        self._law = law

    def __getattr__(self, name):
        if name == "seed":
            raise AttributeError(name)
        return getattr(self._law, name)


def law(name: str, seeded: bool):
    made = make_law(ControllerConfig(law=name, estimate=ROUGH_MODEL))
    return made if seeded else WithoutSeed(made)


def switching_run(blend: float, seeded: bool):
    """(commands (STEPS, 3), blend weights per step, the runner's notes)."""
    plant = PlantRun(PlantStepper(PlantConfig(friction_enabled=True)),
                     RunSettings(duration=STEPS * DT, dt=DT).validate(),
                     PlantState.make((0.6, -0.4, 0.0)))
    runner = LawRunner(law("fpt_svd", seeded), 1e5, DT, True, blend)
    efforts, weights, notes = [], [], []
    for n in range(STEPS):
        if n in SWITCHES:
            runner.replace(law(SWITCHES[n], seeded), 1e5, DT, True, blend)
        answer = runner.answer(plant.t_ns, plant.state.q, plant.state.qd,
                               plant.drive if n else None)
        out = plant.advance(answer.effort, ZERO3)
        assert out.failure is None, out.failure
        efforts.append(answer.effort)
        weights.append(answer.output.internals.get("switch_blend", np.nan))
        notes += [text for _, text in answer.notes]
    return np.array(efforts), np.array(weights), notes


def steps_around(efforts: np.ndarray, at: int) -> tuple[float, float]:
    """(largest |Q_{n+1} - Q_n| in the WINDOW steps before the switch, in those after it)."""
    jumps = np.abs(np.diff(efforts, axis=0)).max(axis=1)
    return jumps[at - WINDOW:at - 1].max(), jumps[at - 1:at + WINDOW].max()


def test_an_abrupt_switch_jumps_the_command():
    """The control: no seed, no blend (the lab before): the step at a switch is tens of
    normal steps (the issue measured 95 and 186 N·m against 0.25 N·m)."""
    efforts, _, _ = switching_run(0.0, seeded=False)
    for at in SWITCHES:
        normal, at_switch = steps_around(efforts, at)
        assert at_switch > 20 * normal, (at, normal, at_switch)


def test_seeding_alone_takes_fpt_svd_back_without_a_jump():
    """Slotine-Li -> FPT/SVD, no blend: seeded from the last command, FPT/SVD continues from
    it (a largest step of 5.2 N·m where it jumped 196 N·m unseeded)."""
    seeded, _, _ = switching_run(0.0, seeded=True)
    abrupt, _, _ = switching_run(0.0, seeded=False)
    assert steps_around(seeded, 2600)[1] < steps_around(abrupt, 2600)[1] / 10


@pytest.mark.parametrize("blend, within", [(0.5, 3), (0.2, 7)])
def test_a_bumpless_switch_stays_within_a_few_normal_steps(blend, within):
    """0.5 s (the default): within 3 normal steps (1.6 and 1.4 measured); 0.2 s: 7 (5.9 and
    2.9): the two laws' commands differ by 73 N·m at the first switch, and Slotine-Li's own
    start moves 5 N·m a step, so a shorter blend is a steeper ramp."""
    efforts, weights, notes = switching_run(blend, seeded=True)
    for at in SWITCHES:
        normal, at_switch = steps_around(efforts, at)
        assert at_switch <= within * normal, (at, normal, at_switch)
    # the blend: 0 at the switch, rising linearly, gone after switch_blend
    start = 1500
    length = round(blend / DT)
    assert weights[start] == 0.0 and np.isclose(weights[start + length // 2], 0.5)
    assert np.isnan(weights[start + length]) and np.isnan(weights[start - 1])
    assert "controller: fpt_svd -> slotine_li at t=1.500 s" in notes


def test_slotine_li_keeps_the_previous_variants_p_hat():
    first = make_law(ControllerConfig(law="slotine_li", estimate=ROUGH_MODEL))
    first.p_hat = (5.0, 3.0, 12.0)
    second = make_law(ControllerConfig(law="slotine_li_sigma", estimate=ROUGH_MODEL))
    second.reset(0.0, (0.6, -0.4, 0.0), (0.0, 0.0, 0.0))
    second.seed((1.0, 2.0, 3.0), (0.0, 0.0, 0.0), first)
    assert second.p_hat == (5.0, 3.0, 12.0)
    fpt = make_law(ControllerConfig(law="fpt_svd", estimate=ROUGH_MODEL))
    second.seed((1.0, 2.0, 3.0), (0.0, 0.0, 0.0), fpt)  # no p̂ there: keep its own
    assert second.p_hat == (5.0, 3.0, 12.0)
