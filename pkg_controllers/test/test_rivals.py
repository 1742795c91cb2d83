"""The rivals: RFPT and the robust Slotine-Li variants, against independent facts; every
registered law through the bad-input checks; a law from another package through the graph."""

import math
import os
import subprocess
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from pkg_controllers.closed_loop import run_closed_loop
from pkg_controllers.laws import ControllerConfig, law_names, make_law
from pkg_controllers.rfpt import RfptGains, rfpt_step
from pkg_controllers.robust_slotine_li import DeadzoneGains, ProjectionGains
from pkg_plant.params import ROUGH_MODEL, PlantConfig, PlantParams
from pkg_plant.stepper import PlantState, PlantStepper
from rostest_util import run_module

from pkg_controllers import laws
from pkg_plant import model

ROOT = Path(__file__).resolve().parents[2]


def multisine(t):  # DESIGN's default disturbance
    return (90 * math.sin(2.1 * t), 120 * math.sin(1.7 * t + 1), 150 * math.sin(1.3 * t + 2))


@cache
def run(law, friction=False, disturbance=False, duration=20.0, others=()):
    config = ControllerConfig(law=law, estimate=ROUGH_MODEL, others=others)
    return run_closed_loop(PlantStepper(PlantConfig(friction_enabled=friction)),
                           make_law(config), PlantState.make((0.6, -0.4, 0.0)), duration,
                           disturbance=multisine if disturbance else None)


def p_hat(r):
    return np.stack([r.internals[f"p_hat_{k}"] for k in (1, 2, 3)], axis=1)


def settled_rms(r):
    return np.sqrt(np.mean(r.tracking_error()[r.t >= 5.0] ** 2, axis=0))


@pytest.mark.parametrize("law", ["slotine_li_sigma", "slotine_li_emod"])
def test_leakage_keeps_p_hat_bounded_where_plain_slotine_li_drifts(law):
    plain = p_hat(run("slotine_li", True, True))
    robust = p_hat(run(law, True, True))
    start = np.array(model.parameter_vector(ROUGH_MODEL))
    drift_plain = np.abs(plain - start).max(axis=0)
    drift_robust = np.abs(robust - start).max(axis=0)
    print(f"{law}: max |p̂ - p̂0| {drift_robust}, plain Slotine-Li {drift_plain}")
    assert np.all(np.isfinite(robust)) and np.all(drift_robust[:2] < 0.35 * drift_plain[:2])
    if law == "slotine_li_sigma":  # leaks towards the (physical) model estimate
        assert robust[:, :2].min() > 0 and plain[:, :2].min() < 0


def masses(p):
    return np.stack([p[:, 0], p[:, 1], p[:, 2] - p[:, 0] - p[:, 1]], axis=1)  # m1, m2, M


def test_projection_never_leaves_its_box_and_is_plain_inside_it():
    box = ProjectionGains()
    m = masses(p_hat(run("slotine_li_projection", True, True)))
    assert np.all(m >= np.array(box.p_min) - 1e-12) and np.all(m <= np.array(box.p_max))
    assert masses(p_hat(run("slotine_li", True, True))).min() < 0  # plain leaves it
    assert m.min() == pytest.approx(0.1)  # the projection did press against the bound
    exact = ControllerConfig(law="slotine_li_projection")  # started on the true masses
    inside = run_closed_loop(PlantStepper(PlantConfig()), make_law(exact),
                             PlantState.make((0.6, -0.4, 0.0)), 10.0)
    plain = run_closed_loop(PlantStepper(PlantConfig()), make_law(
        ControllerConfig(law="slotine_li")), PlantState.make((0.6, -0.4, 0.0)), 10.0)
    assert masses(p_hat(plain)).min() > 0.1  # plain stays inside the box here
    assert np.array_equal(inside.effort, plain.effort)  # so they are equal, bit for bit


def test_dead_zone_freezes_p_hat_below_e0():
    frozen = (("slotine_li_deadzone", DeadzoneGains(e0=1e9)),)
    r = p_hat(run("slotine_li_deadzone", True, False, 2.0, frozen))
    assert np.all(r == np.array(model.parameter_vector(ROUGH_MODEL)))
    moving = p_hat(run("slotine_li_deadzone", True, False, 2.0))
    assert np.ptp(moving[:, 0]) > 0.1  # above e0 it adapts


@pytest.mark.parametrize("slope, offset", [(0.5, 3.0), (1.7, -2.0), (0.05, 0.0)])
def test_rfpt_converges_to_the_fixed_point_of_a_scalar_map(slope, offset):
    """f(x) = a x + b, desired x^d: the fixed point is x* = (x^d - b) / a. With B = -1 the
    iteration contracts when 0 < A K a < 2, and it does not when A K a > 2."""
    target = 4.0
    gains = RfptGains(K=1000.0, A=1.0 / (1000.0 * slope))  # A K a = 1
    x = (0.0,)
    for _ in range(200):
        x = rfpt_step(x, (slope * x[0] + offset - target,), gains)
    assert x[0] == pytest.approx((target - offset) / slope, abs=1e-6)
    wild = RfptGains(K=1000.0, A=2.6 / (1000.0 * slope))  # A K a = 2.6: outside
    y = (0.0,)
    for _ in range(200):
        y = rfpt_step(y, (slope * y[0] + offset - target,), wild)
    assert abs(slope * y[0] + offset - target) > 1e-2


def test_rfpt_tracks_the_imprecise_plant_and_its_contraction_bound_is_where_the_theory_says():
    r = run("rfpt")
    assert np.all(settled_rms(r)[:2] < 1e-4) and not r.internals["out_of_region"].any()
    trajectory = laws.NominalTrajectory()
    top = max(np.linalg.eigvals(10 * np.linalg.inv(model.inertia(trajectory.sample(t)[0],
                                                                  PlantParams()))).real.max()
              for t in np.linspace(0, 20, 401))
    limit = 2.0 / top  # A K < 2 / λ_max along the trajectory
    for ak, tracks in ((0.9 * limit, True), (1.45 * limit, False)):
        gains = (("rfpt", RfptGains(K=5000.0, A=ak / 5000.0)),)
        rms = settled_rms(run("rfpt", False, False, 10.0, gains))[:2]
        assert bool(np.all(rms < 1e-3)) == tracks, (ak, limit, rms)


def test_every_registered_law_runs_a_second_and_stays_finite():
    for name in law_names():
        r = run(name, True, True, 1.0)
        assert np.all(np.isfinite(r.effort)) and r.failure is None, name


@pytest.mark.parametrize("arg, text", [
    ("rfpt.B:=0.5", "'rfpt.B'"), ("rfpt.K:=-1", "'rfpt.K'"),
    ("slotine_li_sigma.sigma:=-1", "'slotine_li_sigma.sigma'"),
    ("slotine_li_deadzone.ramp:=0", "'slotine_li_deadzone.ramp'"),
    ("slotine_li_projection.p_min:=[1.0,1.0]", "'slotine_li_projection.p_min'"),
])
def test_bad_parameters_of_the_new_laws_exit_2(ros_domain, arg, text):
    proc = run_module("pkg_controllers.controller_node", "-p", arg, timeout=60)
    assert proc.returncode == 2 and text in proc.stderr and "Traceback" not in proc.stderr


@pytest.fixture(scope="module")
def example_law(tmp_path_factory):
    """The plug-in example of examples/pd_law (the README's contract, followed literally: no
    ``name`` attribute), installed into a folder of its own."""
    target = tmp_path_factory.mktemp("site")
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                    "--no-build-isolation", "--disable-pip-version-check", "--target",
                    str(target), str(ROOT / "examples" / "pd_law")], check=True,
                   capture_output=True, timeout=300)
    sys.path.insert(0, str(target))
    laws.registry.cache_clear()
    yield target
    sys.path.remove(str(target))
    laws.registry.cache_clear()


def test_a_law_from_another_package_runs_in_process_and_through_the_graph(example_law,
                                                                          ros_context,
                                                                          tmp_path):
    """law:=pd_example selects it in the in-process loop and in controller_node alike; the
    lockstep graph (plant, controller, recorder) equals the in-process loop bit for bit."""
    from pkg_mcap.reader import read_bag
    from rostest_util import record_lockstep_run

    assert "pd_example" in law_names()
    oracle = run_closed_loop(PlantStepper(PlantConfig()), make_law(
        ControllerConfig(law="pd_example", estimate=ROUGH_MODEL)),
        PlantState.make((0.6, -0.4, 0.0)), 0.3)
    record_lockstep_run(ros_context, tmp_path / "bag", law="pd_example", duration=0.3)
    bag = read_bag(tmp_path / "bag")
    assert np.array_equal(bag["/joint_states"].field("position"), oracle.q)
    assert np.array_equal(bag["/joint_commands"].field("effort"), oracle.effort)
    assert bag["/controller/internals"].names[0] == "law_pd_example"
    env = {"PYTHONPATH": os.pathsep.join([str(example_law), os.environ.get("PYTHONPATH",
                                                                          "")])}
    bad = run_module("pkg_controllers.controller_node", "-p", "law:=pd_example",
                     "-p", "pd_example.kp:=-3", env=env, timeout=60)
    assert bad.returncode == 2 and "kp and kd must be > 0" in bad.stderr, bad.stderr
    assert "parameter 'pd_example.kp' = -3.0" in bad.stderr, bad.stderr  # not the config
    assert "Traceback" not in bad.stderr
