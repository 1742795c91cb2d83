"""The registry of laws (name -> constructor) and the controller's parameters -> a config."""

from __future__ import annotations

from dataclasses import dataclass, field

from pkg_common.validation import ParameterError, require_choice, require_positive
from pkg_plant.params import MODELS, PlantParams

from .fpt_svd import FptSvd, FptSvdConfig, FptSvdGains
from .slotine_li import SlotineLi, SlotineLiConfig, SlotineLiGains
from .trajectory import NominalTrajectory

LAWS = ("slotine_li", "slotine_li_fixed", "fpt_svd")
# parameter name under <law>. -> dataclass field (Λ is 'lambda' for users, 'Lambda' in code)
SL_FIELDS = {"kd": "kd", "lambda": "Lambda", "gamma": "gamma"}
FPT_FIELDS = {("lambda" if f == "Lambda" else f): f for f in FptSvdGains.__dataclass_fields__
              if f != "effort_limit"}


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


def _param(value):
    return list(value) if isinstance(value, tuple) else value


def _tuple(value):
    return tuple(value) if isinstance(value, (list, tuple)) else value


def defaults() -> dict:
    """The controller node's parameters and their defaults."""
    values = {"law": "slotine_li", "model.variant": "paper", "effort_limit": 1.0e5,
              "nominal_dt": 0.001}
    exact = PlantParams()
    values |= {f"model.{k}": getattr(exact, k) for k in PlantParams.__dataclass_fields__}
    sl, fpt, traj = SlotineLiGains(), FptSvdGains(), NominalTrajectory()
    values |= {f"slotine_li.{p}": _param(getattr(sl, f)) for p, f in SL_FIELDS.items()}
    values |= {f"fpt_svd.{p}": _param(getattr(fpt, f)) for p, f in FPT_FIELDS.items()}
    values |= {f"trajectory.{k}": list(getattr(traj, k))
               for k in NominalTrajectory.__dataclass_fields__}
    return values


def configure(values: dict) -> ControllerConfig:
    """Parameter values -> a validated ControllerConfig; raises ParameterError."""
    require_positive("effort_limit", values["effort_limit"])
    require_positive("nominal_dt", values["nominal_dt"])
    try:
        config = ControllerConfig(
            law=values["law"],
            estimate=PlantParams(**{k: values[f"model.{k}"]
                                    for k in PlantParams.__dataclass_fields__}),
            variant=values["model.variant"],
            slotine_li=SlotineLiGains(**{f: _tuple(values[f"slotine_li.{p}"])
                                         for p, f in SL_FIELDS.items()}),
            fpt_svd=FptSvdGains(effort_limit=values["effort_limit"],
                                **{f: values[f"fpt_svd.{p}"] for p, f in FPT_FIELDS.items()}),
            trajectory=NominalTrajectory(**{k: _tuple(values[f"trajectory.{k}"])
                                            for k in NominalTrajectory.__dataclass_fields__}),
        )
    except TypeError as err:
        raise ParameterError("controller", values, str(err)) from None
    return config.validate()
