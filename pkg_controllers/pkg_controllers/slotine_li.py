"""The Slotine-Li adaptive controller, eq (3), with the regressor (13)-(15).

    e = q - q^N,  S = ė + Λ e,  v = q̇^N - Λ e,  v̇ = q̈^N - Λ ė
    Q = Y(q, q̇, v, v̇) p̂ - K_D S                                                      (3)
    dp̂/dt = -G⁻¹ Yᵀ S          (explicit Euler: p̂_{n+1} = p̂_n - dt G⁻¹ Yᵀ S_n)

with p = [m1, m2, M + m1 + m2]. ``adapt=False`` holds p̂ at its initial value
(``slotine_li_fixed``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pkg_plant.params import MODELS, PlantParams, require_choice, require_positive, require_vector

from pkg_plant import model

from .law import LawOutput
from .trajectory import NominalTrajectory


@dataclass(frozen=True)
class SlotineLiGains:
    kd: float = 1200.0  # K_D, scalar feedback gain (mixed units, as in the paper)
    lam: float = 10.0  # Λ [1/s]
    gamma: tuple[float, float, float] = (0.1, 0.1, 0.001)  # diagonal of G

    def validate(self, prefix: str = "slotine_li.") -> SlotineLiGains:
        require_positive(prefix + "kd", self.kd)
        require_positive(prefix + "lambda", self.lam)
        for g in require_vector(prefix + "gamma", self.gamma):
            require_positive(prefix + "gamma", g)
        return self


@dataclass(frozen=True)
class SlotineLiConfig:
    estimate: PlantParams = field(default_factory=PlantParams)  # the model the law holds
    gains: SlotineLiGains = field(default_factory=SlotineLiGains)
    trajectory: NominalTrajectory = field(default_factory=NominalTrajectory)
    variant: str = "paper"  # the regressor follows the plant's model variant
    adapt: bool = True

    def validate(self) -> SlotineLiConfig:
        self.estimate.validate("model.")
        self.gains.validate()
        self.trajectory.validate()
        require_choice("model.variant", self.variant, MODELS)
        return self


class SlotineLi:
    def __init__(self, config: SlotineLiConfig):
        self.config = config.validate()
        self.name = "slotine_li" if config.adapt else "slotine_li_fixed"
        self._gain_inv = 1.0 / np.asarray(config.gains.gamma)
        self.p_hat = model.parameter_vector(config.estimate)

    def reset(self, t: float, q, qd) -> None:
        self.p_hat = model.parameter_vector(self.config.estimate)

    def update(self, t: float, dt: float, q, qd) -> LawOutput:
        cfg, lam = self.config, self.config.gains.lam
        qn, qdn, qddn = cfg.trajectory.sample(t)
        e = np.subtract(q, qn)
        ed = np.subtract(qd, qdn)
        s = ed + lam * e
        v = np.asarray(qdn) - lam * e
        vd = np.asarray(qddn) - lam * ed
        y = model.regressor(q, qd, v, vd, cfg.estimate, cfg.variant)
        effort = y @ self.p_hat - cfg.gains.kd * s  # eq (3)
        internals = {"p_hat_1": self.p_hat[0], "p_hat_2": self.p_hat[1],
                     "p_hat_3": self.p_hat[2], "S_1": s[0], "S_2": s[1], "S_3": s[2]}
        if cfg.adapt:
            self.p_hat = self.p_hat - dt * self._gain_inv * (y.T @ s)
        return LawOutput(effort, qn, qdn, vd, internals)
