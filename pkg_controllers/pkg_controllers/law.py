"""The protocol every control law follows, and the output it returns.

A law is a plain object: time and the period are arguments (as in ros2_control's
``update(time, period)``), never read from a clock inside the law.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np
from pkg_plant.params import PlantParams

from .trajectory import NominalTrajectory


class LawOutput(NamedTuple):  # built every step: a NamedTuple, not a frozen dataclass
    effort: tuple | np.ndarray  # Q_n, generalized forces [N·m, N·m, N]
    q_nominal: tuple  # q^N(t_n)
    qd_nominal: tuple  # q̇^N(t_n)
    qdd_demand: tuple | np.ndarray  # the acceleration the law asked for (v̇ or q̈^{d*})
    internals: dict  # name -> float, the law's internal variables at t_n


class ControlLaw(Protocol):
    name: str

    def reset(self, t: float, q, qd) -> None:
        """Start (or restart) from the measured state at time t."""

    def update(self, t: float, dt: float, q, qd) -> LawOutput:
        """Q_n for the measured state (q, q̇) at t_n; dt = t_n - t_{n-1} [s]."""


@dataclass(frozen=True)
class LawConfig:
    """What a model-based law is built from: the model it holds (Slotine-Li's p̂ at a start;
    FPT/SVD's SVD grid), its gains (each law's own dataclass, with ``validate()``), q^N."""

    estimate: PlantParams = field(default_factory=PlantParams)
    gains: object = None
    trajectory: NominalTrajectory = field(default_factory=NominalTrajectory)

    def validate(self):
        self.estimate.validate("model.")
        self.gains.validate()
        self.trajectory.validate()
        return self
