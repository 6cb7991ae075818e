"""Python values as TOML literals, for --set style overrides ("key=literal")."""
import json
import math
import numbers
import re

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def literal(v):
    """The TOML literal of a bool, number, string, sequence or dict (nested alike)."""
    if isinstance(v, bool) or type(v).__name__ == "bool_":
        return "true" if v else "false"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        f = float(v)
        if math.isnan(f):
            return "nan"
        return repr(f)  # the shortest text that reads back as the same double; "inf", "-inf"
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string: the same escapes
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{key(k)} = {literal(x)}" for k, x in v.items()) + " }"
    if hasattr(v, "__iter__"):
        return "[" + ", ".join(literal(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} ({type(v).__name__}) as a TOML value")


def key(k):
    return k if _BARE_KEY.match(k) else json.dumps(k)


def overrides(set_):
    """--set strings from a dict {"dotted.key": value}, a list of "key=value" strings (the
    command line's syntax, passed as they are) or of (key, value) pairs, or one string."""
    if set_ is None:
        return []
    if isinstance(set_, str):
        return [set_]
    if isinstance(set_, dict):
        return [f"{k}={literal(v)}" for k, v in set_.items()]
    out = []
    for item in set_:
        out.append(item if isinstance(item, str) else f"{item[0]}={literal(item[1])}")
    return out
