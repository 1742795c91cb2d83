"""The robust modifications of Slotine-Li adaptation, made for the failures the paper shows
(p̂ drifting to unphysical values under friction and disturbance, Figs. 10, 13). Each keeps
the control law (3) and changes only the update of p̂ (Γ = G⁻¹, explicit Euler):

    slotine_li_sigma       dp̂/dt = -Γ (Yᵀ S + σ (p̂ - p̂₀)),  p̂₀ = the model estimate  (Ioannou)
    slotine_li_emod        dp̂/dt = -Γ (Yᵀ S + σ_e ‖S‖ p̂)                            (Narendra)
    slotine_li_deadzone    dp̂/dt = -w(‖S‖) Γ Yᵀ S,  w = 0 below e₀, min(1, (‖S‖-e₀)/ramp) above
    slotine_li_projection  the masses m1 = p̂1, m2 = p̂2, M = p̂3 - p̂1 - p̂2 kept in the box
                           [p_min, p_max] (default: every mass >= 0.1 kg)

The projection clips the Euler step in mass coordinates, so inside the box
``slotine_li_projection`` equals plain Slotine-Li exactly. (A box on p itself could not keep M
positive: M is p̂3 - p̂1 - p̂2.) The leakage of σ- and e-modification
is integrated implicitly (p̂_{n+1} appears in the leak term): Γ reaches 1000 on p3, and an
explicit Euler leak is stable only for dt Γ σ < 2 (σ < 2 at dt = 1 ms, and less for e-mod
whenever ‖S‖ is large); the implicit step is stable for every σ and equal to first order.
No rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass

from pkg_common.validation import (
    ParameterError,
    require_nonnegative,
    require_positive,
    require_vector,
)
from pkg_plant.params import PlantParams

from pkg_plant import model

from .slotine_li import AdaptationRule, RuleParams, SlotineLi, SlotineLiConfig, SlotineLiGains
from .trajectory import NominalTrajectory


@dataclass(frozen=True)
class SigmaGains(SlotineLiGains):
    sigma: float = 5.0  # σ, leakage towards the model estimate (in Γ units)

    def validate(self, prefix: str = "slotine_li_sigma.") -> SigmaGains:
        super().validate(prefix)
        require_nonnegative(prefix + "sigma", self.sigma)
        return self


@dataclass(frozen=True)
class EmodGains(SlotineLiGains):
    sigma_e: float = 20.0  # σ_e, leakage towards 0 scaled by ‖S‖

    def validate(self, prefix: str = "slotine_li_emod.") -> EmodGains:
        super().validate(prefix)
        require_nonnegative(prefix + "sigma_e", self.sigma_e)
        return self


@dataclass(frozen=True)
class DeadzoneGains(SlotineLiGains):
    e0: float = 0.05  # ‖S‖ below which p̂ is frozen [rad/s, mixed]
    ramp: float = 0.05  # width of the ramp from no to full adaptation above e0

    def validate(self, prefix: str = "slotine_li_deadzone.") -> DeadzoneGains:
        super().validate(prefix)
        require_nonnegative(prefix + "e0", self.e0)
        require_positive(prefix + "ramp", self.ramp)
        return self


@dataclass(frozen=True)
class ProjectionGains(SlotineLiGains):
    p_min: tuple[float, float, float] = (0.1, 0.1, 0.1)  # lower bounds of m1, m2, M [kg]
    p_max: tuple[float, float, float] = (1.0e3, 1.0e3, 1.0e3)  # upper bounds of m1, m2, M [kg]

    def validate(self, prefix: str = "slotine_li_projection.") -> ProjectionGains:
        super().validate(prefix)
        low = require_vector(prefix + "p_min", self.p_min)
        high = require_vector(prefix + "p_max", self.p_max)
        if not all(a < b for a, b in zip(low, high)):
            raise ParameterError(prefix + "p_min", self.p_min, "must be below p_max")
        return self


class _Robust(SlotineLi):
    """A robust Slotine-Li law, as the entry-point contract builds it."""

    NAME = ""
    Config = SlotineLiGains

    def __init__(self, config: SlotineLiGains, estimate: PlantParams,
                 trajectory: NominalTrajectory, variant: str = "paper"):
        self.p_model = tuple(model.parameter_vector(estimate).tolist())  # p̂₀, for rule()
        super().__init__(SlotineLiConfig(estimate, config, trajectory, variant))
        self.name = self.NAME


class SigmaModification(_Robust):
    Config = SigmaGains
    NAME = "slotine_li_sigma"

    def rule(self):
        return AdaptationRule.SIGMA, RuleParams(leak=float(self.config.gains.sigma),
                                                p_hat0=self.p_model)


class EModification(_Robust):
    Config = EmodGains
    NAME = "slotine_li_emod"

    def rule(self):
        return AdaptationRule.EMOD, RuleParams(leak=float(self.config.gains.sigma_e))


class DeadZone(_Robust):
    Config = DeadzoneGains
    NAME = "slotine_li_deadzone"

    def rule(self):
        gains = self.config.gains
        return AdaptationRule.DEADZONE, RuleParams(leak=float(gains.e0), ramp=float(gains.ramp))


class Projection(_Robust):
    Config = ProjectionGains
    NAME = "slotine_li_projection"

    def rule(self):
        gains = self.config.gains
        return AdaptationRule.PROJECTION, RuleParams(
            p_min=tuple(float(v) for v in gains.p_min), p_max=tuple(float(v) for v in gains.p_max))
