"""Gradient laws and bond rules written in Python, registered beside the C++ ones.

A plugin is called at set-up only (each point's material, each bond's constants), never in the
step loop, so a Python one costs set-up time, not step time.
"""
import inspect

from . import _pdlab
from ._toml import literal

_KINDS = {float: "real", int: "integer", bool: "bool", str: "string"}
_registered = {}  # "family/name" -> (function, params): the code a sweep's results depend on


def _kind_of(value):
    """A default's kind: a number is a real (2 reads as 2.0; an integer parameter says
    kind="integer" or int), a bool a bool, a str a string."""
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, (int, float)):
        return "real"
    if isinstance(value, str):
        return "string"
    raise TypeError(f"a parameter default must be a float, int, bool or str, got {value!r}")


def _spec(name, desc):
    """One ParamSpec from a default value, a type (required), or a dict with default, kind,
    unit, doc, min, max, min_exclusive, choices."""
    s = _pdlab.ParamSpec()
    s.name = name
    if isinstance(desc, type):
        if desc not in _KINDS:
            raise TypeError(f"parameter '{name}': expected float, int, bool or str, got {desc.__name__}")
        desc = {"kind": _KINDS[desc]}
    elif not isinstance(desc, dict):
        desc = {"default": desc}
    unknown = set(desc) - {"default", "kind", "unit", "doc", "min", "max", "min_exclusive", "choices"}
    if unknown:
        raise TypeError(f"parameter '{name}': unknown field(s) {', '.join(sorted(unknown))}")
    default = desc.get("default")
    kind = desc.get("kind") or (_kind_of(default) if default is not None else None)
    if kind is None:
        raise TypeError(f"parameter '{name}': give a default or a kind (float, int, bool, str)")
    kind = _KINDS.get(kind, kind)
    s.kind = getattr(_pdlab.ParamKind, kind)
    if default is not None:  # as the file would spell it; a string's as it is (params.cpp)
        s.default = str(default) if kind == "string" else literal(float(default) if kind == "real" else default)
    s.unit = desc.get("unit", "")
    s.doc = desc.get("doc", "")
    if desc.get("min") is not None:
        s.min = float(desc["min"])
    if desc.get("max") is not None:
        s.max = float(desc["max"])
    s.min_exclusive = bool(desc.get("min_exclusive", False))
    s.choices = list(desc.get("choices", []))
    return s


def _register(family, name, fn, params, midpoint, summary, citation):
    if not callable(fn):
        raise TypeError(f"@pdlab.{'gradient_law' if family == 'gradient' else 'bond_rule'}('{name}') decorates a function")
    specs = [_spec(k, v) for k, v in (params or {}).items()]
    doc = (inspect.getdoc(fn) or "").strip().splitlines()
    summary = summary or (doc[0] if doc else f"{fn.__qualname__} (Python)")
    citation = citation or f"Python: {fn.__module__}.{fn.__qualname__}"
    _pdlab.register_python_plugin(family, name, fn, specs, midpoint, summary, citation)
    _registered[f"{family}/{name}"] = (fn, dict(params or {}), midpoint)


def gradient_law(name, params=None, *, summary=None, citation=None):
    """Register fn(at_from, at_to, t, **params) -> value as the gradient law `name`, chosen with
    material.gradient = "name" and its parameters in [material.name] (defaults from `params`).
    Like GradientLaw::value in C++: a property between its value at the low end (t = 0) and the
    high end (t = 1) of the graded axis."""
    if callable(name):  # @pdlab.gradient_law without arguments: the function's name
        fn = name
        _register("gradient", fn.__name__, fn, None, False, None, None)
        return fn

    def decorate(fn):
        _register("gradient", name, fn, params, False, summary, citation)
        return fn
    return decorate


def bond_rule(name, params=None, *, midpoint=False, summary=None, citation=None):
    """Register fn(a, b, **params) -> (E, G0) as the bond rule `name` (model.bond = "name",
    parameters in [model.name]); a and b are the two points' MaterialProps (E, rho, G0). With
    midpoint=True, fn(a, b, mid, **params) gets the material at the bond's midpoint too."""
    if callable(name):
        fn = name
        _register("bond", fn.__name__, fn, None, False, None, None)
        return fn

    def decorate(fn):
        _register("bond", name, fn, params, bool(midpoint), summary, citation)
        return fn
    return decorate


def code_text():
    """The source of every Python plugin registered so far: part of a sweep's up-to-date key, so
    that a changed Python law reruns the variants."""
    parts = []
    for key in sorted(_registered):
        fn, params, midpoint = _registered[key]
        try:
            src = inspect.getsource(fn)
        except (OSError, TypeError):
            src = getattr(getattr(fn, "__code__", None), "co_code", b"").hex()
        parts.append(f"{key} {params!r} midpoint={midpoint}\n{src}")
    return "\n".join(parts)
