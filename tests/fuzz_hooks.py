"""Schemathesis hooks for the fuzz run (tests/test_fuzz.py): bodies carrying the values that once
slipped through validation or broke the server, besides what the schema itself describes.

Generated from the schema alone, a body holds well-formed values of the declared types; the
inputs that answered 500 or were taken for something they are not were of another kind: a lone
UTF-16 surrogate in a string, an integer of 40 digits, a double at the edge of its range, true
where a number belongs, "yes" where a boolean does, and YAML mission files with ``.inf``, ``.nan``
or a 5,000-digit integer. Half of the generated bodies get one of these at one of their places
(a value, a list item, or a new key), so every operation meets each of them. What schemathesis
cannot send (NaN or Infinity in JSON, lone surrogates, which its own checks cannot encode, bytes
that are not UTF-8, a header twice) the fuzz test sends to every operation by hand.
"""

from __future__ import annotations

import math

import schemathesis
from hypothesis import strategies as st

HOSTILE_VALUES = (True, False, "yes", "1", 10**39, -(10**39), 1e308, -1e308, 1e-320, 5e-324, None, [], {})
#: YAML can write what JSON cannot: these go into mission files sent as YAML (the serializer
#: writes inf as .inf, nan as .nan, a big integer with all its digits)
HOSTILE_YAML_VALUES = (math.inf, -math.inf, math.nan, 10**4999, 10**39, True, 1e308, 1e-320, "yes")
#: whole mission files with those values where a number belongs, for the hand-made cases
HOSTILE_YAML = tuple(
    f"name: hostile\nsteps:\n  - type: {step}\n" for step in (
        "hold\n    duration_s: .inf", "hold\n    duration_s: .nan", "hold\n    duration_s: -.inf",
        "hold\n    duration_s: 1.0e+400", "hold\n    duration_s: " + "9" * 5000,
        'goto\n    depth_m: 0.5\n    label: "\\ud800"', "goto\n    depth_m: yes",
        "hold\n    duration_s: 1\n    timeout_s: 1e308", "gains\n    depth: {b_p: 1e308, d_p: 0.05, mu_p: 0.1, "
        "b_d: 1e-320, d_d: 0.25, mu_d: 0.2}"))
_YAML_TYPES = ("application/yaml", "application/x-yaml", "text/yaml", "text/x-yaml")


def _places(value, path=()):
    """Every place in a document where a value can be put: each value, each list item, and a new
    key of each object."""
    if isinstance(value, dict):
        yield (*path, "unexpected")
        for k, v in value.items():
            yield (*path, k)
            yield from _places(v, (*path, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield (*path, i)
            yield from _places(v, (*path, i))


def _put(doc, path, new):
    """A copy of ``doc`` with ``new`` at ``path``."""
    if not path:
        return new
    head, rest = path[0], path[1:]
    out = dict(doc) if isinstance(doc, dict) else list(doc)
    out[head] = _put(out[head], rest, new) if rest else new
    return out


def _with_body(case, body):
    case.body = body
    return case


@schemathesis.hook
def flatmap_case(ctx, case):
    body = case.body
    if not isinstance(body, (dict, list)):
        return st.just(case)
    yaml = (case.media_type or "").split(";")[0].strip().lower() in _YAML_TYPES
    places = list(_places(body))
    if not places:
        return st.just(case)
    values = HOSTILE_YAML_VALUES if yaml else HOSTILE_VALUES
    hostile = st.tuples(st.sampled_from(places), st.sampled_from(values)).map(
        lambda pv: _with_body(case, _put(body, *pv)))
    return st.one_of(st.just(case), hostile)
