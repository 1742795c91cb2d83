"""A law from another package: PD on the nominal trajectory, with gravity left to the
integrator-free feedback. It follows the contract of pkg_controllers.laws (README)."""

from dataclasses import dataclass

from pkg_controllers.law import LawOutput


@dataclass(frozen=True)
class PdConfig:
    kp: float = 900.0  # [N·m/rad | N/m]
    kd: float = 60.0  # [N·m·s/rad | N·s/m]
    offset: tuple = (0.0, 0.0, 0.0)  # constant feedforward [N·m, N·m, N]

    def validate(self):
        if self.kp <= 0 or self.kd <= 0:
            raise ValueError(f"kp and kd must be > 0 (kp={self.kp}, kd={self.kd})")
        return self


class PdLaw:
    name = "pd_example"
    Config = PdConfig

    def __init__(self, config, estimate, trajectory):
        self.config, self.trajectory = config, trajectory

    def reset(self, t, q, qd):
        pass

    def update(self, t, dt, q, qd):
        qn, qdn, qddn = self.trajectory.sample(t)
        c = self.config
        effort = tuple(c.offset[i] - c.kp * (q[i] - qn[i]) - c.kd * (qd[i] - qdn[i])
                       for i in range(3))
        return LawOutput(effort, qn, qdn, qddn, {"kp": c.kp})
