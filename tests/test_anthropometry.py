"""Subjects from de Leva's table: the parameter vector against a Pinocchio model built from
the same numbers, its scaling, the shipped subject reproduced, and bad specifications."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_states
from oracles import PinocchioModel

from biogait.anthropometry import (
    DE_LEVA_MALE,
    PAPER_SUBJECT,
    Subject,
    SubjectError,
    parse_subject,
    shipped_comparison,
    subject_model,
    subject_parameters,
)
from biogait.controller.body import body_mass

SUBJECTS = (Subject(1.55, 50.0), Subject(1.75, 70.0), Subject(1.90, 95.0))


def relative_error(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b))


@pytest.mark.parametrize("subject", SUBJECTS)
def test_subject_dynamics_match_pinocchio_built_from_the_same_numbers(
    model, model_description, subject
):
    p = subject_parameters(model, subject)
    oracle = PinocchioModel(model_description, dict(zip(model.parameter_names, p)))
    shipped = PinocchioModel(model_description)
    for q, qd in random_states(model.n_coordinates, 20, seed=5):
        M = np.array(model["mass_matrix"](q, p))
        h = np.array(model["bias"](q, qd, p)).ravel()
        assert relative_error(M, oracle.mass_matrix(q)) <= 1e-10
        assert relative_error(h, oracle.bias(q, qd)) <= 1e-10
        assert relative_error(M, shipped.mass_matrix(q)) > 1e-3  # another body


def test_the_table_scales_with_height_and_mass(model):
    names = model.parameter_names
    small, tall = (
        dict(zip(names, subject_parameters(model, s)))
        for s in (Subject(1.60, 60.0), Subject(1.92, 90.0))
    )
    assert tall["shank_r.joint_y"] / small["shank_r.joint_y"] == pytest.approx(1.92 / 1.60)
    assert tall["toe_r.radius"] / small["toe_r.radius"] == pytest.approx(1.92 / 1.60)
    assert tall["thigh_l.mass"] / small["thigh_l.mass"] == pytest.approx(1.5)
    assert tall["thigh_r.inertia"] / small["thigh_r.inertia"] == pytest.approx(
        1.5 * (1.92 / 1.60) ** 2
    )
    for subject in SUBJECTS:
        assert body_mass(subject_model(model, subject)) == pytest.approx(subject.mass, rel=1e-12)
    assert sum(m for _, m, _, _ in DE_LEVA_MALE.values()) + sum(
        DE_LEVA_MALE[s][1] for s in ("upper_arm", "forearm", "hand", "thigh", "shank", "foot")
    ) == pytest.approx(1.0)


def test_the_paper_subject_comes_close_to_the_shipped_parameters(model):
    ratios = shipped_comparison(model)
    assert set(ratios) == {"hat", "thigh", "shank", "foot"}
    for segment, row in ratios.items():
        for quantity, ratio in row.items():
            assert segment == "hat" and quantity == "length" or 0.5 < ratio < 1.3, (
                segment,
                quantity,
                ratio,
            )
    assert ratios["hat"]["mass"] == pytest.approx(1.0, abs=0.02)
    assert ratios["foot"]["length"] == pytest.approx(1.0, abs=0.01)
    assert subject_model(model, PAPER_SUBJECT).default_parameters is not model.default_parameters
    assert model.default_parameters[model.parameter_names.index("thigh_r.mass")] == pytest.approx(
        8.25393044065955
    )  # the shipped model is untouched


@pytest.mark.parametrize(
    "spec, reason",
    [
        ("height=-1.7,mass=70", "outside"),
        ("height=1.75,mass=0", "outside"),
        ("height=1.75", "expected"),
        ("height=1.75,mass=70,mass=71", "expected"),
        ("height=tall,mass=70", "not a number"),
        ("height=1.75,mass=nan", "outside"),
        ("weight=70,height=1.7", "expected"),
    ],
)
def test_bad_subjects_are_refused_by_name(spec, reason):
    with pytest.raises(SubjectError, match=reason) as err:
        parse_subject(spec)
    assert repr(spec) in str(err.value)


def test_a_subject_prints_back():
    assert parse_subject("mass=80, height=1.8") == Subject(1.8, 80.0)
    assert parse_subject(Subject(1.8, 80.0).spec) == Subject(1.8, 80.0)


def test_a_start_state_is_settled_only_for_another_subject(model, shipped_optimum):
    from dataclasses import replace

    from biogait.controller.simulation import FILE_START, SINKAGE, for_subject

    tall = Subject(1.90, 95.0)
    tall_model = subject_model(model, tall)
    controller, x0 = shipped_optimum.controller, shipped_optimum.start
    own = replace(controller, initial_state={**controller.initial_state, "subject": tall.spec})
    assert own.start_subject == tall and controller.start_subject is None
    assert for_subject(tall_model, own, FILE_START, x0, tall) is x0
    assert for_subject(model, controller, FILE_START, x0, None) is x0
    for m, c, subject in ((tall_model, controller, tall), (model, own, None)):
        settled = for_subject(m, c, FILE_START, x0, subject)
        n = m.n_coordinates
        pos = np.array(m["points"](settled[:n], settled[n:], m.default_parameters)[0])
        assert np.nanmin(pos[1] - m.point_radii) == pytest.approx(-SINKAGE, abs=1e-12)
        assert np.count_nonzero(settled - x0) == 1  # the pelvis height alone
