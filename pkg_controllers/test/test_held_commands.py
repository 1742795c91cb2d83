"""FPT/SVD with held commands (realtime mode: a late command leaves the previous one acting).
The law assumes the response it measures answers its own last command; with the applied drive
reported in the state's effort it iterates from what acted instead (DESIGN: held commands)."""

import numpy as np
import pytest
from pkg_controllers.fpt_svd import FptSvdGains
from pkg_controllers.law_runner import LawRunner
from pkg_controllers.laws import ControllerConfig, make_law
from pkg_plant.params import ROUGH_MODEL, PlantConfig
from pkg_plant.protocol import PlantRun
from pkg_plant.run_settings import RunSettings
from pkg_plant.stepper import ZERO3, PlantState, PlantStepper


def held_run(law_name: str, held_share: float, report_applied: bool, duration=10.0, seed=7,
             alpha_max=1.0):
    """The lockstep loop, except that with probability ``held_share`` a period's new command
    arrives late and the plant holds the one it applied before."""
    law = make_law(ControllerConfig(law=law_name, estimate=ROUGH_MODEL,
                                    fpt_svd=FptSvdGains(alpha_max=alpha_max)))
    plant = PlantRun(PlantStepper(PlantConfig(friction_enabled=True)),
                     RunSettings(duration=duration), PlantState.make((0.6, -0.4, 0.0)))
    runner = LawRunner(law, 1.0e5, 1e-3)
    rng = np.random.default_rng(seed)
    errors, held = [], 0
    for n in range(round(duration / 1e-3)):
        state = plant.state
        answer = runner.answer(plant.t_ns, state.q, state.qd,
                               plant.drive if report_applied else None)
        late = n > 0 and rng.random() < held_share
        held += late
        out = plant.advance(plant.drive if late else answer.effort, ZERO3)
        assert out.failure is None, out.failure
        errors.append(np.subtract(state.q, answer.output.q_nominal))
    e = np.array(errors)[round(5.0 / 1e-3):]
    return np.sqrt(np.mean(e[:, :2] ** 2, axis=0)), held


def test_unbounded_fpt_svd_needs_the_applied_drive_under_held_commands():
    """alpha_max:=0 (the literal α): with its own x the error grows several-fold when 27 % of
    the commands are held; iterating from the applied drive removes most of that."""
    baseline, _ = held_run("fpt_svd", 0.0, True, alpha_max=0.0)
    with_applied, held = held_run("fpt_svd", 0.27, True, alpha_max=0.0)
    own_x, _ = held_run("fpt_svd", 0.27, False, alpha_max=0.0)
    print(f"unbounded: baseline {baseline}, applied {with_applied}, own x {own_x}")
    assert held > 2000
    assert np.all(own_x >= 4.0 * baseline)  # what the realtime graph did before
    assert np.all(with_applied <= 0.6 * own_x)


@pytest.mark.parametrize("law", ["fpt_svd", "rfpt"])
def test_bounded_laws_stay_near_their_baseline_under_held_commands(law):
    """With the default α bound (and for RFPT) a held command costs little either way; with
    the applied drive the settled error stays within 2x of the run without held commands."""
    baseline, _ = held_run(law, 0.0, True)
    with_applied, held = held_run(law, 0.27, True)
    own_x, _ = held_run(law, 0.27, False)
    print(f"{law}: baseline {baseline}, applied {with_applied}, own x {own_x}")
    assert held > 2000 and np.all(with_applied <= 2.0 * baseline)
    assert np.all(own_x <= 2.0 * baseline)


def test_in_lockstep_the_applied_drive_changes_nothing():
    a, _ = held_run("fpt_svd", 0.0, True, duration=6.0)
    b, _ = held_run("fpt_svd", 0.0, False, duration=6.0)
    assert np.array_equal(a, b)
