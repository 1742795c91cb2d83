"""The Slotine-Li adaptive controller, eq (3), with the regressor (13)-(15).

    e = q - q^N,  S = ė + Λ e,  v = q̇^N - Λ e,  v̇ = q̈^N - Λ ė
    Q = Y(q, q̇, v, v̇) p̂ - K_D S                                                      (3)
    dp̂/dt = -G⁻¹ Yᵀ S          (explicit Euler: p̂_{n+1} = p̂_n - dt G⁻¹ Yᵀ S_n)

with p = [m1, m2, M + m1 + m2]. ``adapt=False`` holds p̂ at its initial value
(``slotine_li_fixed``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum
from typing import NamedTuple

from pkg_common.jit import compiled
from pkg_common.validation import require_choice, require_positive, require_vector
from pkg_plant.model import regressor_kernel
from pkg_plant.params import MODELS, PlantParams

from pkg_plant import model

from .law import LawConfig, LawOutput
from .trajectory import NominalTrajectory, sample_kernel


@dataclass(frozen=True)
class SlotineLiGains:
    kd: float = 1200.0  # K_D, scalar feedback gain (mixed units, as in the paper)
    Lambda: float = field(default=10.0, metadata={"param": "lambda"})  # Λ [1/s]
    gamma: tuple[float, float, float] = (0.1, 0.1, 0.001)  # diagonal of G

    def validate(self, prefix: str = "slotine_li.") -> SlotineLiGains:
        require_positive(prefix + "kd", self.kd)
        require_positive(prefix + "lambda", self.Lambda)
        for g in require_vector(prefix + "gamma", self.gamma):
            require_positive(prefix + "gamma", g)
        return self


@dataclass(frozen=True)
class SlotineLiConfig(LawConfig):
    gains: SlotineLiGains = field(default_factory=SlotineLiGains)
    variant: str = "paper"  # the regressor follows the plant's model variant
    adapt: bool = True

    def validate(self) -> SlotineLiConfig:
        super().validate()
        require_choice("model.variant", self.variant, MODELS)
        return self


class SlotineLi:
    def __init__(self, config: SlotineLiConfig):
        self.config = config.validate()
        self.name = "slotine_li" if config.adapt else "slotine_li_fixed"
        self._kernel_gains = (float(config.gains.Lambda), float(config.gains.kd))
        e = config.estimate
        self._geometry = (float(e.L1), float(e.L2), float(e.g), model.is_paper(config.variant))
        rule, params = self.rule()
        self._adaptation = Adaptation(bool(config.adapt), int(rule),
                                      tuple(1.0 / g for g in config.gains.gamma), params)
        zero = (0.0, 0.0, 0.0)  # compiled (or loaded from the cache) now, not at a first state
        slotine_li_answer(0.0, 0.0, zero, zero, config.trajectory.kernel_args,
                          self._kernel_gains, self._geometry, zero, self._adaptation)
        self.reset(0.0, None, None)

    def reset(self, t: float, q, qd) -> None:
        self.p_hat = self.initial_p_hat()

    def initial_p_hat(self) -> tuple:
        """p̂ at a (re)start: the model estimate's p = [m1, m2, M + m1 + m2]."""
        return tuple(model.parameter_vector(self.config.estimate).tolist())

    def seed(self, effort, previous_qd, previous_law=None) -> None:
        """Taking over from another law: keep its p̂ where it has one (every Slotine-Li
        variant adapts the same p = [m1, m2, M + m1 + m2], eq (13)); the command itself is
        a function of the state and p̂, so the switch blend smooths the rest."""
        p_hat = getattr(previous_law, "p_hat", None)
        if p_hat is not None and len(p_hat) == 3 and all(map(math.isfinite, p_hat)):
            self.p_hat = tuple(float(v) for v in p_hat)

    def update(self, t: float, dt: float, q, qd) -> LawOutput:
        p_hat = self.p_hat
        raw, self.p_hat = slotine_li_answer(
            float(t), float(dt), q, qd, self.config.trajectory.kernel_args, self._kernel_gains,
            self._geometry, p_hat, self._adaptation)
        step = SlotineLiStep._make(raw)
        s = step.s
        internals = {"p_hat_1": p_hat[0], "p_hat_2": p_hat[1], "p_hat_3": p_hat[2],
                     "S_1": s[0], "S_2": s[1], "S_3": s[2]}
        return LawOutput(step.effort, step.qn, step.qdn, step.vd, internals)

    def rule(self) -> tuple[AdaptationRule, RuleParams]:
        """The adaptation rule and its parameters (:class:`Adaptation`): the robust variants
        (pkg_controllers.robust_slotine_li) choose theirs."""
        return AdaptationRule.GRADIENT, RuleParams()

    def loop_args(self) -> tuple:
        """The compiled loop's arguments for this law (pkg_controllers.compiled_loop):
        (trajectory, (Λ, K_D), geometry, its Adaptation, p̂ at a start)."""
        return (self.config.trajectory.kernel_args, self._kernel_gains, self._geometry,
                self._adaptation, self.initial_p_hat())


class SlotineLiStep(NamedTuple):
    """What one step of eq (3) yields besides p̂_{n+1}."""

    effort: tuple  # Q of eq (3) [N·m | N]
    qn: tuple  # q^N(t) [rad | m]
    qdn: tuple  # q̇^N(t)
    vd: tuple  # v̇ = q̈^N - Λ ė
    s: tuple  # S = ė + Λ e


@compiled(inline=True)
def slotine_li_step(t: float, dt: float, q, qd, trajectory, gains, geometry, p_hat,
                    adaptation):
    """One step of the law: Q of eq (3) at p̂_n and p̂_{n+1} by ``adaptation``
    (:class:`Adaptation`; p̂ held where it is off). Returns (SlotineLiStep, p̂_{n+1})."""
    effort, qn, qdn, vd, s, ys = slotine_li_terms(t, trajectory, q, qd, gains, p_hat, geometry)
    if adaptation.on:
        p_hat = adaptation_step(adaptation.rule, p_hat, ys, s, dt, adaptation.gain_inv,
                                adaptation.params)
    return SlotineLiStep(effort, qn, qdn, vd, s), p_hat


@compiled
def slotine_li_answer(t: float, dt: float, q, qd, trajectory, gains, geometry, p_hat,
                      adaptation):
    """:func:`slotine_li_step` for a Python caller (the class, so a node): its SlotineLiStep
    as a plain tuple in the fields' order (``r[:]``), which the caller names again with
    ``SlotineLiStep._make``. numba's boxing of a NamedTuple costs more than Python's
    (docs/decisions.md, "Names at the boundary")."""
    r, p_next = slotine_li_step(t, dt, q, qd, trajectory, gains, geometry, p_hat, adaptation)
    return r[:], p_next


@compiled(inline=True)
def slotine_li_terms(t: float, trajectory, q, qd, gains, p_hat, geometry):
    """Q of eq (3) and what the adaptation needs: (Q, q^N, q̇^N, v̇, S, Yᵀ S).
    ``gains`` = (Λ, K_D), ``geometry`` = (L1, L2, g, paper)."""
    lam, kd = gains
    qn, qdn, qddn = sample_kernel(t, trajectory[0], trajectory[1], trajectory[2],
                                  trajectory[3])
    e1, e2, e3 = q[0] - qn[0], q[1] - qn[1], q[2] - qn[2]
    ed1, ed2, ed3 = qd[0] - qdn[0], qd[1] - qdn[1], qd[2] - qdn[2]
    s = (ed1 + lam * e1, ed2 + lam * e2, ed3 + lam * e3)  # S = ė + Λe
    v = (qdn[0] - lam * e1, qdn[1] - lam * e2, qdn[2] - lam * e3)  # v = q̇^N - Λe
    vd = (qddn[0] - lam * ed1, qddn[1] - lam * ed2, qddn[2] - lam * ed3)
    y11, y22, y31, y32, y33 = regressor_kernel(q, qd, v, vd, geometry[0], geometry[1],
                                               geometry[2], geometry[3])
    p1, p2, p3 = p_hat
    effort = (y11 * p1 - kd * s[0], y22 * p2 - kd * s[1],
              y31 * p1 + y32 * p2 + y33 * p3 - kd * s[2])  # eq (3)
    ys = (y11 * s[0] + y31 * s[2], y22 * s[1] + y32 * s[2], y33 * s[2])  # Yᵀ S
    return effort, qn, qdn, vd, s, ys


class AdaptationRule(IntEnum):
    """How p̂ is updated (pkg_controllers.robust_slotine_li's doc has their equations)."""

    GRADIENT = 0  # dp̂/dt = -G⁻¹ Yᵀ S, the paper's
    SIGMA = 1  # σ-modification
    EMOD = 2  # e-modification
    DEADZONE = 3
    PROJECTION = 4  # the masses kept in a box


class RuleParams(NamedTuple):
    """The numbers of an :class:`AdaptationRule` (zero where the rule has none)."""

    leak: float = 0.0  # σ (SIGMA), σ_e (EMOD) or e0 (DEADZONE)
    ramp: float = 0.0  # DEADZONE: the width of the ramp above e0
    p_hat0: tuple[float, float, float] = (0.0, 0.0, 0.0)  # SIGMA: the estimate leaked to
    p_min: tuple[float, float, float] = (0.0, 0.0, 0.0)  # PROJECTION: m1, m2, M [kg]
    p_max: tuple[float, float, float] = (0.0, 0.0, 0.0)


class Adaptation(NamedTuple):
    """How p̂ moves after a step (eq (3)'s dp̂/dt, or a robust variant's)."""

    on: bool  # false: p̂ held at the model estimate (slotine_li_fixed)
    rule: int  # an AdaptationRule
    gain_inv: tuple[float, float, float]  # G⁻¹, diagonal
    params: RuleParams  # the rule's numbers


@compiled(inline=True)
def adaptation_step(rule: int, p_hat, ys, s, dt: float, gain_inv, params):
    """p̂_{n+1} by the :class:`AdaptationRule` ``rule`` (passed as its int) with its
    :class:`RuleParams` ``params``."""
    g = gain_inv
    if rule == AdaptationRule.SIGMA:
        sigma, p0 = params.leak, params.p_hat0
        return ((p_hat[0] - dt * g[0] * (ys[0] - sigma * p0[0])) / (1 + dt * g[0] * sigma),
                (p_hat[1] - dt * g[1] * (ys[1] - sigma * p0[1])) / (1 + dt * g[1] * sigma),
                (p_hat[2] - dt * g[2] * (ys[2] - sigma * p0[2])) / (1 + dt * g[2] * sigma))
    if rule == AdaptationRule.EMOD:
        leak = params.leak * math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
        return ((p_hat[0] - dt * g[0] * ys[0]) / (1 + dt * g[0] * leak),
                (p_hat[1] - dt * g[1] * ys[1]) / (1 + dt * g[1] * leak),
                (p_hat[2] - dt * g[2] * ys[2]) / (1 + dt * g[2] * leak))
    if rule == AdaptationRule.DEADZONE:
        e0, ramp = params.leak, params.ramp
        norm = math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
        weight = min(1.0, (norm - e0) / ramp) if norm > e0 else 0.0
        if weight == 0.0:
            return p_hat
        return (p_hat[0] - dt * weight * g[0] * ys[0], p_hat[1] - dt * weight * g[1] * ys[1],
                p_hat[2] - dt * weight * g[2] * ys[2])
    p1, p2, p3 = gradient_step(p_hat, ys, gain_inv, dt)
    if rule != AdaptationRule.PROJECTION:
        return p1, p2, p3
    cart = p3 - p1 - p2  # the masses m1, m2, M kept in [p_min, p_max]
    low, high = params.p_min, params.p_max
    m1 = min(high[0], max(low[0], p1))
    m2 = min(high[1], max(low[1], p2))
    mc = min(high[2], max(low[2], cart))
    if m1 == p1 and m2 == p2 and mc == cart:
        return p1, p2, p3  # inside the box: the plain step, bit for bit
    return m1, m2, mc + m1 + m2


@compiled(inline=True)
def gradient_step(p_hat, ys, gain_inv, dt: float):
    """p̂_{n+1} = p̂_n - dt G⁻¹ Yᵀ S_n, the explicit Euler step of dp̂/dt = -G⁻¹ Yᵀ S."""
    return (p_hat[0] - dt * gain_inv[0] * ys[0], p_hat[1] - dt * gain_inv[1] * ys[1],
            p_hat[2] - dt * gain_inv[2] * ys[2])


class AdaptiveSlotineLi(SlotineLi):
    """The law registered as ``slotine_li`` (entry point contract, pkg_controllers.laws)."""

    Config = SlotineLiGains
    ADAPT = True

    def __init__(self, config: SlotineLiGains, estimate: PlantParams,
                 trajectory: NominalTrajectory, variant: str = "paper"):
        super().__init__(SlotineLiConfig(estimate, config, trajectory, variant,
                                         adapt=self.ADAPT))


class FixedSlotineLi(AdaptiveSlotineLi):
    """``slotine_li_fixed``: p̂ held at the model estimate; shares the slotine_li.* gains."""

    prefix = "slotine_li"
    ADAPT = False
