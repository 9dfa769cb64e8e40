"""One grammar for options written as text (issue 31, item 2): every entry parses
``key=value`` the same way, in ``planning.options``."""

from __future__ import annotations

import pytest

from ptcot_opt.cli.avoid import parse_option
from ptcot_opt.cli.compare import parse_method_option
from ptcot_opt.comparison.campaign import parse_method
from ptcot_opt.exceptions import FormulationError
from ptcot_opt.peers.resolver import parse_value as plugin_value
from ptcot_opt.planning import parse_assignment, parse_spec, parse_value

CASES = [
    ("true", True),
    ("False", False),
    ("none", None),
    ("NULL", None),
    ("5", 5),
    ("-3", -3),
    ("1e-5", 1e-5),
    ("0.25", 0.25),
    ("inf", float("inf")),
    ('{"mu_init": 0.01}', {"mu_init": 0.01}),
    ("[1, 2]", [1, 2]),
    ('"quoted"', "quoted"),
    ("left", "left"),
]


@pytest.mark.parametrize(("text", "value"), CASES)
def test_one_value_grammar_for_every_entry(text: str, value: object) -> None:
    assert parse_value(text) == value
    assert parse_assignment(f"k={text}", "x") == ("k", value)
    assert parse_option(f"k={text}") == ("k", value)  # ptcot avoid -o
    assert parse_method_option(f"m:k={text}") == ("m", "k", value)  # compare --option
    assert parse_spec(f"m:k={text}", "x") == ("m", {"k": value})  # the method suffix
    if not isinstance(value, str) or value == "left":  # the plugin lower-cases its text
        assert plugin_value(text.upper() if text.isalpha() else text) == value


def test_the_method_suffix_keeps_json_values_whole() -> None:
    name, opts = parse_spec('nlp-path:time_limit=5,fatrop={"mu_init": 0.01, "tol": 1e-8}', "x")
    assert name == "nlp-path"
    assert opts == {"time_limit": 5, "fatrop": {"mu_init": 0.01, "tol": 1e-8}}
    _label, method, checked = parse_method('nlp-path:fatrop={"mu_init": 0.01},n_steps=80')
    assert method == "nlp-path" and checked == {"fatrop": {"mu_init": 0.01}, "n_steps": 80}


@pytest.mark.parametrize("bad", ["side", "=3", "a:b"])
def test_bad_assignments_name_their_entry(bad: str) -> None:
    with pytest.raises(FormulationError, match="--option"):
        parse_assignment(bad, "--option")
