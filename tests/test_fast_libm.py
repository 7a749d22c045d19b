"""The simulation's compiled code calls faster stand-ins for libm's tanh, pow and exp
(biogait/fast_libm.h): they give libm's values to a few units in the last place (exp's
exactly), and the library calls them, not libm's."""

import math
import subprocess

import casadi as ca
import numpy as np

from biogait.clib import CompiledCall, compile_casadi


def _compiled(expression_of, name):
    z = ca.SX.sym("z")
    function = ca.Function(name, [z], [expression_of(z)])
    library = compile_casadi([function], name, fast_libm=True)
    listing = subprocess.run(
        ["nm", "-D", "--undefined-only", str(library)], capture_output=True, text=True, check=True
    ).stdout.split()
    imported = [symbol.split("@")[0] for symbol in listing]  # exp@GLIBC_2.29: exp
    return CompiledCall.from_library(library, name), imported


def test_tanh_is_libms_to_3_ulp():
    call, imported = _compiled(ca.tanh, "fast_libm_tanh_test")
    assert "tanh" not in imported and "exp" in imported
    z = np.r_[
        0.0,
        -0.0,
        1e-300,
        -1e-300,
        1e-12,
        -3e-9,
        np.linspace(-25, 25, 5001),
        np.linspace(0.06, 0.065, 501),
        -np.logspace(-8, 0, 500),
        400.0,
        -400.0,
        1e4,
        -1e4,
        np.inf,
        -np.inf,
    ]
    values = np.array([call(v)[0].item() for v in z])
    np.testing.assert_allclose(values, np.tanh(z), rtol=7e-16, atol=0)  # 3 ulp
    assert np.array_equal(np.signbit(values), np.signbit(np.tanh(z)))
    assert np.isnan(call(np.nan)[0].item())


def test_pow_is_libms_for_the_contact_exponents_and_any_other():
    x = np.r_[0.0, np.logspace(-14, 8, 500)]
    for i, exponent in enumerate((0.75, -0.25, 1.5, 2.0 / 3.0)):
        call, _ = _compiled(lambda s, e=exponent: s**e, f"fast_libm_pow_test_{i}")
        values = np.array([call(v)[0].item() for v in x])
        with np.errstate(divide="ignore"):  # 0 ** -0.25 = inf, as libm's
            expected = x**exponent
        np.testing.assert_allclose(values, expected, rtol=5e-16, atol=0)


def test_exp_is_libms_exactly_and_zero_where_it_underflows():
    call, imported = _compiled(ca.exp, "fast_libm_exp_test")
    assert "exp" in imported  # libm's, above the cut
    x = np.r_[np.linspace(-800, 700, 3001), -745.13, -745.14, -746.0, -746.01, -999.0, -np.inf]
    values = np.array([call(v)[0].item() for v in x])
    np.testing.assert_array_equal(values, [math.exp(v) for v in x])  # libm's, not numpy's
    assert values[x < -746].max() == 0.0 and call(-745.0)[0].item() > 0
