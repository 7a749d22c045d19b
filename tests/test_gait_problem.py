"""The gait problem's transcription (optimize/gait/): its exact derivatives against CasADi's
own, the order of the decision vector, which point rows are constraints and with what
bounds, the objective's registry and the weights file."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from biogait.controller.contact_pattern import NORMATIVE_PATTERN
from biogait.controller.parameters import ControllerFileError
from biogait.controller.reference import load_fourier_csv
from biogait.legs import joint_kind
from biogait.optimize.gait.problem import GaitProblem
from biogait.optimize.gait.terms import TERM_NAMES, TERMS, WEIGHT_KEYS
from biogait.optimize.gait.transcription import GaitCollocation, swing_window
from biogait.optimize.weights import DEFAULT_WEIGHTS, load_weights


@pytest.fixture(scope="module")
def small(model):
    """The default problem on 6 intervals, its point functions uncompiled (SX)."""
    return GaitCollocation(GaitProblem(model, load_fourier_csv()), mesh=6, compile_c=False)


def _a_point(small, seed=0):
    """A state near standing: the joints at the data's angles, the pelvis 0.93 m high,
    moving forward at 1.2 m/s, random rates and accelerations."""
    model, L = small.problem.model, small.layout
    rng = np.random.default_rng(seed)
    n = model.n_coordinates
    states = np.zeros((L.n_state, L.points))
    data = small.problem.data.select(model.actuated).sample(small.times)
    states[model.actuated_index] = data
    states[model.height_index] = 0.93
    states[model.forward_index] = 1.2 * small.times
    states[n:] = rng.normal(0, 0.5, (n, L.points))
    states[n + model.forward_index] += 1.2
    accelerations = rng.normal(0, 20, (n, L.points - 1))
    return small.pack(states, accelerations)


def test_the_exact_derivatives_are_casadis_own(small):
    z, z_sym = _a_point(small), small.nlp["x"]
    p = small.parameter_values(10.0, small.problem.weights)
    lam = np.random.default_rng(1).normal(size=small.nlp["g"].numel())
    f, grad = small.gradient_function(z, p)
    g, jac = small.jacobian_function(z, p)
    hess = small.hessian_function(z, p, 0.7, lam)
    own = ca.Function(
        "own",
        [z_sym, small.nlp["p"]],
        [
            small.nlp["f"],
            ca.gradient(small.nlp["f"], z_sym),
            small.nlp["g"],
            ca.jacobian(small.nlp["g"], z_sym),
            ca.triu(
                ca.hessian(0.7 * small.nlp["f"] + ca.dot(ca.DM(lam), small.nlp["g"]), z_sym)[0]
            ),
        ],
    )(z, p)
    for ours, theirs in zip((f, grad, g, jac, hess), own):
        ours, theirs = ca.DM(ours).full(), ca.DM(theirs).full()
        assert np.abs(ours - theirs).max() <= 1e-9 * max(1.0, np.abs(theirs).max())


def test_the_decision_vector_is_states_then_accelerations_point_by_point(small):
    L = small.layout
    rng = np.random.default_rng(2)
    states, accelerations = (
        rng.normal(size=(L.n_state, L.points)),
        rng.normal(size=(small.n, L.points - 1)),
    )
    z = small.pack(states, accelerations) * small.scale
    np.testing.assert_allclose(z[L.state_index(3)], states[:, 3], rtol=1e-15)
    np.testing.assert_allclose(z[L.acceleration_index(2)], accelerations[:, 2], rtol=1e-15)
    back = small.unpack(small.pack(states, accelerations))
    np.testing.assert_allclose(back[0], states, atol=1e-15)
    np.testing.assert_allclose(back[1], accelerations, atol=1e-15)
    assert L.size == L.n_state * L.points + small.n * (L.points - 1)


def test_the_point_rows_are_base_clearance_and_moments_with_their_bounds(small):
    problem, rows = small.problem, small.point_rows
    model = problem.model
    lower, upper = small.g_bounds
    base = small.rows["base"]
    assert np.all(lower[base] == 0) and np.all(upper[base] == 0)
    moments = small.rows["moments"]
    limits = np.tile(
        [problem.moment_limits[joint_kind(model, j)] for j in model.actuated],
        small.layout.points - 1,
    )
    np.testing.assert_allclose(upper[moments], limits)
    np.testing.assert_allclose(lower[moments], -limits)
    clearance = small.rows["clearance"]
    assert np.all(lower[clearance] == problem.swing_clearance)
    # each clearance row lies in its foot's swing window
    functions = small.point_functions
    per_point = rows.per_point
    for index in rows.index[
        clearance.start - small.linear_rows : clearance.stop - small.linear_rows
    ]:
        point, row = divmod(index, per_point)
        sphere = functions.spheres[row - functions.n_base]
        side = (
            "r"
            if sphere
            in [i for i in range(len(model.point_names)) if model.point_names[i].endswith("_r")]
            else "l"
        )
        start, end = swing_window(NORMATIVE_PATTERN, side, problem.swing_margin)
        phase = small.times[point + 1] / problem.period
        assert (phase - start) % 1.0 <= (end - start) % 1.0
    assert clearance.stop > clearance.start  # the windows hold points
    assert (
        joint_kind(model, "hip_flexion_l") == "hip" and joint_kind(model, "knee_angle_r") == "knee"
    )


def test_the_registry_names_each_term_once_and_the_weights_file_every_key():
    assert len(set(TERM_NAMES)) == len(TERMS)
    weights = load_weights()
    assert set(weights) == set(WEIGHT_KEYS)
    assert GaitProblem.__dataclass_fields__["weights"].default_factory() == weights


@pytest.mark.parametrize(
    "text, field",
    [
        ("[objective]\ntracking = 1\n", "objective.energy"),
        (
            "[objective]\ntracking = 1\nenergy = -1\nfriction = 1\ncontact = 1\neffort = 1\n",
            "objective.energy = -1",
        ),
        (
            "[objective]\ntracking = 1\nenergy = 1\nfriction = 1\ncontact = 1\neffort = 1\n"
            "jerk = 2\n",
            "objective.jerk",
        ),
    ],
)
def test_a_bad_weights_file_is_one_line_naming_the_field(tmp_path, text, field):
    path = tmp_path / "w.toml"
    path.write_text(text)
    with pytest.raises(ControllerFileError, match=field.replace(".", r"\.")):
        load_weights(path)
    assert DEFAULT_WEIGHTS.is_file()


def test_the_effort_integrand_is_the_moments_per_body_mass(small, model):
    """One term through the registry: Σ (τ/m)² of the same τ the moment rows bound."""
    functions = small.point_functions
    effort = TERMS[TERM_NAMES.index("effort")].integrand(functions.quantities)
    moments = functions.constraint_rows[functions.n_base + len(functions.spheres) :]
    check = ca.Function("check", functions.inputs, [effort, ca.sumsqr(moments)])
    z = _a_point(small)
    states, accelerations = small.unpack(z)
    ours, expected = check(states[:, 2], accelerations[:, 1], 0.3, 10.0)
    assert float(ours) == pytest.approx(float(expected), rel=1e-12)
    assert float(ours) > 0
