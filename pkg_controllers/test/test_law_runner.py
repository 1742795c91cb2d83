"""The law runner's refusals (a non-finite command becomes zeros and the law restarts), and
the loop's record of internals whose names change."""

import math

from pkg_controllers.law import LawOutput
from pkg_controllers.law_runner import ZERO3, LawRunner


class ScriptedLaw:
    """Returns the efforts it is given, one per update; counts its resets."""

    name = "scripted"

    def __init__(self, efforts):
        self.efforts, self.resets = list(efforts), 0

    def reset(self, t, q, qd):
        self.resets += 1

    def update(self, t, dt, q, qd):
        return LawOutput(self.efforts.pop(0), ZERO3, ZERO3, ZERO3, {})


def test_nan_and_inf_commands_become_zeros_and_restart_the_law():
    law = ScriptedLaw([(1.0, 2.0, 3.0), (math.nan, 0.0, 0.0), (0.0, -math.inf, 0.0),
                       (4.0, 5.0, 6.0)])
    runner = LawRunner(law, effort_limit=100.0)
    answers = [runner.answer(n * 1_000_000, ZERO3, ZERO3) for n in range(4)]
    assert answers[0].effort == (1.0, 2.0, 3.0)
    for bad in answers[1:3]:  # not clipped to ∓100: zeros, with the reason
        assert bad.effort == ZERO3
        assert bad.notes[0][0] == "error" and "non-finite" in bad.notes[0][1]
    assert answers[3].effort == (4.0, 5.0, 6.0)
    assert law.resets == 3  # the start, and after each bad command


def test_finite_commands_are_clipped_to_the_limit():
    runner = LawRunner(ScriptedLaw([(250.0, -250.0, 50.0)]), effort_limit=100.0)
    assert runner.answer(0, ZERO3, ZERO3).effort == (100.0, -100.0, 50.0)


class ChangingInternals(ScriptedLaw):
    """Internals that change order, then gain a name: the loop's table must follow them."""

    def update(self, t, dt, q, qd):
        n = len(self.seen)
        self.seen.append(n)
        internals = {"a": float(n), "b": -float(n)} if n < 3 else (
            {"b": -float(n), "a": float(n)} if n < 5 else
            {"b": -float(n), "a": float(n), "c": 10.0 * n})
        return LawOutput(ZERO3, ZERO3, ZERO3, ZERO3, internals)


def test_the_loop_records_internals_whose_names_change():
    from pkg_controllers.closed_loop import run_closed_loop
    from pkg_plant.params import PlantConfig
    from pkg_plant.stepper import PlantState, PlantStepper

    law = ChangingInternals([])
    law.seen = []
    result = run_closed_loop(PlantStepper(PlantConfig()), law, PlantState.make(ZERO3), 0.007)
    assert list(result.internals["a"]) == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert list(result.internals["b"]) == [-0.0, -1.0, -2.0, -3.0, -4.0, -5.0, -6.0]
    c = result.internals["c"]
    assert all(math.isnan(v) for v in c[:5]) and list(c[5:]) == [50.0, 60.0]
    assert result.q.shape == (7, 3) and result.effort.shape == (7, 3)
