"""Floquet multipliers: the differentiable one-cycle map equals the compiled simulation,
its monodromy matrix (CasADi sensitivities) equals finite differences of it, and so do the
multipliers' gradients in the controller and the reference."""

from __future__ import annotations

import re

import numpy as np
import pytest

from biogait.controller.parameters import BASELINE, controller_path, load_controller
from biogait.controller.reference import CONSISTENT_REFERENCE, FourierGait, load_fourier_csv
from biogait.controller.simulation import ClosedLoop, Push, reference_state
from biogait.controller.stability import (
    MultiplierSensitivity,
    PushSensitivity,
    floquet,
    gait_sensitivity_norm,
    orbit_of_period,
    periodic_orbit,
)


@pytest.mark.slow  # orbits in held mode, or gradients
@pytest.mark.parametrize("mode", ["continuous", "held"])
def test_monodromy_matches_finite_differences_of_the_simulation(model, mode):
    reference = load_fourier_csv(CONSISTENT_REFERENCE)
    c = load_controller(BASELINE, model).vector()
    x0 = reference_state(model, reference)
    result = floquet(model, x0, c, reference, mode)
    loop = ClosedLoop(model, mode=mode, updates_per_chunk=112)

    def end(x):
        run = loop.run(x, 1.121, c, reference, model.default_parameters)
        return run["x"][:, np.argmin(np.abs(run["t"] - 1.12))]

    np.testing.assert_allclose(end(x0), result.end_state, atol=1e-10)
    tx = model.coordinates.index("pelvis_tx")
    keep = [i for i in range(len(x0)) if i != tx]
    eps = 1e-6
    columns = []
    for i in keep:
        step = np.zeros_like(x0)
        step[i] = eps
        columns.append((end(x0 + step) - end(x0 - step))[keep] / (2 * eps))
    finite = np.array(columns).T
    assert np.abs(finite - result.monodromy).max() <= 1e-3 * np.abs(result.monodromy).max()
    moduli = np.abs(result.multipliers)
    assert np.all(np.diff(moduli) <= 1e-12) and len(moduli) == len(keep)


def _orbit(model, name):
    controller = load_controller(controller_path(name), model)
    reference = controller.reference or load_fourier_csv(CONSISTENT_REFERENCE)
    x0 = controller.start_state(model.coordinates)
    if x0 is None:
        x0 = reference_state(model, reference)
    return reference, controller.vector(), periodic_orbit(model, x0, controller.vector(), reference)


@pytest.fixture(scope="module")
def baseline_orbit(model):
    """The baseline's periodic orbit by Newton, and its Floquet multipliers."""
    return _orbit(model, "baseline")


# The shipped controllers' gaits all repeat every cycle.
@pytest.mark.parametrize("name, period", [("baseline", 1), ("optimized", 1), ("robust", 1)])
def test_multipliers_predict_the_decay_of_a_perturbation(
    model, baseline_orbit, request, name, period
):
    """Newton finds the gait's periodic orbit; a small perturbation of it then shrinks per
    period, over 3 more periods, as the largest Floquet multiplier says (within 10 %)."""
    reference, c, orbit = baseline_orbit if name == "baseline" else _orbit(model, name)
    assert orbit.residual < 1e-9 and orbit.cycles == period
    largest = np.abs(orbit.multipliers[0])
    assert orbit.stable
    x_star = orbit.states[0]
    loop = ClosedLoop(model, mode="continuous", updates_per_chunk=112)
    keep = [i for i in range(len(x_star)) if i != model.coordinates.index("pelvis_tx")]
    delta = np.zeros_like(x_star)
    product = np.linalg.multi_dot([*reversed(orbit.monodromies), np.eye(len(keep))])
    values, vectors = np.linalg.eig(product)
    dominant = np.argmax(np.abs(values))
    if abs(values[dominant].imag) < 1e-9:
        # a real dominant multiplier: perturb along its eigenvector, or a close second
        # multiplier's decay mixes in
        delta[keep] = vectors[:, dominant].real
    else:  # a complex pair: a random perturbation, its norm rotating in the pair's plane
        delta[keep] = np.random.default_rng(0).normal(size=len(keep))
    delta *= 1e-4 / np.linalg.norm(delta)
    periods = 8 if period == 1 else 4
    duration = periods * period * 1.12 + 1e-3
    nominal = loop.run(x_star, duration, c, reference, model.default_parameters)
    pushed = loop.run(x_star + delta, duration, c, reference, model.default_parameters)
    at = [int(round(k * period * 1.12 / 1e-3)) for k in (1, periods)]
    deviation = [np.linalg.norm((pushed["x"][:, i] - nominal["x"][:, i])[keep]) for i in at]
    measured = (deviation[1] / deviation[0]) ** (1 / (periods - 1))
    assert abs(measured / largest - 1) < 0.10


# Onsets off the 1 ms step grid (a push starting on a step is on or off by rounding);
# the second push spans two cycles.
@pytest.mark.parametrize("onset_phase", [0.38025, 1.00025])
def test_gait_sensitivity_indicators_match_a_simulated_small_push(
    model, baseline_orbit, onset_phase
):
    """The linearised push response behind the gait sensitivity norm equals the tilt and
    speed deviations of ±0.1 mN pushes in the simulation (central difference), cycle after
    cycle. (Contact makes the response nonlinear early: at ±0.01 N it is 0.25 % off.)"""
    reference, c, orbit = baseline_orbit
    x_star = orbit.states[0]
    sensitivity = gait_sensitivity_norm(
        PushSensitivity(model, reference), orbit, c, onset_phase, 0.2
    )
    loop = ClosedLoop(model, mode="continuous", updates_per_chunk=112)
    cycles = 4
    forward, backward = (
        loop.run(
            x_star,
            cycles * 1.12 + 1e-3,
            c,
            reference,
            model.default_parameters,
            Push(force, onset_phase, 0.2),
        )
        for force in (1e-4, -1e-4)
    )
    first = int(np.ceil((onset_phase + 0.2) / 1.12 - 1e-9))
    tilt = model.coordinates.index("pelvis_tilt")
    speed = model.n_coordinates + model.coordinates.index("pelvis_tx")
    simulated = []
    for k in range(first, cycles + 1):
        i = int(round(k * 1.12 / 1e-3))
        d = (forward["x"][:, i] - backward["x"][:, i]) / 2e-4  # per newton, central
        simulated.append([np.rad2deg(d[tilt]), 10 * d[speed]])
    expected = sensitivity.indicators[: len(simulated)]
    np.testing.assert_allclose(simulated, expected, rtol=0, atol=1e-3 * np.abs(expected).max())
    assert sensitivity.norm == pytest.approx(np.linalg.norm(sensitivity.indicators), rel=1e-12)


def test_newton_on_the_two_cycle_map_squares_the_multipliers(model, baseline_orbit):
    """The k-cycle machinery (Newton with the chain rule's Jacobian, per-cycle monodromies)
    on the baseline's period-1 orbit: as a period-2 orbit its multipliers are λ², and both
    of its cycle-start states are the period-1 state."""
    reference, c, orbit = baseline_orbit
    doubled = orbit_of_period(model, orbit.states[0], c, reference, 2)
    assert doubled.cycles == 2 and doubled.residual < 1e-9
    tx = model.coordinates.index("pelvis_tx")
    keep = [i for i in range(doubled.states.shape[1]) if i != tx]
    np.testing.assert_allclose(doubled.states[1][keep], orbit.states[0][keep], atol=1e-8)
    np.testing.assert_allclose(
        np.sort(np.abs(doubled.multipliers)), np.sort(np.abs(orbit.multipliers) ** 2), atol=1e-8
    )
    assert doubled.largest_per_cycle == pytest.approx(np.abs(orbit.multipliers[0]), rel=1e-8)


@pytest.mark.slow  # orbits in held mode, or gradients
def test_multiplier_gradient_matches_finite_differences(model, baseline_orbit):
    """∂|λ|/∂p (second derivatives of the one-cycle map, the orbit moving with p) against
    central differences of the largest |λ| of orbits found by Newton, on the baseline's
    orbit (a complex pair): a step along the gradient's controller part, and one along its
    reference part, each predicted to change |λ| by 1e-4."""
    full, c, orbit = baseline_orbit
    reference = full.controller_rows(model.actuated)
    assert orbit.residual < 1e-9 and np.iscomplex(orbit.multipliers[0])
    sensitivity = MultiplierSensitivity(model, reference)
    result = sensitivity(orbit, c, reference.coefficients, lowest=0.4)
    assert len(result.moduli) == 1  # the pair counted once; the next |λ| is below 0.4
    none = sensitivity(orbit, c, reference.coefficients, lowest=1.0)  # all |λ| below 1
    assert none.moduli.shape == (0,) and none.gradients.shape == (0, result.gradients.shape[1])
    np.testing.assert_allclose(result.moduli[0], np.abs(orbit.multipliers[0]), rtol=1e-12)

    def largest(step):
        moved = FourierGait(
            reference.coordinates,
            reference.coefficients
            + step[len(c) :].reshape(reference.coefficients.shape, order="F"),
            reference.period,
        )
        found = orbit_of_period(
            model, orbit.states[0], c + step[: len(c)], moved, 1, tolerance=1e-12
        )
        return np.abs(found.multipliers[0])

    for part in (slice(0, len(c)), slice(len(c), None)):
        direction = np.zeros_like(result.gradients[0])
        direction[part] = result.gradients[0][part]
        step = 1e-4 * direction / (direction @ direction)
        change = (largest(step) - largest(-step)) / 2
        assert change == pytest.approx(1e-4, rel=0.01)


def test_damped_newton_converges_where_full_steps_overshoot(model):
    """A map whose fixed-point residual is −atan(x − a): full Newton steps diverge from
    |x − a| > 1.39 (each overshoots further), the damped ones converge to a."""
    import casadi as ca

    from biogait.controller.stability import _newton

    size = 2 * model.n_coordinates
    a = np.linspace(-0.5, 0.5, size)
    x, c, r = ca.SX.sym("x", size), ca.SX.sym("c"), ca.SX.sym("r")
    end = x - ca.atan(x - a)
    cycle = ca.Function("cycle", [x, c, r], [end, ca.jacobian(end, x)])
    start = a + 2.0
    full_step = start + np.arctan(2.0) * (1 + 2.0**2)  # x − g/g′ with g = −atan(x − a)
    assert np.abs(np.arctan(full_step - a)).max() > np.arctan(2.0)  # the residual grew
    orbit = _newton(model, cycle, start, 0.0, 0.0, 1, 1e-12, 30)
    tx = model.coordinates.index("pelvis_tx")
    keep = [i for i in range(size) if i != tx]
    assert orbit.residual < 1e-12
    np.testing.assert_allclose(orbit.states[0][keep], a[keep], atol=1e-12)
    assert orbit.stable and np.allclose(np.abs(orbit.multipliers), 0.0, atol=1e-9)


def test_newton_gives_up_where_it_stalls(model):
    """A map with no fixed point, residual 0.01 (1 + (x − a)²) ≥ 0.01: damped Newton crawls
    around x = a without getting there, and stops once its residual has not halved over
    NEWTON_STALL_ITERATIONS iterations, not at its iteration limit; what it returns is no
    orbit (its residual above the tolerance), as when it runs out of iterations."""
    import casadi as ca

    from biogait.controller.stability import NEWTON_STALL_ITERATIONS, _newton

    size = 2 * model.n_coordinates
    a = np.linspace(-0.5, 0.5, size)
    x, c, r = ca.SX.sym("x", size), ca.SX.sym("c"), ca.SX.sym("r")
    end = x + 0.01 * (1 + (x - a) ** 2)
    function = ca.Function("cycle", [x, c, r], [end, ca.jacobian(end, x)])
    calls = []

    def cycle(*args):
        calls.append(1)
        return function(*args)

    orbit = _newton(model, cycle, a + 3.0, 0.0, 0.0, 1, 1e-12, 30)
    assert orbit is not None and orbit.residual > 0.0099
    assert NEWTON_STALL_ITERATIONS < orbit.iterations < 30
    full_search = 30 * 7  # 30 iterations, each of up to 7 step lengths
    assert len(calls) < full_search / 2


@pytest.mark.slow  # orbits in held mode, or gradients
def test_the_command_prints_the_orbits_multipliers(model, baseline_orbit, capsys, tmp_path):
    """`biogait stability` prints the largest |λ| of the orbit the library finds, and a
    gait sensitivity norm per push phase; with --out it writes the same figures as a
    "stability" result file, which its reader takes back."""
    from biogait.cli import main
    from biogait.controller.stability_file import read_stability

    _, _, orbit = baseline_orbit
    out = tmp_path / "stability.json"
    assert main(["stability", "--push-start", "0.3", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"largest |lambda| = {np.abs(orbit.multipliers[0]):.4g}: " in printed
    assert ("locally stable" in printed) == orbit.stable
    norm = re.search(r"push at 0\.30 s into the cycle: ([0-9.]+) per N", printed)
    assert norm is not None and float(norm.group(1)) > 0
    figures = read_stability(out)
    continuous = figures["modes"]["continuous"]
    assert continuous["largest_multiplier"] == pytest.approx(np.abs(orbit.multipliers[0]))
    assert continuous["stable"] == orbit.stable and len(continuous["multipliers"]) == len(
        orbit.multipliers
    )
    (gsn,) = figures["gait_sensitivity_norm"]
    assert gsn["onset"] == 0.3 and f"{gsn['per_newton']:.4f}" == norm.group(1)
    assert main(["stability", "--push-start", "", "--out", str(out)]) == 0  # its own file


@pytest.mark.slow  # orbits in held mode, or gradients
def test_an_orbit_the_simulation_does_not_walk_gives_no_verdict(model):
    """A tilt set point of −6 (degrees typed as radians) falls at 0.19 s, yet the one-cycle
    map, which knows no falls, has a fixed point with |λ| 0.88 nearby: only orbits that the
    simulation walks count."""
    from dataclasses import replace

    from biogait.controller.stability import walks_orbit

    reference = load_fourier_csv(CONSISTENT_REFERENCE)
    typed_in_degrees = replace(load_controller(BASELINE, model), tilt_target=-6.0).vector()
    x0 = reference_state(model, reference)
    assert periodic_orbit(model, x0, typed_in_degrees, reference) is None
    baseline = load_controller(BASELINE, model).vector()
    found = periodic_orbit(model, x0, baseline, reference)
    assert found is not None and walks_orbit(model, found, baseline, reference)


@pytest.mark.slow  # orbits in held mode, or gradients
def test_the_held_modes_orbit_is_its_own_and_the_held_simulation_walks_it(model, baseline_orbit):
    """``periodic_orbit`` in held mode (``biogait stability --mode held``): Newton on the
    held loop's one-cycle map finds a stable orbit that the held simulation repeats, near
    the continuous one but not it (torques held for 1 ms move the gait)."""
    reference, c, continuous = baseline_orbit
    held = periodic_orbit(model, continuous.states[0], c, reference, mode="held")
    assert held is not None and held.residual < 1e-9 and held.stable
    loop = ClosedLoop(model, mode="held", updates_per_chunk=112)
    run = loop.run(held.states[0], 1.121, c, reference, model.default_parameters)
    tx = model.coordinates.index("pelvis_tx")
    keep = [i for i in range(len(held.states[0])) if i != tx]
    end = run["x"][:, int(round(1.12 / 1e-3))]
    np.testing.assert_allclose(end[keep], held.states[0][keep], atol=1e-8)
    apart = np.abs(held.states[0] - continuous.states[0])[keep].max()
    assert 1e-6 < apart < 0.05


@pytest.mark.slow  # orbits in held mode, or gradients
def test_stability_in_held_mode_alone_reports_its_orbit_and_no_sensitivity_norm(capsys):
    """``biogait stability --mode held`` with the default push phases: the held orbit's
    multipliers, exit 0, and no gait sensitivity norm (a continuous-mode measure)."""
    from biogait.cli import main

    assert main(["stability", "--mode", "held"]) == 0
    out = capsys.readouterr().out
    assert "held mode: periodic orbit" in out and "largest |lambda|" in out
    assert "gait sensitivity norm" not in out


def test_stability_takes_a_subject(baseline_orbit, tmp_path):
    """`biogait stability --subject`: the orbit of that subject's model (another largest
    multiplier than the shipped subject's), the subject named in the --out file."""
    from biogait.cli import main
    from biogait.controller.stability_file import read_stability

    _, _, orbit = baseline_orbit
    out = tmp_path / "subject.json"
    assert (
        main(
            ["stability", "--subject", "height=1.80,mass=80", "--push-start", "", "--out", str(out)]
        )
        == 0
    )
    figures = read_stability(out)
    assert figures["subject"] == "height=1.8,mass=80"
    largest = figures["modes"]["continuous"]["largest_multiplier"]
    assert abs(largest - np.abs(orbit.multipliers[0])) > 1e-3
