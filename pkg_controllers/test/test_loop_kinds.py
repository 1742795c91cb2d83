"""Which laws the compiled loop runs: every built-in law by its exact class, and no subclass,
whatever it overrides (a plug-in that derives from a built-in law steps as it says)."""

import numpy as np
import pytest
from pkg_controllers.closed_loop import run_closed_loop
from pkg_controllers.compiled_loop import law_kernel
from pkg_controllers.laws import ControllerConfig, make_law
from pkg_controllers.slotine_li import AdaptationRule, RuleParams
from pkg_plant.params import ROUGH_MODEL, PlantConfig
from pkg_plant.stepper import PlantState, PlantStepper

from pkg_common import jit

BUILT_IN = ("slotine_li", "slotine_li_fixed", "fpt_svd", "rfpt", "slotine_li_sigma",
            "slotine_li_emod", "slotine_li_deadzone", "slotine_li_projection")


def built(law: str):
    return make_law(ControllerConfig(law=law, estimate=ROUGH_MODEL))


@pytest.mark.parametrize("name", BUILT_IN)
def test_every_built_in_law_runs_compiled_and_a_subclass_of_it_does_not(name):
    law = built(name)
    assert law_kernel(law) is not None
    law.__class__ = type("PlugIn", (type(law),), {})  # derives, changes nothing
    assert law_kernel(law) is None


@pytest.mark.skipif(not jit.ENABLED, reason="the compiled loop needs numba (the Python loop "
                    "is the only one without it)")
def test_a_subclass_that_changes_the_rule_is_run_with_its_rule():
    """A Slotine-Li subclass that picks σ-modification by ``rule()`` runs the Python loop and
    adapts by σ-modification: its p̂ equals the built-in slotine_li_sigma's (eq (3) with the
    σ-modified update), and differs from plain Slotine-Li's."""
    sigma = built("slotine_li_sigma")

    class Leaky(type(built("slotine_li"))):
        def rule(self):
            return AdaptationRule.SIGMA, RuleParams(leak=sigma.config.gains.sigma,
                                                    p_hat0=sigma.p_model)

    plain = built("slotine_li")
    leaky = Leaky(plain.config.gains, ROUGH_MODEL, plain.config.trajectory)

    def run(law):
        return run_closed_loop(PlantStepper(PlantConfig(friction_enabled=True)), law,
                               PlantState.make((0.3, -0.2, 0.0)), 2.0)

    p_hat = {k: np.column_stack([run(law).internals[f"p_hat_{i}"] for i in (1, 2, 3)])
             for k, law in (("leaky", leaky), ("sigma", sigma), ("plain", plain))}
    assert law_kernel(leaky) is None
    np.testing.assert_array_equal(p_hat["leaky"], p_hat["sigma"])
    assert np.abs(p_hat["leaky"] - p_hat["plain"]).max() > 1e-6
