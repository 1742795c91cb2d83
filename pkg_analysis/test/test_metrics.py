"""Metrics against values computed by hand on synthetic signals."""

import numpy as np
import pytest

from pkg_analysis import metrics


def test_constant_error_integrals():
    t = np.linspace(0.0, 2.0, 2001)
    e = np.full((len(t), 1), -0.5)
    m = metrics.tracking(t, e)
    assert m["rms"][0] == pytest.approx(0.5) and m["mean"][0] == pytest.approx(-0.5)
    assert m["max_abs"][0] == 0.5
    assert m["iae"][0] == pytest.approx(1.0)  # 0.5 * 2
    assert m["ise"][0] == pytest.approx(0.5)  # 0.25 * 2
    assert m["itae"][0] == pytest.approx(1.0)  # 0.5 * 2² / 2


def test_sine_error_has_no_bias():
    t = np.linspace(0.0, 4 * np.pi, 40001)
    m = metrics.tracking(t, np.sin(t)[:, None])
    assert m["rms"][0] == pytest.approx(1 / np.sqrt(2), rel=1e-4)
    assert abs(m["mean"][0]) < 1e-4
    assert m["iae"][0] == pytest.approx(8.0, rel=1e-6)  # 4 half-waves of area 2


def test_effort_total_variation_counts_chattering():
    q = np.array([[0.0], [1.0], [-1.0], [-1.0], [2.0]])
    m = metrics.effort(q)
    assert m["total_variation"][0] == 1 + 2 + 0 + 3
    assert m["rms"][0] == pytest.approx(np.sqrt((0 + 1 + 1 + 1 + 4) / 5))


def test_parameter_range_and_time_below_zero():
    t = np.arange(10) * 0.5
    p = np.array([1.0, 0.5, -0.5, -1.0, -0.2, 0.3, 2.0, 1.0, -0.1, 0.0])
    m = metrics.parameter(t, p)
    assert (m["min"], m["max"], m["final"]) == (-1.0, 2.0, 0.0)
    assert m["time_below_zero"] == pytest.approx(4 * 0.5)


def test_friction_work_of_viscous_friction():
    """F = c v at constant v for T seconds: work c v² T."""
    t = np.linspace(0, 3.0, 301)
    v = np.full((301, 1), 2.0)
    assert metrics.friction_work(t, 1.5 * v, v)[0] == pytest.approx(1.5 * 4 * 3.0)


def test_settled_window_figures_by_hand():
    """Error 1.0 before t = 5 s and 0.1 after; commands that step once before and once after:
    the settled figures see only t >= 5 s."""
    from types import SimpleNamespace

    t = np.arange(0, 10000) * 1e-3
    error = np.where(t[:, None] < 5.0, 1.0, 0.1) * np.ones((1, 3))
    effort = np.zeros((len(t), 3))
    effort[t >= 2.0] = 4.0  # a jump of 4 inside the transient
    effort[t >= 7.0] = 5.0  # a jump of 1 in the settled window
    run = SimpleNamespace(name="r", law="x", t=t, error=error, effort=effort, truncated=False,
                          friction=np.full((len(t), 3), np.nan), qd=np.zeros((len(t), 3)),
                          internals={})
    s = metrics.summarize(run)
    assert s["settled_from_s"] == 5.0
    assert s["e_rms_settled.pendulum_1"] == pytest.approx(0.1)
    assert s["e_rms.pendulum_1"] == pytest.approx(np.sqrt((0.5 * 1.0 + 0.5 * 0.01)))
    assert s["Q_total_variation_settled.cart"] == 1.0
    assert s["Q_total_variation.cart"] == 5.0
    short = metrics.summarize(SimpleNamespace(**{**run.__dict__, "t": t / 5}))
    assert short["settled_from_s"] == pytest.approx(t[-1] / 10)  # a 2 s run: its last half
