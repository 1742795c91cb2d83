"""Frozen parameter structs of the plant, with the paper's section 4 values as defaults.

Every struct has ``validate()``; it raises :class:`pkg_common.validation.ParameterError` naming
the parameter, its value and what is allowed. Nodes run it at start-up and on every change.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

from pkg_common.names import JOINT_NAMES
from pkg_common.validation import (
    ParameterError,
    require_choice,
    require_nonnegative,
    require_positive,
    require_range,
)

MODELS = ("paper", "lagrangian")
LEVELS = ("paper", "canudas")  # LuGre's level function g(v) (pkg_plant.friction)
SUBSTEPS_MAX = 10_000
MASS_RANGE = (1.0e-3, 1.0e6)  # [kg] eq (10) divides by the masses (H^-1)
LENGTH_RANGE = (1.0e-3, 1.0e3)  # [m] and by the lengths


class PlantProducts(NamedTuple):
    h11: float  # m1 L1² [kg·m²]
    h22: float  # m2 L2² [kg·m²]
    neg_m1_l1: float  # -m1 L1 [kg·m]
    neg_m2_l2: float  # -m2 L2 [kg·m]
    total_mass: float  # M + m1 + m2 [kg]
    neg_m1_g_l1: float  # -m1 g L1 [N·m]
    neg_m2_g_l2: float  # -m2 g L2 [N·m]


@dataclass(frozen=True)
class PlantParams:
    """Inertia and geometry of the cart + double pendulum (section 4)."""

    M: float = 5.0  # cart mass [kg]
    m1: float = 6.0  # mass of the first pendulum's ball [kg]
    m2: float = 4.0  # mass of the second pendulum's ball [kg]
    L1: float = 2.0  # first arm length [m]
    L2: float = 3.0  # second arm length [m]
    g: float = 9.1  # gravitational acceleration [m/s^2], as in the paper

    @cached_property  # the dynamics read these every step; the struct is frozen
    def products(self) -> PlantProducts:
        """The parameter products of eq (10), computed once, in the order eq (10) uses."""
        m1, m2, L1, L2, g = self.m1, self.m2, self.L1, self.L2, self.g
        products = PlantProducts(m1 * L1 * L1, m2 * L2 * L2, -m1 * L1, -m2 * L2,
                                 self.M + m1 + m2, -m1 * g * L1, -m2 * g * L2)
        return PlantProducts(*map(float, products))  # floats: one compiled signature

    def validate(self, prefix: str = "") -> PlantParams:
        for name in ("M", "m1", "m2"):
            require_range(prefix + name, getattr(self, name), *MASS_RANGE, " kg")
        for name in ("L1", "L2"):
            require_range(prefix + name, getattr(self, name), *LENGTH_RANGE, " m")
        require_range(prefix + "g", self.g, 0.0, 1.0e3, " m/s^2")
        return self


class LuGreValues(NamedTuple):
    """One axle's LuGre parameters as the compiled friction kernel takes them (floats)."""

    sigma0: float  # σ0 [N/m | N·m/rad]
    sigma1: float  # σ1 [N·s/m | N·m·s/rad]
    viscous: float  # F_v [N·s/m | N·m·s/rad]
    coulomb: float  # F_C [N | N·m]
    stiction: float  # F_S [N | N·m]
    stribeck_velocity: float  # v_s [m/s | rad/s]
    gaussian: float  # 1.0: the 'canudas' level e^(-(v/v_s)²); 0.0: the paper's e^(-|v|/v_s)


@dataclass(frozen=True)
class LuGreParams:
    """LuGre friction of one axle, eq (12). Units: N, m for the cart; N·m, rad for the arms."""

    sigma0: float  # bristle stiffness [N/m | N·m/rad]
    sigma1: float  # bristle damping [N·s/m | N·m·s/rad]
    viscous: float  # F_v, viscous coefficient [N·s/m | N·m·s/rad]
    coulomb: float  # F_C, Coulomb level [N | N·m]
    stiction: float  # F_S, stiction excess [N | N·m]
    stribeck_velocity: float  # v_s [m/s | rad/s]
    level: str = "paper"  # g(v): 'paper' F_C + F_S e^(-|v|/v_s), 'canudas' e^(-(v/v_s)²)

    @property
    def values(self) -> LuGreValues:
        """What the compiled friction kernel takes."""
        return LuGreValues(float(self.sigma0), float(self.sigma1), float(self.viscous),
                           float(self.coulomb), float(self.stiction),
                           float(self.stribeck_velocity), 1.0 if self.level == "canudas" else 0.0)

    def validate(self, prefix: str = "") -> LuGreParams:
        for name in ("sigma0", "stribeck_velocity"):
            require_positive(prefix + name, getattr(self, name))
        for name in ("sigma1", "viscous", "coulomb", "stiction"):
            require_nonnegative(prefix + name, getattr(self, name))
        if self.coulomb + self.stiction <= 0:
            raise ParameterError(prefix + "coulomb", self.coulomb, "F_C + F_S must be > 0")
        require_choice(prefix + "level", self.level, LEVELS)
        return self


# Section 4: axle 1 (pendulum_1), axle 2 (pendulum_2), axle 3 (cart).
PAPER_FRICTION = (
    LuGreParams(10.0, 150.0, 1.0, 100.0, 200.0, 0.1),
    LuGreParams(20.0, 300.0, 2.0, 200.0, 400.0, 0.2),
    LuGreParams(30.0, 450.0, 3.0, 300.0, 300.0, 0.3),
)

# The rough model of the controllers in the imprecise cases (section 4).
ROUGH_MODEL = PlantParams(M=2.5, m1=2.4, m2=1.2)


@dataclass(frozen=True)
class PlantConfig:
    """Everything the pure stepper needs."""

    params: PlantParams = field(default_factory=PlantParams)
    friction: tuple[LuGreParams, LuGreParams, LuGreParams] = PAPER_FRICTION
    friction_enabled: bool = False  # LuGre forces act on the axles
    model: str = "paper"  # 'paper' = eq (10) as printed; 'lagrangian' = Euler-Lagrange of (1)
    substeps: int = 1  # explicit Euler steps of dt / substeps per step dt (stiff friction)

    def validate(self) -> PlantConfig:
        self.params.validate()
        if len(self.friction) != 3:
            raise ParameterError("friction", self.friction, "one LuGre set per axle (3)")
        for name, axle in zip(JOINT_NAMES, self.friction):
            axle.validate(f"friction.{name}.")
        require_choice("model", self.model, MODELS)
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) \
                or not 1 <= self.substeps <= SUBSTEPS_MAX:
            raise ParameterError("substeps", self.substeps, f"an integer in 1..{SUBSTEPS_MAX}")
        return self
