"""The control law: Schur complement and torque law, the balance sign, the reference gait,
controller files, and the closed loop's known behaviour with the raw reference."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_states

from biogait.controller.control_law import BALANCE_SIGN, control_function, reference_rows
from biogait.controller.defaults import SINKAGE, START_SPEED
from biogait.controller.parameters import (
    BASELINE,
    ControllerFileError,
    ParameterLayout,
    load_controller,
)
from biogait.controller.reference import load_fourier_csv
from biogait.controller.simulation import ClosedLoop, initial_state

REF_TILT = np.deg2rad(-6.0)


@pytest.fixture(scope="module")
def baseline(model):
    return load_controller(BASELINE, model)


@pytest.fixture(scope="module")
def raw_reference():
    return load_fourier_csv()


def test_perfect_model_without_balance_tracks_P_a_exactly(model, baseline):
    """q̈_a = P_a to 1e-9 when the balance term is off and the plant is the model."""
    control = control_function(model)
    c = baseline.vector().copy()
    n_a = len(model.actuated)
    c[ParameterLayout(n_a).tilt_gains] = 0.0  # tilt gains off: P_u = 0
    rng = np.random.default_rng(51)
    p = model.default_parameters
    for q, qd in random_states(model.n_coordinates, 30, seed=52):
        f = rng.normal(0, 300, 3 * len(model.point_names))
        rows = reference_rows(n_a)
        reference = rng.normal(0, 1, 3 * rows)
        tau, _, _ = control(q, qd, f, reference, c, p)
        qdd = np.array(model["forward_dynamics"](q, qd, tau, f, p)).ravel()
        a = model.actuated_index
        P_a = (
            reference[2 * rows : 2 * rows + n_a]
            - baseline.kd * (qd[a] - reference[rows : rows + n_a])
            - baseline.kp * (q[a] - reference[:n_a])
        )
        assert np.abs(qdd[a] - P_a).max() <= 1e-9 * max(1, np.abs(P_a).max())


def test_reduced_closed_loop_is_the_forward_dynamics_under_the_computed_torque(model, baseline):
    """The continuous-mode rate (q̈_a = P, q̈_u from the base rows alone) equals the full
    forward dynamics under the control law's τ and the contact and push it computes, at
    random states with the feet in the ground, tilt reference on."""
    from biogait.controller.simulation import closed_loop_functions

    functions = closed_loop_functions(model)
    rate, update = functions["rate_sampled"], functions["update_sampled"]
    rng = np.random.default_rng(57)
    p = model.default_parameters
    samples = rng.normal(0, 0.3, 3 * reference_rows(len(model.actuated)))
    n = model.n_coordinates
    height = model.coordinates.index("pelvis_ty")
    radii = np.array([pt["radius"] or np.nan for pt in model.manifest["points"]])
    worst, loaded = 0.0, 0
    for q, qd in random_states(n, 20, seed=58):
        qd = 0.02 * qd  # slow enough that the Hunt–Crossley damping leaves a force
        bottoms = np.array(model["points"](q, qd, p)[0])[1] - radii
        q[height] -= np.nanmin(bottoms) + 0.01  # the lowest sphere 1 cm into the ground
        x, t, push = np.r_[q, qd], rng.uniform(0, 1.12), [120.0, 0.0, 2.0]
        _, tau, f, _, _ = update(x, t, baseline.vector(), samples, p, push)
        loaded += np.array(f).ravel()[1::3].max() > 10  # N
        full = np.array(model["forward_dynamics"](q, qd, tau, f, p)).ravel()
        reduced = np.array(rate(x, t, baseline.vector(), samples, p, push)).ravel()
        np.testing.assert_array_equal(reduced[:n], qd)
        worst = max(worst, np.abs(reduced[n:] - full).max() / max(1.0, np.abs(full).max()))
    assert loaded >= 15  # contact is part of the comparison
    assert worst <= 1e-9


def test_balance_term_adds_pi_times_P_u(model, baseline):
    """With the tilt gains on, q̈_a − P_a = −Π P_u (the sign BALANCE_SIGN = −1)."""
    control = control_function(model)
    c = baseline.vector()
    rng = np.random.default_rng(53)
    p = model.default_parameters
    q, qd = next(random_states(model.n_coordinates, 1, seed=54))
    f = np.zeros(3 * len(model.point_names))
    f[1::3] = 400.0  # every sphere loaded: double support
    reference = rng.normal(0, 1, 3 * reference_rows(len(model.actuated)))
    tau_on, P_u, weights = control(q, qd, f, reference, c, p)
    c_off = c.copy()
    c_off[12:14] = 0
    tau_off, _, _ = control(q, qd, f, reference, c_off, p)
    a = model.actuated_index
    qdd_on = np.array(model["forward_dynamics"](q, qd, tau_on, f, p)).ravel()[a]
    qdd_off = np.array(model["forward_dynamics"](q, qd, tau_off, f, p)).ravel()[a]
    Pi = baseline.bdc @ np.array(weights).ravel()
    np.testing.assert_allclose(qdd_on - qdd_off, -Pi * float(P_u), atol=1e-8)
    assert abs(np.array(weights).sum() - 1) < 1e-9


def test_tilt_reference_is_the_set_point_plus_the_oscillation(model, baseline):
    """P_u = −Λd_u (θ̇ − θ̃̇) − Λp_u (θ − θ_set − θ̃), θ̃ and θ̃̇ the last row of the
    reference's values and rates; θ̃ = 0 is the paper's constant set point."""
    control = control_function(model)
    c, n_a = baseline.vector(), len(model.actuated)
    rows = reference_rows(n_a)
    rng = np.random.default_rng(55)
    q, qd = next(random_states(model.n_coordinates, 1, seed=56))
    f = np.zeros(3 * len(model.point_names))
    reference = rng.normal(0, 1, 3 * rows)
    _, P_u, _ = control(q, qd, f, reference, c, model.default_parameters)
    tilt = model.coordinates.index("pelvis_tilt")
    expected = -baseline.kd_tilt * (qd[tilt] - reference[rows + n_a]) - baseline.kp_tilt * (
        q[tilt] - baseline.tilt_target - reference[n_a]
    )
    assert float(P_u) == pytest.approx(expected, rel=1e-12)
    reference[[n_a, rows + n_a]] = 0.0
    _, P_u, _ = control(q, qd, f, reference, c, model.default_parameters)
    assert float(P_u) == pytest.approx(
        -baseline.kd_tilt * qd[tilt] - baseline.kp_tilt * (q[tilt] - baseline.tilt_target),
        rel=1e-12,
    )


@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_which_balance_sign_pulls_a_tilted_pelvis_back(model, raw_reference, baseline, sign):
    """Start in double support with the pelvis 3° behind its set point. P = P_a − Π P_u
    (the reference implementation, BALANCE_SIGN) brings it back; P = P_a + Π P_u (the
    paper as printed; the same as BALANCE_SIGN with every BDC negated) drives it further
    away."""
    assert BALANCE_SIGN == -1.0
    loop = ClosedLoop(model, updates_per_chunk=50)
    c = baseline.vector()
    c[ParameterLayout(len(model.actuated)).bdc] *= -sign
    x0 = initial_state(model, raw_reference, REF_TILT + np.deg2rad(3), START_SPEED, SINKAGE)
    run = loop.run(x0, 0.1, c, raw_reference, model.default_parameters)
    tilt = run["x"][model.coordinates.index("pelvis_tilt")]
    error_start, error_end = abs(tilt[0] - REF_TILT), abs(tilt[-1] - REF_TILT)
    if sign < 0:
        assert run["fall_time"] is None and error_end < 0.75 * error_start
    else:
        assert run["fall_time"] is not None or error_end > error_start


def test_raw_reference_falls_within_one_step(model, raw_reference, baseline):
    """With the data as the reference, the baseline falls (tilt −12°)
    near 1 s. Our compiled closed loop reproduces it."""
    loop = ClosedLoop(model)
    x0 = initial_state(model, raw_reference, REF_TILT, START_SPEED, SINKAGE)
    run = loop.run(x0, 3.0, baseline.vector(), raw_reference, model.default_parameters)
    assert run["fall_time"] is not None and 0.8 < run["fall_time"] < 1.2
    assert np.isfinite(run["x"]).all()
    assert np.rad2deg(run["x"][model.coordinates.index("pelvis_tilt")]).min() < -11


def test_initial_state_touches_ground_at_the_sinkage(model, raw_reference):
    x0 = initial_state(model, raw_reference, REF_TILT, START_SPEED, SINKAGE)
    n = model.n_coordinates
    pos, vel, _, _ = (
        np.array(v) for v in model["points"](x0[:n], x0[n:], model.default_parameters)
    )
    radii = np.array([pt["radius"] or np.nan for pt in model.manifest["points"]])
    assert np.nanmin(pos[1] - radii) == pytest.approx(-0.015, abs=1e-12)
    assert 0.88 < x0[model.coordinates.index("pelvis_ty")] < 0.95  # REF's 0.86 is 6 cm low


def test_reference_derivatives_are_analytic(raw_reference):
    t, h = 0.37, 1e-5
    angle, velocity, acceleration = raw_reference.evaluate(t)
    plus, minus = raw_reference.evaluate(t + h), raw_reference.evaluate(t - h)
    np.testing.assert_allclose((plus[0] - minus[0]) / (2 * h), velocity, atol=1e-8)
    np.testing.assert_allclose((plus[1] - minus[1]) / (2 * h), acceleration, atol=1e-6)
    np.testing.assert_allclose(raw_reference.evaluate(t + 1.12)[0], angle, atol=1e-12)


BAD_CONTROLLER = {
    "missing gain": ("kp_tilt = 277.331957339034", "", "gains.kp_tilt"),
    "negative gain": ("kd_tilt = 1137.33093212631", "kd_tilt = -1.0", "gains.kd_tilt"),
    "bdc above one": (
        "mid_stance      = { ankle_angle_r = 0.5606, hip_flexion_r = 0.4394 }",
        "mid_stance      = { ankle_angle_r = 1.5606, hip_flexion_r = 0.4394 }",
        "bdc.mid_stance.ankle_angle_r",
    ),
    "bdc not summing to one": (
        "hip_flexion_r = 0.4394 }\nterminal",
        "hip_flexion_r = 0.3394 }\nterminal",
        "bdc.mid_stance",
    ),
    "unknown joint": (
        "swing           = { ankle_angle_l",
        "swing           = { wrist_l",
        "bdc.swing.wrist_l",
    ),
    "swing leg with bdc": (
        "mid_stance      = { ankle_angle_r = 0.5606, hip_flexion_r = 0.4394 }",
        "mid_stance      = { ankle_angle_r = 0.5606, hip_flexion_l = 0.4394 }",
        "bdc.mid_stance.hip_flexion_l",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_CONTROLLER))
def test_bad_controller_file(case, tmp_path, model):
    old, new, field = BAD_CONTROLLER[case]
    text = BASELINE.read_text()
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new))
    with pytest.raises(ControllerFileError) as err:
        load_controller(path, model)
    message = str(err.value)
    assert str(path) in message and field in message and "\n" not in message


def test_parameter_layout_names_every_entry_of_the_controller_vector(baseline):
    """The layout's slices partition the vector in the documented order, each field lands
    where the layout says, and from_vector inverts vector()."""
    n_a = len(baseline.joints)
    layout = ParameterLayout(n_a)
    c = baseline.vector()
    assert len(c) == layout.size == 2 * n_a + 3 + 4 * n_a
    covered = np.zeros(layout.size, dtype=int)
    for part in (
        layout.kp,
        layout.kd,
        layout.kp_tilt,
        layout.kd_tilt,
        layout.tilt_target,
        layout.bdc,
    ):
        covered[part] += 1
    assert np.all(covered == 1)
    np.testing.assert_array_equal(c[layout.kp], baseline.kp)
    np.testing.assert_array_equal(c[layout.kd], baseline.kd)
    assert (c[layout.kp_tilt], c[layout.kd_tilt], c[layout.tilt_target]) == (
        baseline.kp_tilt,
        baseline.kd_tilt,
        baseline.tilt_target,
    )
    np.testing.assert_array_equal(
        c[layout.gains], np.r_[baseline.kp, baseline.kd, baseline.kp_tilt, baseline.kd_tilt]
    )
    assert c[layout.bdc_index(2, 1)] == baseline.bdc[2, 1]
    back = type(baseline).from_vector(baseline.joints, c, source="back")
    np.testing.assert_array_equal(back.vector(), c)
    np.testing.assert_array_equal(back.bdc, baseline.bdc)
    assert back.source == "back" and back.reference is None
    with pytest.raises(ValueError, match=f"{len(c) - 1} entries"):
        type(baseline).from_vector(baseline.joints, c[:-1])
