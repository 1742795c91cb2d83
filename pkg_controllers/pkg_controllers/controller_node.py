"""controller_node: answers every /joint_states with one /joint_commands of the same stamp.

A thin adapter around the laws of :mod:`pkg_controllers.laws`. ``law`` picks the law at start;
setting any parameter on the running node (``law`` included) is validated at once and takes
effect at the next state, the (new) law restarting from the current state.
"""

from __future__ import annotations

import math

from pkg_plant.params import JOINT_NAMES, ParameterError, PlantParams, require_positive
from pkg_plant.ros_io import (
    EXIT_OK,
    accept,
    check_joint_message,
    declare,
    graph_qos,
    joint_state,
    refuse,
    run_node,
    stamp_to_ns,
)
from pkg_plant.stepper import saturate
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState

from .fpt_svd import FptSvdGains
from .laws import ControllerConfig, make_law
from .slotine_li import SlotineLiGains
from .trajectory import NominalTrajectory

SL_FIELDS = {"kd": "kd", "lambda": "lam", "gamma": "gamma"}
FPT_FIELDS = {name: name for name in FptSvdGains.__dataclass_fields__} | {"lambda": "lam"}
FPT_FIELDS.pop("lam")
FPT_FIELDS.pop("effort_limit")


def defaults() -> dict:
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


def _param(value):
    return list(value) if isinstance(value, tuple) else value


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


def _tuple(value):
    return tuple(value) if isinstance(value, (list, tuple)) else value


class ControllerNode(Node):
    NODE_NAME = "controller"

    def __init__(self, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        self._values = declare(self, defaults())
        self.config = configure(self._values)
        self.law = make_law(self.config)
        self._pending = None  # a new config, applied at the next state
        self._needs_reset = True
        self._last = None  # (stamp_ns, command message) of the last answer
        self.counts = {"answered": 0, "refused": 0, "repeated": 0, "out_of_region": 0}
        self.add_on_set_parameters_callback(self._on_set_parameters)
        qos = graph_qos()
        out_qos = graph_qos(transient_local=True)  # a late recorder still gets them
        self.pub_command = self.create_publisher(JointState, "/joint_commands", out_qos)
        self.pub_reference = self.create_publisher(JointState, "/controller/reference", out_qos)
        self.pub_internals = self.create_publisher(JointState, "/controller/internals", out_qos)
        self.create_subscription(JointState, "/joint_states", self._on_state, qos)
        e = self.config.estimate
        self.get_logger().info(
            f"controller: law={self.law.name}, model estimate M={e.M}, m1={e.m1}, m2={e.m2} "
            f"(the paper's plant: M=5, m1=6, m2=4), variant={self.config.variant}")

    def _on_set_parameters(self, params):
        values = dict(self._values)
        values.update({p.name: p.value for p in params})
        try:
            config = configure(values)
        except ParameterError as err:
            return refuse(str(err))
        self._values, self._pending = values, config
        return accept()

    def _on_state(self, msg: JointState) -> None:
        (values, reason) = check_joint_message(msg, ("position", "velocity"))
        if reason is not None:
            self.counts["refused"] += 1
            self.get_logger().warn(f"no command for a /joint_states message "
                                   f"({self.counts['refused']} refused): {reason}",
                                   throttle_duration_sec=1.0)
            return
        stamp = stamp_to_ns(msg.header.stamp)
        if self._last is not None and stamp == self._last[0]:
            self.counts["repeated"] += 1  # the plant re-sent a state: answer it again, as is
            self.pub_command.publish(self._last[1])
            return
        q, qd = values
        t = stamp / 1e9
        if self._pending is not None:
            old = self.law.name
            self.config, self._pending = self._pending, None
            self.law = make_law(self.config)
            self._needs_reset = True
            self.get_logger().info(f"controller: {old} -> {self.law.name} at t={t:.3f} s")
        if self._needs_reset or self._last is None:
            self.law.reset(t, q, qd)
            self._needs_reset = False
            dt = self._values["nominal_dt"]
        else:
            dt = (stamp - self._last[0]) / 1e9
        if dt <= 0:
            self.get_logger().warn(f"state stamp went back in time ({stamp} ns); restarting the"
                                   " law", throttle_duration_sec=1.0)
            self.law.reset(t, q, qd)
            dt = self._values["nominal_dt"]
        out = self.law.update(t, dt, q, qd)
        effort, _ = saturate(out.effort, self._values["effort_limit"])
        if not all(math.isfinite(v) for v in effort):
            self.get_logger().error(f"law {self.law.name} gave a non-finite command at t={t} s;"
                                    " sending zeros and restarting it")
            effort = (0.0, 0.0, 0.0)
            self._needs_reset = True
        if out.internals.get("out_of_region"):
            self.counts["out_of_region"] += 1
            self.get_logger().warn(f"fpt_svd left its region of convergence at t={t:.3f} s "
                                   f"({self.counts['out_of_region']} steps so far); iteration "
                                   "restarted, command clipped", throttle_duration_sec=1.0)
        command = joint_state(stamp, JOINT_NAMES, (), (), effort)
        self.pub_command.publish(command)
        self._last = (stamp, command)
        self.counts["answered"] += 1
        self.pub_reference.publish(joint_state(stamp, JOINT_NAMES, out.q_nominal,
                                               out.qd_nominal, out.qdd_demand))
        names = ["law_" + self.law.name, *out.internals]
        self.pub_internals.publish(joint_state(stamp, names, [1.0, *out.internals.values()]))

    def shutdown_hook(self) -> None:
        for pub in (self.pub_command, self.pub_reference, self.pub_internals):
            pub.wait_for_all_acked(Duration(seconds=2))  # the recorder has them all
        self.get_logger().info(f"controller: {self.counts}")


def main(args=None):
    raise SystemExit(run_node(ControllerNode, args) or EXIT_OK)


if __name__ == "__main__":
    main()
