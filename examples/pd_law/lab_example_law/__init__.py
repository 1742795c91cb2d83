"""A control law from a package of its own: the plug-in contract of pkg_controllers, followed
literally (docs/laws.md, "Writing a law"; a test installs this very package and runs it through the
graph). Here a PD law on the nominal trajectory.

Install it into the lab's .venv and select it:

    .venv/bin/pip install -e examples/pd_law
    scripts/run_experiment.sh --scenario exact --law pd_example --param controller:pd_example.kp:=500.0

Register it in the entry-point group ``pkg_controllers.laws`` (pyproject.toml beside this file):
the entry point's name is the ``law:=`` name and the prefix of the law's parameters.
"""

from dataclasses import dataclass

from pkg_controllers.law import LawOutput


@dataclass(frozen=True)
class PdConfig:
    """The law's parameters: each field (with its default) is the ROS parameter
    ``pd_example.<field>`` of controller_node. Floats, ints, bools, strings, or tuples of
    floats (given as lists)."""

    kp: float = 900.0  # [N·m/rad | N/m]
    kd: float = 60.0  # [N·m·s/rad | N·s/m]
    offset: tuple = (0.0, 0.0, 0.0)  # constant feedforward [N·m, N·m, N]

    def validate(self):
        """Optional: raise ValueError naming the field; the node refuses the value with this
        message (exit 2 at start-up, a refused set_param while running)."""
        if self.kp <= 0 or self.kd <= 0:
            raise ValueError(f"kp and kd must be > 0 (kp={self.kp}, kd={self.kd})")
        return self


class PdLaw:
    """What the law runner uses: ``Config``, the constructor, ``reset`` and ``update``. Also
    optional: ``name`` (default: the entry point's name) and ``observe_applied(effort)``
    (the drive the plant applied over the last period, before each update)."""

    Config = PdConfig

    def __init__(self, config, estimate, trajectory):
        """``config``: a PdConfig; ``estimate``: the controller's model (PlantParams: M, m1,
        m2, L1, L2, g); ``trajectory``: the nominal trajectory (``sample(t)`` -> q^N, q̇^N,
        q̈^N). The keywords ``variant`` and ``effort_limit`` are passed when accepted."""
        self.config, self.trajectory = config, trajectory

    def reset(self, t, q, qd):
        """Start, or restart, from the measured state at time t [s] (also after a law switch
        or a stamp that went back)."""

    def update(self, t, dt, q, qd):
        """The command for the state (q, q̇) measured at t [s]; dt = t_n - t_{n-1} [s]. Time
        and period are arguments: never read a clock here."""
        qn, qdn, qddn = self.trajectory.sample(t)
        c = self.config
        effort = tuple(c.offset[i] - c.kp * (q[i] - qn[i]) - c.kd * (qd[i] - qdn[i])
                       for i in range(3))
        return LawOutput(
            effort=effort,  # Q_n [N·m, N·m, N], saturated by the runner to effort_limit
            q_nominal=qn,  # q^N(t_n), published on /controller/reference
            qd_nominal=qdn,  # q̇^N(t_n)
            qdd_demand=qddn,  # the acceleration the law asked for
            internals={"kp": c.kp},  # name -> float, on /controller/internals
        )
