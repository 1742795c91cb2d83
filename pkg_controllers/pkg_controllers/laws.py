"""The registry of laws and the controller's parameters -> a config.

Laws are found through the entry-point group ``pkg_controllers.laws`` (``NAME =
"module:LawClass"``), the built-in ones too (setup.py), so that a law from any installed
package is selected with ``law:=NAME`` in controller_node and in the in-process loop alike.
The contract (docs/laws.md, "Writing a law"; examples/pd_law):

- ``LawClass.Config`` is a frozen dataclass whose fields, all with defaults, become the
  parameters ``NAME.<field>`` (a field with ``metadata={"param": "x"}`` is the parameter
  ``NAME.x``; ``"param": None`` keeps it out). Its ``validate()``, when it has one, raises
  ``ValueError`` with a message; the node refuses the value with it.
- ``LawClass(config, estimate, trajectory)`` gets that config, the controller's ``model.*``
  estimate (PlantParams) and the nominal trajectory; it may also accept the keywords
  ``variant`` (``model.variant``) and ``effort_limit``. It returns an object with
  ``reset(t, q, qd)`` and ``update(t, dt, q, qd) -> LawOutput``, and optionally
  ``observe_applied(effort)`` (the drive the plant applied, before each update).
- ``LawClass.prefix`` (optional) shares another law's parameters (``slotine_li_fixed`` uses
  ``slotine_li.*``).
"""

from __future__ import annotations

import dataclasses
import inspect
from dataclasses import dataclass, field
from functools import cache
from importlib.metadata import entry_points

from pkg_common.validation import (
    ParameterError,
    check_fifo_priority,
    require_choice,
    require_nonnegative,
    require_positive,
    require_range,
)
from pkg_plant.params import MODELS, PlantParams

from .fpt_svd import FptSvdGains
from .live_changes import parse_schedule
from .slotine_li import SlotineLiGains
from .trajectory import NominalTrajectory

GROUP = "pkg_controllers.laws"
BUILTIN = ("slotine_li", "slotine_li_fixed", "fpt_svd", "rfpt", "slotine_li_sigma",
           "slotine_li_emod", "slotine_li_deadzone", "slotine_li_projection")


@dataclass(frozen=True)
class LawSpec:
    name: str  # law:= value
    cls: type
    prefix: str  # parameters are <prefix>.<param>
    params: tuple  # (parameter name, field name, default)


def _params(config_cls) -> tuple:
    out = []
    for f in dataclasses.fields(config_cls):
        param = f.metadata.get("param", f.name) if f.metadata else f.name
        if param is None:
            continue
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            raise TypeError(f"{config_cls.__name__}.{f.name} has no default")
        out.append((param, f.name, list(default) if isinstance(default, tuple) else default))
    return tuple(out)


@cache
def registry() -> dict:
    """name -> LawSpec of every law installed in the entry-point group."""
    found = {}
    for ep in entry_points(group=GROUP):
        cls = ep.load()
        found[ep.name] = LawSpec(ep.name, cls, getattr(cls, "prefix", ep.name),
                                 _params(cls.Config))
    return found


def law_names() -> tuple:
    names = registry()
    return tuple([n for n in BUILTIN if n in names] + sorted(set(names) - set(BUILTIN)))


LAWS = BUILTIN  # the built-in names; law_names() adds those of other packages


@dataclass(frozen=True)
class ControllerConfig:
    """Everything any law needs; ``make_law`` picks what the chosen law uses. ``slotine_li``
    and ``fpt_svd`` are the paper's laws' gains; ``others`` holds (prefix, config) of the
    rest (their defaults when absent)."""

    law: str = "slotine_li"
    estimate: PlantParams = field(default_factory=PlantParams)
    variant: str = "paper"
    slotine_li: SlotineLiGains = field(default_factory=SlotineLiGains)
    fpt_svd: FptSvdGains = field(default_factory=FptSvdGains)
    trajectory: NominalTrajectory = field(default_factory=NominalTrajectory)
    others: tuple = ()
    effort_limit: float = 1.0e5

    def config_for(self, spec: LawSpec):
        if spec.prefix == "slotine_li":
            return self.slotine_li
        if spec.prefix == "fpt_svd":
            return self.fpt_svd
        return dict(self.others).get(spec.prefix) or spec.cls.Config()

    def validate(self) -> ControllerConfig:
        require_choice("law", self.law, law_names())
        require_choice("model.variant", self.variant, MODELS)
        self.estimate.validate("model.")
        self.trajectory.validate()
        for prefix, spec in _prefixes().items():  # every law's, not only the chosen one's
            _validate(self.config_for(spec), prefix)
        return self


def _validate(config, prefix: str) -> None:
    check = getattr(config, "validate", None)
    if check is None:
        return
    try:
        check()
    except ParameterError:
        raise
    except ValueError as err:
        field_name = _culprit(config, str(err))
        name = f"{prefix}.{field_name}" if field_name else prefix
        value = getattr(config, field_name) if field_name else config
        raise ParameterError(name, value, str(err)) from None


def _culprit(config, message: str) -> str | None:
    """The field a config's ``validate()`` refused: of the fields set away from their
    defaults, the first the message names, else the first; None when none was set."""
    changed = []
    for f in dataclasses.fields(config):
        default = f.default if f.default is not dataclasses.MISSING else (
            f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
        if getattr(config, f.name) != default:
            changed.append(f.name)
    named = [f for f in changed if f in message]
    return (named or changed or [None])[0]


def make_law(config: ControllerConfig):
    config.validate()
    spec = registry()[config.law]
    context = {"variant": config.variant, "effort_limit": config.effort_limit}
    accepted = inspect.signature(spec.cls).parameters
    kwargs = {k: v for k, v in context.items() if k in accepted}
    law = spec.cls(config.config_for(spec), config.estimate, config.trajectory, **kwargs)
    if not isinstance(getattr(law, "name", None), str):
        law.name = spec.name  # the contract's name is the registered one when a law has none
    return law


def _tuple(value):
    return tuple(value) if isinstance(value, list) else value


def _prefixes() -> dict:
    """prefix -> LawSpec (the first law of each prefix)."""
    out = {}
    for name in law_names():
        spec = registry()[name]
        out.setdefault(spec.prefix, spec)
    return out


def defaults() -> dict:
    """The controller node's parameters and their defaults."""
    # max_error [rad | m]: a tracking error |q - q^N| beyond it on any axle fails the run
    # (0 = no check); the sweeps call a point diverged at the same 1 rad.
    # observe_applied: the law hears the drive the plant applied (FPT/SVD, RFPT continue their
    # iteration from it: a held, clipped or delayed command); false, its own commands only.
    # switch_blend [s]: after a law switch at run time both laws run and the command goes
    # from the old law's to the new one's over this long (0: at once); the new law is seeded
    # from the last command (pkg_controllers.law_runner)
    # repeat_changes: live changes to make at recorded stamps (pkg_controllers.live_changes;
    # run_experiment.sh --from-bag sets it from the bag's /controller/live_changes)
    # answer_newest: of the states queued when the node gets to them, answer only the newest
    # (the node's, not the law's: in realtime the others are too old to use; in lockstep only
    # one state is ever queued)
    values = {"law": "slotine_li", "model.variant": "paper", "effort_limit": 1.0e5,
              "nominal_dt": 0.001, "fifo_priority": 0, "max_error": 1.0, "status_file": "",
              "observe_applied": True, "switch_blend": 0.5, "answer_newest": True,
              "repeat_changes": ""}
    exact = PlantParams()
    values |= {f"model.{k}": getattr(exact, k) for k in PlantParams.__dataclass_fields__}
    for prefix, spec in _prefixes().items():
        values |= {f"{prefix}.{param}": default for param, _, default in spec.params}
    traj = NominalTrajectory()
    values |= {f"trajectory.{k}": list(getattr(traj, k))
               for k in NominalTrajectory.__dataclass_fields__}
    return values


def live_parameters() -> tuple:
    """The controller's parameters that may change while it runs: the law and every law's
    gains (the experiment's knobs; a change restarts the law bumplessly at the next state and
    is recorded with that state's stamp) and ``switch_blend``. The model estimate, the
    trajectory, the limits, the timing, the scheduling and the paths are the run's own."""
    gains = [f"{prefix}.{param}" for prefix, spec in _prefixes().items()
             for param, _, _ in spec.params]
    return ("law", "switch_blend", *gains)


def configure(values: dict) -> ControllerConfig:
    """Parameter values -> a validated ControllerConfig; raises ParameterError."""
    require_positive("effort_limit", values["effort_limit"])
    require_positive("nominal_dt", values["nominal_dt"])
    require_nonnegative("max_error", values.get("max_error", 0.0))
    require_range("switch_blend", values.get("switch_blend", 0.0), 0.0, 10.0, "s")
    check_fifo_priority(values.get("fifo_priority", 0))  # the node's, not the law's
    parse_schedule(values.get("repeat_changes", ""), live_parameters())
    configs = {}
    try:
        for prefix, spec in _prefixes().items():
            kwargs = {f: _tuple(values[f"{prefix}.{p}"]) for p, f, _ in spec.params}
            if prefix == "fpt_svd":
                kwargs["effort_limit"] = values["effort_limit"]
            configs[prefix] = spec.cls.Config(**kwargs)
        config = ControllerConfig(
            law=values["law"],
            estimate=PlantParams(**{k: values[f"model.{k}"]
                                    for k in PlantParams.__dataclass_fields__}),
            variant=values["model.variant"],
            slotine_li=configs.pop("slotine_li"), fpt_svd=configs.pop("fpt_svd"),
            trajectory=NominalTrajectory(**{k: _tuple(values[f"trajectory.{k}"])
                                            for k in NominalTrajectory.__dataclass_fields__}),
            others=tuple(configs.items()), effort_limit=values["effort_limit"])
    except TypeError as err:
        raise ParameterError("controller", values.get("law"), str(err)) from None
    return config.validate()
