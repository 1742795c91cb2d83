"""The laws in closed loop with the pkg_plant stepper, 20 s, against the paper's claims."""

import math
from functools import cache

import numpy as np
import pytest
from pkg_controllers.closed_loop import run_closed_loop
from pkg_controllers.fpt_svd import FptSvdGains
from pkg_controllers.laws import ControllerConfig, make_law
from pkg_controllers.trajectory import NominalTrajectory
from pkg_plant.params import ROUGH_MODEL, PlantConfig, PlantParams
from pkg_plant.stepper import PlantState, PlantStepper

TRUE_P = (6.0, 4.0)


def multisine(t):  # DESIGN's default disturbance (Fig. 7 of the paper is of this kind)
    return (90 * math.sin(2.1 * t), 120 * math.sin(1.7 * t + 1), 150 * math.sin(1.3 * t + 2))


@cache
def run(law, estimate="rough", friction=False, disturbance=False, duration=20.0):
    est = ROUGH_MODEL if estimate == "rough" else PlantParams()
    stepper = PlantStepper(PlantConfig(friction_enabled=friction))
    return run_closed_loop(stepper, make_law(ControllerConfig(law=law, estimate=est)),
                           PlantState.make((0.6, -0.4, 0.0)), duration,
                           disturbance=multisine if disturbance else None)


def rms(x):
    return np.sqrt(np.mean(x**2, axis=0))


def settled(r, start=5.0):
    """The tracking error over the settled window t >= start (DESIGN: figures of merit)."""
    return r.tracking_error()[r.t >= start]


def total_variation(r, start=5.0):
    return np.abs(np.diff(r.effort[r.t >= start], axis=0)).sum(axis=0)


def test_trajectory_derivatives_are_consistent():
    traj, h = NominalTrajectory(), 1e-6
    for t in (0.0, 0.7, 5.3):
        q0, qd0, qdd0 = traj.sample(t)
        qp, qdp, _ = traj.sample(t + h)
        qm, qdm, _ = traj.sample(t - h)
        np.testing.assert_allclose((np.array(qp) - qm) / (2 * h), qd0, atol=1e-6)
        np.testing.assert_allclose((np.array(qdp) - qdm) / (2 * h), qdd0, atol=1e-6)
    assert traj.sample(0.0)[0] == (0.6, -0.4, 0.0)


def test_exact_model_adaptive_equals_fixed_slotine_li():
    """Fig. 2: with the exact model, adaptation changes the trajectory very little.

    Started on the trajectory (q̇(0) = q̇^N(0)) the two runs agree within 1e-3 rad throughout.
    """
    q0, qd0, _ = NominalTrajectory().sample(0.0)
    runs = [run_closed_loop(PlantStepper(PlantConfig()), make_law(ControllerConfig(law=law)),
                            PlantState.make(q0, qd0), 20.0)
            for law in ("slotine_li", "slotine_li_fixed")]
    assert np.abs(runs[0].q - runs[1].q).max() < 1e-3


def test_exact_model_from_rest_agrees_after_the_start_transient():
    """DESIGN starts at rest while q̇^N(0) != 0: S is large for ~0.3 s, p̂ moves (p̂2 dips to
    about 3.3 kg) and the runs differ by about 1.1e-3 rad at t = 0.22 s (README). After that
    transient they agree within 1e-3 rad and p̂ returns to the true values."""
    adaptive = run("slotine_li", "exact")
    fixed = run("slotine_li_fixed", "exact")
    after = adaptive.t >= 1.0
    print(f"max |q_adaptive - q_fixed|: whole run {np.abs(adaptive.q - fixed.q).max():.3e}, "
          f"t >= 1 s {np.abs(adaptive.q - fixed.q)[after].max():.3e}")
    assert np.abs(adaptive.q - fixed.q)[after].max() < 1e-3
    assert abs(adaptive.internals["p_hat_1"][-1] - 6.0) < 0.06
    assert abs(adaptive.internals["p_hat_2"][-1] - 4.0) < 0.04


def test_rough_model_adaptation_finds_the_true_masses():
    r = run("slotine_li")
    p1, p2 = r.internals["p_hat_1"][-1], r.internals["p_hat_2"][-1]
    print(f"p_hat at 20 s: {p1:.3f}, {p2:.3f} (true {TRUE_P}); started at 2.4, 1.2")
    assert abs(p1 - 6.0) < 0.6 and abs(p2 - 4.0) < 0.4


def test_rough_model_fpt_svd_error_is_centred_on_zero():
    e = run("fpt_svd").tracking_error()
    assert np.all(np.abs(e.mean(axis=0)) <= 0.2 * rms(e))
    assert np.abs(e).max() < 0.05


def test_friction_degrades_slotine_li_not_fpt_svd():
    """Figs. 11-13: under LuGre friction FPT/SVD tracks at least 3x better once settled (the
    first 5 s hold the start transient of q̇(0) = 0, alike for both); p̂1 is misled."""
    sl, fpt = run("slotine_li", friction=True), run("fpt_svd", friction=True)
    ratio = rms(settled(sl))[:2] / rms(settled(fpt))[:2]
    print(f"settled RMS ratio Slotine-Li / FPT-SVD under friction: {ratio}")
    assert np.all(ratio >= 3.0)
    assert abs(sl.internals["p_hat_1"][-1] - 6.0) > 0.5 * 6.0


def test_friction_and_disturbance_drive_p_hat_negative():
    """Figs. 10, 13: parameters 'without physical interpretation' (negative masses)."""
    sl = run("slotine_li", friction=True, disturbance=True)
    assert min(sl.internals["p_hat_1"].min(), sl.internals["p_hat_2"].min()) < 0.0
    fpt = run("fpt_svd", friction=True, disturbance=True)
    assert np.all(rms(fpt.tracking_error()) < rms(sl.tracking_error()))


def test_fixed_slotine_li_keeps_its_parameters():
    r = run("slotine_li_fixed")
    assert np.all(r.internals["p_hat_1"] == 2.4) and np.all(r.internals["p_hat_2"] == 1.2)


def test_fpt_svd_out_of_region_is_detected_and_commands_stay_bounded():
    """The paper warns FPT/SVD can leave its region of convergence: with a far too long step
    K it does; the law says so, restarts the iteration, and keeps Q finite and limited."""
    gains = FptSvdGains(K=5000.0, effort_limit=800.0, x_limit=50.0, alpha_max=0.0)
    law = make_law(ControllerConfig(law="fpt_svd", estimate=ROUGH_MODEL, fpt_svd=gains))
    r = run_closed_loop(PlantStepper(PlantConfig()), law, PlantState.make((0.6, -0.4, 0.0)),
                        1.0)
    assert r.internals["out_of_region"].sum() > 0
    assert np.all(np.isfinite(r.effort)) and np.abs(r.effort).max() <= 800.0


def test_literal_buffer_order_loses_the_step_bound():
    """README: the literal order applies α_{n-1} to c_n; with it and the literal (unbounded)
    α estimate the default gains lose the trajectory: over the last 10 s the error stays
    hundreds of times the default order's (1.3e3 x with the compiled core's sums, 2.5e3 x with
    numpy's: the run is chaotic, so the last bits of the SVD blend decide where it wanders)."""
    runs = []
    for gains in (FptSvdGains(buffer_order="use_first", alpha_max=0.0), FptSvdGains()):
        law = make_law(ControllerConfig(law="fpt_svd", estimate=ROUGH_MODEL, fpt_svd=gains))
        runs.append(run_closed_loop(PlantStepper(PlantConfig()), law,
                                    PlantState.make((0.6, -0.4, 0.0)), 20.0))
    r, bounded = runs
    settled = [np.abs(run.tracking_error()[run.t >= 10.0]).max() for run in runs]
    assert r.internals["out_of_region"].sum() > 0 or settled[0] > 100 * settled[1], settled
    steps = np.abs(np.diff(np.stack([r.internals[f"deformed_{i}"] for i in (1, 2, 3)], 1), 0))
    assert np.nanmax(np.linalg.norm(steps, axis=1)) > 20.0  # > K: the bound is lost


@pytest.mark.parametrize("law", ["slotine_li", "fpt_svd"])
def test_laws_are_deterministic_functions_of_their_inputs(law):
    a, b = run(law, duration=0.5), run_closed_loop(
        PlantStepper(PlantConfig()), make_law(ControllerConfig(law=law, estimate=ROUGH_MODEL)),
        PlantState.make((0.6, -0.4, 0.0)), 0.5)
    assert np.array_equal(a.effort, b.effort)


def test_bounded_fpt_svd_forces_are_smooth_and_it_still_tracks_under_friction():
    """Figs. 9, 15: forces 'exempt of rough fluctuations'. With α bounded by α_max = 1 the
    total variation of Q is within 3x Slotine-Li's, and FPT/SVD tracks at least 4x better."""
    sl, fpt = run("slotine_li", friction=True), run("fpt_svd", friction=True)
    tv_ratio = total_variation(fpt)[:2] / total_variation(sl)[:2]
    rms_ratio = rms(settled(fpt))[:2] / rms(settled(sl))[:2]
    print(f"TV(Q) FPT/SL {tv_ratio}, settled RMS FPT/SL {rms_ratio}")
    assert np.all(tv_ratio <= 3.0) and np.all(rms_ratio <= 0.25)


def test_unbounded_alpha_chatters():
    """The literal α estimate makes every step ≈ K long: TV(Q) far above Slotine-Li's."""
    law = make_law(ControllerConfig(law="fpt_svd", estimate=ROUGH_MODEL,
                                    fpt_svd=FptSvdGains(alpha_max=0.0)))
    fpt = run_closed_loop(PlantStepper(PlantConfig(friction_enabled=True)), law,
                          PlantState.make((0.6, -0.4, 0.0)), 20.0)
    assert np.all(total_variation(fpt)[:2] > 50 * total_variation(run("slotine_li",
                                                                      friction=True))[:2])


def test_alpha_max_zero_is_the_literal_estimate():
    """alpha_max = 0: α_n = K_n D_min / (√3 max|c_l|) unbounded; the internals show the used α
    as (1-β)·buffer of exactly those estimates (refresh_first)."""
    law = make_law(ControllerConfig(law="fpt_svd", estimate=ROUGH_MODEL,
                                    fpt_svd=FptSvdGains(alpha_max=0.0)))
    r = run_closed_loop(PlantStepper(PlantConfig()), law, PlantState.make((0.6, -0.4, 0.0)),
                        0.5)
    raw, used = r.internals["alpha_raw"][1:], r.internals["alpha"][1:]
    buffer = raw[0] / 0.8
    for k in range(len(raw)):
        buffer = 0.2 * buffer + raw[k]
        assert used[k] == 0.8 * buffer
    assert raw.max() > 1.0  # the literal estimate exceeds the default bound


@pytest.mark.parametrize("variant", ["paper", "lagrangian"])
def test_slotine_li_error_equation_4(variant):
    """Eq (4): with the law (3) acting on the plant (2), H Ṡ + C S + K_D S = Y p̃, p̃ = p̂ - p.
    Ṡ = q̈ - v̇ with q̈ from the plant's own forward dynamics under the law's Q."""
    from pkg_controllers.slotine_li import SlotineLi, SlotineLiConfig

    from pkg_plant import model

    rng = np.random.default_rng(4)
    true = PlantParams()
    for _ in range(20):
        q, qd = rng.uniform(-1.5, 1.5, 3), rng.uniform(-2, 2, 3)
        estimate = PlantParams(M=rng.uniform(1, 8), m1=rng.uniform(1, 8), m2=rng.uniform(1, 8))
        law = SlotineLi(SlotineLiConfig(estimate=estimate, variant=variant))
        t = rng.uniform(0, 10)
        out = law.update(t, 1e-3, tuple(q), tuple(qd))
        qn, qdn, _ = law.config.trajectory.sample(t)
        lam, kd = law.config.gains.Lambda, law.config.gains.kd
        e, ed = q - np.array(qn), qd - np.array(qdn)
        s_vec, v = ed + lam * e, np.array(qdn) - lam * e
        qdd = np.array(model.forward_dynamics(tuple(q), tuple(qd), tuple(out.effort), true,
                                              variant))
        s_dot = qdd - np.asarray(out.qdd_demand)  # Ṡ = q̈ - v̇
        lhs = model.inertia(q, true) @ s_dot + model.coriolis(q, qd, true, variant) @ s_vec \
            + kd * s_vec
        p_tilde = model.parameter_vector(estimate) - model.parameter_vector(true)
        rhs = model.regressor(q, qd, v, np.asarray(out.qdd_demand), true, variant) @ p_tilde
        np.testing.assert_allclose(lhs, rhs, rtol=1e-9, atol=1e-8 * np.abs(lhs).max())
