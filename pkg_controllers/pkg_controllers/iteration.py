"""What the fixed-point laws (FPT/SVD, RFPT) carry from one step to the next, and the rules
that change it, once: the class of each law and the compiled loop both call these.

- a (re)start: :func:`iteration_start`;
- the drive the plant applied (``observe_applied``): :func:`observed`. Where it differs from
  the law's last command (held, clipped, delayed), the iteration continues from the x that the
  affine model Q = gain·x + offset maps it to, so that the response it measures next is the
  response to what acted;
- a step taken: :func:`stepped`.
"""

from __future__ import annotations

from typing import NamedTuple

from pkg_common.jit import compiled

ZERO3 = (0.0, 0.0, 0.0)


class IterationState(NamedTuple):
    """The state between steps; :func:`iteration_start` after a (re)start."""

    integral: tuple  # ∫(q - q^N) dt of (16) [rad·s | m·s]
    has_prev: bool  # a q̇ was seen since the (re)start, so a response can be measured
    prev_qd: tuple  # that q̇, q̇_{n-1} [rad/s | m/s]
    has_x: bool  # the iteration has an x (a step taken, or a switch's seed)
    x: tuple  # x_{n-1}, the deformed input [rad/s² | m/s²]
    last_effort: tuple  # Q_{n-1}, the law's last command [N·m | N]
    step_index: int  # n, steps since the (re)start (FPT/SVD's K_n)
    has_buffer: bool  # FPT/SVD's α buffer has started
    buffer: float  # FPT/SVD's buf_{n-1}


@compiled
def iteration_start() -> IterationState:
    """The state at a (re)start: nothing seen, no x, the α buffer not started."""
    return IterationState(ZERO3, False, ZERO3, False, ZERO3, ZERO3, 0, False, 0.0)


@compiled
def input_kernel(effort, gain: float, offset: float):
    """x = (Q - offset) / gain per axle: the x the affine model maps the drive Q to."""
    return (effort[0] - offset) / gain, (effort[1] - offset) / gain, (effort[2] - offset) / gain


def input_for(effort, gains) -> tuple:
    """:func:`input_kernel` for any sequence of three numbers and gains with ``model_gain``
    and ``model_offset`` (FptSvdGains, RfptGains)."""
    return input_kernel((float(effort[0]), float(effort[1]), float(effort[2])),
                        float(gains.model_gain), float(gains.model_offset))


@compiled
def observed(state: IterationState, applied, gain: float, offset: float) -> IterationState:
    """``observe_applied``: the state once the law hears the drive that acted."""
    if state.has_x and applied != state.last_effort:  # numba has no _replace
        s = state
        return IterationState(s.integral, s.has_prev, s.prev_qd, s.has_x,
                              input_kernel(applied, gain, offset), s.last_effort, s.step_index,
                              s.has_buffer, s.buffer)
    return state


@compiled(inline=True)
def stepped(state: IterationState, integral, qd, x, effort, buffer: float) -> IterationState:
    """The state after a step at q̇ that sent ``effort`` from ``x``; ``buffer``: FPT/SVD's
    buf_n, kept from the first measured response on."""
    return IterationState(integral, True, qd, True, x, effort, state.step_index + 1,
                          state.has_buffer or state.has_prev,
                          buffer if state.has_prev else state.buffer)


def seeded(state: IterationState, effort, previous_qd, gains) -> IterationState:
    """Taking over from another law (a bumpless switch): continue from the x that the affine
    model maps its last command to, and measure the first response against the previous
    state's q̇, as if this law had sent that command."""
    last = (float(effort[0]), float(effort[1]), float(effort[2]))
    has_prev = previous_qd is not None
    return state._replace(x=input_for(last, gains), has_x=True, last_effort=last,
                          has_prev=has_prev,
                          prev_qd=tuple(map(float, previous_qd)) if has_prev else ZERO3)
