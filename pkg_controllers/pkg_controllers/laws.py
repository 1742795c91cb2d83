"""The registry of laws: name -> constructor from the common configuration."""

from __future__ import annotations

from dataclasses import dataclass, field

from pkg_plant.params import MODELS, PlantParams, require_choice

from .fpt_svd import FptSvd, FptSvdConfig, FptSvdGains
from .slotine_li import SlotineLi, SlotineLiConfig, SlotineLiGains
from .trajectory import NominalTrajectory

LAWS = ("slotine_li", "slotine_li_fixed", "fpt_svd")


@dataclass(frozen=True)
class ControllerConfig:
    """Everything any law needs; ``make_law`` picks what the chosen law uses."""

    law: str = "slotine_li"
    estimate: PlantParams = field(default_factory=PlantParams)
    variant: str = "paper"
    slotine_li: SlotineLiGains = field(default_factory=SlotineLiGains)
    fpt_svd: FptSvdGains = field(default_factory=FptSvdGains)
    trajectory: NominalTrajectory = field(default_factory=NominalTrajectory)

    def validate(self) -> ControllerConfig:
        require_choice("law", self.law, LAWS)
        require_choice("model.variant", self.variant, MODELS)
        self.estimate.validate("model.")
        self.slotine_li.validate()
        self.fpt_svd.validate()
        self.trajectory.validate()
        return self


def make_law(config: ControllerConfig):
    config.validate()
    if config.law == "fpt_svd":
        return FptSvd(FptSvdConfig(config.estimate, config.fpt_svd, config.trajectory))
    return SlotineLi(SlotineLiConfig(config.estimate, config.slotine_li, config.trajectory,
                                     config.variant, adapt=config.law == "slotine_li"))
