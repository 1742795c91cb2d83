"""Disturbance profiles: pure functions of time t [s] -> (Q1, Q2, Q3) [N·m, N·m, N].

Every profile is zero outside its window start <= t < stop (stop = 0: no end). Randomness
(``noise``) comes only from the generator passed in, so a seed reproduces it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from pkg_common.jit import compiled
from pkg_common.validation import (
    ParameterError,
    require_choice,
    require_count,
    require_nonnegative,
    require_vector,
)

PROFILES = ("none", "sine", "multisine", "step", "chirp", "noise", "replay")
Profile = Callable[[float], tuple]

# DESIGN's default multisine: [90 sin(2.1t), 120 sin(1.7t+1), 150 sin(1.3t+2)]
DEFAULT_AMPLITUDE = (90.0, 120.0, 150.0)
DEFAULT_OMEGA = (2.1, 1.7, 1.3)
DEFAULT_PHASE = (0.0, 1.0, 2.0)
# Every step evaluates components x 3 sinusoids (noise) or k x 3 (multisine): bounded so that a
# step stays well inside a realtime period (components:=1000000 ran 690 steps in 58 s).
MAX_COMPONENTS = 1024
MAX_MULTISINE_TERMS = 256


@dataclass(frozen=True)
class DisturbanceConfig:
    profile: str = "multisine"
    amplitude: tuple = DEFAULT_AMPLITUDE  # per axle [N·m, N·m, N]; multisine: 3k values
    omega: tuple = DEFAULT_OMEGA  # [rad/s] per axle; multisine: 3k; chirp: start frequency
    phase: tuple = DEFAULT_PHASE  # [rad] per axle; multisine: 3k
    omega_end: tuple = (10.0, 10.0, 10.0)  # chirp: frequency at ``stop`` [rad/s]
    band: tuple = (0.1, 2.0)  # noise: pass band [Hz]
    components: int = 64  # noise: sinusoids in the band
    seed: int = 0  # noise
    start: float = 0.0  # [s]
    stop: float = 0.0  # [s]; 0 = no end
    bag: str = ""  # replay: a bag folder or .mcap with /disturbance

    def validate(self) -> DisturbanceConfig:
        require_choice("profile", self.profile, PROFILES)
        require_nonnegative("start", self.start)
        require_nonnegative("stop", self.stop)
        if self.stop and self.stop <= self.start:
            raise ParameterError("stop", self.stop, f"must be 0 or > start ({self.start})")
        k = len(self.amplitude) // 3 if self.profile == "multisine" else 1
        if self.profile == "multisine" and not (1 <= k <= MAX_MULTISINE_TERMS
                                                and len(self.amplitude) == 3 * k):
            raise ParameterError("amplitude", self.amplitude, "multisine: 3·k values, "
                                 f"1 <= k <= {MAX_MULTISINE_TERMS}")
        for name in ("amplitude", "omega", "phase"):
            require_vector(name, getattr(self, name), 3 * k)
        require_vector("omega_end", self.omega_end)
        low, high = require_vector("band", self.band, 2)
        if not 0 < low < high:
            raise ParameterError("band", self.band, "must be [low, high] Hz with 0 < low < high")
        require_count("components", self.components, MAX_COMPONENTS)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError("seed", self.seed, "must be an integer >= 0")
        if self.profile == "chirp" and not self.stop:
            raise ParameterError("stop", self.stop, "chirp needs a stop time (> start)")
        if self.profile == "replay" and not self.bag:
            raise ParameterError("bag", self.bag, "replay needs a bag folder or .mcap file")
        return self


def _windowed(config: DisturbanceConfig, f: Profile) -> Profile:
    start, stop = config.start, config.stop or math.inf

    def profile(t: float) -> tuple:
        return f(t) if start <= t < stop else (0.0, 0.0, 0.0)

    sines = getattr(f, "sines", None)  # one sinusoid per axle, or a constant: a table too
    if sines is not None:
        profile.table = lambda times_ns: sine_table(times_ns, *sines, float(start),
                                                    float(stop))
    return profile


@compiled
def sine_table(times_ns, amplitude, omega, phase, start: float, stop: float):
    """(N, 3): a_k sin(w_k t + p_k) at t = t_ns / 1e9 inside [start, stop), else 0 (the
    profile's own arithmetic, for the compiled in-process loop)."""
    out = np.zeros((times_ns.shape[0], 3))
    for i in range(times_ns.shape[0]):
        t = times_ns[i] / 1e9
        if start <= t < stop:
            for k in range(3):
                out[i, k] = amplitude[k] * math.sin(omega[k] * t + phase[k])
    return out


def _sines(amplitude, omega, phase) -> Profile:
    a, w, p = (np.reshape(np.asarray(v, dtype=float), (-1, 3)) for v in (amplitude, omega, phase))
    if len(a) == 1:  # one sinusoid per axle (sine, DESIGN's multisine): math.sin takes 0.4 µs
        (a1, a2, a3), (w1, w2, w3), (p1, p2, p3) = a[0].tolist(), w[0].tolist(), p[0].tolist()

        def one(t: float) -> tuple:  # against 6.9 µs for numpy's calls on (1, 3) arrays
            return (a1 * math.sin(w1 * t + p1), a2 * math.sin(w2 * t + p2),
                    a3 * math.sin(w3 * t + p3))

        one.sines = ((a1, a2, a3), (w1, w2, w3), (p1, p2, p3))
        return one

    def f(t: float) -> tuple:
        return tuple(float(v) for v in (a * np.sin(w * t + p)).sum(axis=0))

    return f


def _chirp(config: DisturbanceConfig) -> Profile:
    duration = config.stop - config.start
    a, w0, w1, p = (np.asarray(v, dtype=float) for v in
                    (config.amplitude, config.omega, config.omega_end, config.phase))

    def f(t: float) -> tuple:
        tau = t - config.start  # the frequency sweeps linearly from w0 to w1 over the window
        return tuple(float(v) for v in a * np.sin(p + w0 * tau + (w1 - w0) * tau**2 /
                                                  (2 * duration)))

    return f


def _noise(config: DisturbanceConfig, rng: np.random.Generator) -> Profile:
    """Band-limited noise: ``components`` sinusoids per axle with frequencies uniform in the
    band and random phases, scaled to an RMS of ``amplitude``."""
    low, high = config.band
    n = config.components
    freq = 2 * math.pi * rng.uniform(low, high, size=(n, 3))
    phase = rng.uniform(0, 2 * math.pi, size=(n, 3))
    scale = np.asarray(config.amplitude, dtype=float) * math.sqrt(2.0 / n)
    return _sines(scale * np.ones((n, 3)), freq, phase)


def make_profile(config: DisturbanceConfig, rng: np.random.Generator | None = None,
                 replay: Profile | None = None) -> Profile:
    """The profile of ``config``; ``rng`` for noise, ``replay`` for the replay profile."""
    config.validate()
    kind = config.profile
    if kind == "none":
        return lambda t: (0.0, 0.0, 0.0)
    if kind in ("sine", "multisine"):
        f = _sines(config.amplitude, config.omega, config.phase)
    elif kind == "step":
        amplitude = tuple(float(v) for v in config.amplitude)
        f = lambda t: amplitude  # noqa: E731
    elif kind == "chirp":
        f = _chirp(config)
    elif kind == "noise":
        f = _noise(config, rng if rng is not None else np.random.default_rng(config.seed))
    else:
        if replay is None:
            raise ParameterError("profile", kind, "replay needs the recorded disturbance")
        f = replay
    return _windowed(config, f)


SYNC_MODES = ("lockstep", "realtime")


def defaults() -> dict:
    """The disturbance node's parameters and their defaults."""
    c = DisturbanceConfig()
    values = {k: list(v) if isinstance(v, tuple) else v
              for k, v in ((k, getattr(c, k)) for k in DisturbanceConfig.__dataclass_fields__)}
    values["sync"] = "lockstep"
    return values


def configure(values: dict) -> DisturbanceConfig:
    """Parameter values -> a validated DisturbanceConfig; raises ParameterError."""
    require_choice("sync", values["sync"], SYNC_MODES)
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()
              if k in DisturbanceConfig.__dataclass_fields__}
    return DisturbanceConfig(**fields).validate()
