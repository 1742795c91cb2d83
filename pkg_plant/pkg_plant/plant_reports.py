"""What the plant node says about its run, from its parts' state: the start gate's answer,
the realtime inputs' outage lines and the status file's record. No rclpy: the node passes in
its sources (:class:`pkg_common.sources.SingleSource`) and its subscriber count."""

from __future__ import annotations

from pkg_common.names import DISTURBANCE, JOINT_COMMANDS, JOINT_STATES


def start_gate(settings, sources, state_subscribers: int, command_source,
               disturbance_source) -> tuple[str | None, str | None]:
    """(what the start still waits for, or None; why the run cannot start, or None)."""
    for source in sources:
        if source.publisher_count() > 1:
            return "a single publisher per input", (
                f"{source.publisher_count()} publishers on {source.topic} before the start: "
                f"{source.describe_publishers()}; the plant accepts one (another graph or a "
                "stranger in this ROS_DOMAIN_ID?)")
    need = settings.min_subscribers
    if state_subscribers < need:
        return f"{need} subscriber(s) on {JOINT_STATES}", None
    # Both modes: a realtime run that started before the command path had matched began
    # with an outage (0.21 s of silence in a no-fault FPT/SVD run).
    if need > 0:
        if command_source.publisher_count() < 1:
            return f"a publisher on {JOINT_COMMANDS}", None
        if disturbance_source is not None and disturbance_source.publisher_count() < 1:
            return f"a publisher on {DISTURBANCE}", None
    return None, None


def first_missing(plant) -> list[str]:
    """Realtime: the inputs that have not yet answered the first state."""
    missing = [] if plant.command is not None else [JOINT_COMMANDS]
    if plant.settings.use_disturbance and plant.disturbance is None:
        missing.append(DISTURBANCE)
    return missing


def unanswered_first_state(plant) -> str:
    return (f"no answer to the first state within start_timeout="
            f"{plant.settings.start_timeout} s: waiting for {' and '.join(first_missing(plant))}")


def lockstep_timeout(plant) -> str:
    s = plant.settings
    return (f"no {' and '.join(plant.missing())} stamped t={plant.step * s.dt:.3f} s for step "
            f"{plant.step} within command_timeout={s.input_timeout} s")


def outage_line(event, settings, sources) -> str:
    """A realtime input's outage event as the log line, naming who should have sent it."""
    line = event.describe(settings.input_timeout, settings.outage_limit)
    if event.kind != "end":
        source = next((src for src in sources if src.topic == event.topic), None)
        if source is not None:
            line += f" [publisher: {source.describe_publishers() or 'none'}]"
    if event.kind == "start":
        line += f"; {event.topic} " + ("dropped" if event.topic == DISTURBANCE else
                                        f"answered with stale_action={settings.stale_action}")
    return line


def status_record(code: int, message: str | None, wall_s: float, plant, sources, periods,
                  watch) -> dict:
    """The run's figures for run_experiment's verdict and report (the ``status_file``)."""
    s = plant.settings
    status = {"node": "plant", "code": code, "failure": message, "sync": s.sync,
              "steps": plant.step, "wall_s": round(wall_s, 3), "counts": dict(plant.counts),
              "refused_by_topic": {src.topic: src.chain.refused for src in sources},
              "strangers": [x for src in sources for x in src.strangers]}
    if s.sync == "realtime":
        status["realtime"] = periods.quality(plant.step, plant.counts["stale"])
        status["inputs"] = plant.quality()
        status["own_stalls"] = periods.stalls
    else:
        status["slow_inputs"] = watch.slow_inputs
        status["own_stalls"] = watch.own_stalls
    return status
