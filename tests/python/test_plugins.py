"""Gradient laws and bond rules written in Python: registered beside the C++ ones, called at
set-up only. The reference for each is the C++ plugin of the same formula (models/gradient,
models/bond): the same run must come out bit for bit the same."""
import math

import pytest

import pdlab
from conftest import COARSE, COARSE_FULL, RS, same, without_timing


@pdlab.gradient_law("py_exponential")
def py_exponential(p0, p1, t):
    """P = P0 exp(ln(P1/P0) t), as models/gradient/exponential.cpp"""
    return p0 * math.exp(math.log(p1 / p0) * t)


@pdlab.bond_rule("py_average")
def py_average(a, b):
    return 0.5 * (a.E + b.E), 0.5 * (a.G0 + b.G0)


@pdlab.bond_rule("py_midpoint", midpoint=True)
def py_midpoint(a, b, mid):
    return mid.E, mid.G0


@pdlab.gradient_law("py_power", params={"exponent": {"default": 1.0, "min": 0.0, "min_exclusive": True,
                                                    "unit": "1", "doc": "p in t^p"}})
def py_power(p0, p1, t, exponent):
    return p0 + (p1 - p0) * t ** exponent


def runs_equal(a, b):
    ra, rb = a.run(threads=2), b.run(threads=2)
    assert without_timing(ra.summary) == without_timing(rb.summary)
    for name in ra.fields:
        for t in ra.snapshot_times:
            assert same(ra.field(name, t), rb.field(name, t)), (name, t)
    for col in ra.history:
        assert same(ra.history[col], rb.history[col]), col
    return ra


def test_listed_beside_the_cpp_plugins():
    p = pdlab.plugins()
    assert {"py_exponential", "py_power", "exponential", "linear"} <= set(p["gradient"])
    assert {"py_average", "py_midpoint", "average"} <= set(p["bond"])


def test_python_exponential_equals_cpp_bit_for_bit():
    cpp = pdlab.Experiment(RS, set={**COARSE_FULL, "material.gradient": "exponential"})
    py = pdlab.Experiment(RS, set={**COARSE_FULL, "material.gradient": "py_exponential"})
    res = runs_equal(cpp, py)
    assert res.summary["broken_bonds"] > 0  # the crack grew: the comparison covers fracture


def test_python_bond_rules_equal_cpp_bit_for_bit():
    runs_equal(pdlab.Experiment(RS, set={**COARSE, "model.bond": "average"}),
               pdlab.Experiment(RS, set={**COARSE, "model.bond": "py_average"}))
    runs_equal(pdlab.Experiment(RS, set={**COARSE, "model.bond": "midpoint"}),
               pdlab.Experiment(RS, set={**COARSE, "model.bond": "py_midpoint"}))


def test_parameters_are_keyword_arguments():
    # exponent 1: the linear law, t^1 = t exactly
    runs_equal(pdlab.Experiment(RS, set={**COARSE, "material.gradient": "linear"}),
               pdlab.Experiment(RS, set={**COARSE, "material.gradient": "py_power"}))
    seen = set()

    @pdlab.gradient_law("py_record", params={"k": {"default": 3, "kind": int}, "r": 2, "label": "x", "flag": False,
                                             "needed": float})
    def rec(p0, p1, t, k, r, label, flag, needed):
        seen.add((type(k), k, type(r), r, label, flag, needed))
        return p0 + (p1 - p0) * t
    pdlab.Experiment(RS, set={**COARSE, "material.gradient": "py_record", "material.py_record.k": 7,
                              "material.py_record.flag": True, "material.py_record.needed": 0.5}).check()
    assert seen == {(int, 7, float, 2.0, "x", True, 0.5)}
    with pytest.raises(pdlab.InputError, match="needed"):
        pdlab.Experiment(RS, set={**COARSE, "material.gradient": "py_record"})


def test_parameter_errors_are_input_errors():
    with pytest.raises(pdlab.InputError, match="exponent"):
        pdlab.Experiment(RS, set={**COARSE, "material.gradient": "py_power", "material.py_power.exponent": -1.0})
    with pytest.raises(pdlab.InputError, match="expo"):
        pdlab.Experiment(RS, set={**COARSE, "material.gradient": "py_power", "material.py_power.expo": 2.0})


def test_exceptions_of_the_function_are_raised_as_they_are():
    @pdlab.gradient_law("py_broken")
    def broken(p0, p1, t):
        raise ZeroDivisionError("in the law")
    exp = pdlab.Experiment(RS, set={**COARSE, "material.gradient": "py_broken"})
    with pytest.raises(ZeroDivisionError, match="in the law"):
        exp.run()
    with pytest.raises(ZeroDivisionError):
        exp.check()

    @pdlab.bond_rule("py_not_a_pair")
    def bad(a, b):
        return a.E
    with pytest.raises(TypeError, match="expected a pair"):
        pdlab.Experiment(RS, set={**COARSE, "model.bond": "py_not_a_pair"}).check()


def test_a_nonphysical_value_is_the_frameworks_input_error():
    @pdlab.gradient_law("py_negative")
    def neg(p0, p1, t):
        return -p0
    with pytest.raises(pdlab.InputError, match="non-positive"):
        pdlab.Experiment(RS, set={**COARSE, "material.gradient": "py_negative"}).check()


def test_registering_again():
    calls = set()

    @pdlab.gradient_law("py_again")
    def one(p0, p1, t):
        calls.add("one")
        return p0

    @pdlab.gradient_law("py_again")  # the same parameters: the new function replaces the old
    def two(p0, p1, t):
        calls.add("two")
        return p1
    pdlab.Experiment(RS, set={**COARSE, "material.gradient": "py_again"}).check()
    assert calls == {"two"}
    with pytest.raises(ValueError, match="other parameters"):
        pdlab.gradient_law("py_again", params={"k": 1.0})(one)
    with pytest.raises(ValueError, match="exists already"):
        pdlab.gradient_law("exponential")(one)
