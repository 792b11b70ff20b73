"""The rule condition language: parsing, evaluation, explanation and the inputs it rejects."""

from __future__ import annotations

import math
import re

import pytest
from hypothesis import given, reject
from hypothesis import strategies as st

from sa_rules.common import ArmState
from sa_rules.conditions import (
    MAX_DEPTH,
    MAX_LENGTH,
    Condition,
    ConditionError,
    WhyNot,
    _Checker,
    _generate,
    _Parser,
)
from sa_rules.facts import FIELD_TYPES

# A small vocabulary for evaluation tests; the rejection tests use the real one (FIELD_TYPES).
F = {"p": bool, "q": bool, "r": bool, "x": float, "y": float, "n": int, "arm": ArmState}
ARM_CHOICES = "['safe_locomotion', 'loaded_transport', 'waiting', 'sensing']"


def facts(**values):
    base = {
        "p": False,
        "q": False,
        "r": False,
        "x": 0.0,
        "y": 0.0,
        "n": 0,
        "arm": ArmState.SAFE_LOCOMOTION,
    }
    base.update(values)
    return base


def ev(text, **values):
    return Condition(text, F)(facts(**values))


def rejects(text, message, fields=FIELD_TYPES):
    """Assert that ``text`` is rejected with exactly ``message``."""
    with pytest.raises(ConditionError, match="^" + re.escape(message) + "$"):
        Condition(text, fields)


# --------------------------------------------------------------------------- precedence


def test_and_binds_tighter_than_or():
    """`p or q and r` reads as `p or (q and r)`."""
    assert ev("p or q and r", p=True) is True


def test_not_binds_tighter_than_and():
    """`not p and q` reads as `(not p) and q`."""
    assert ev("not p and q") is False


def test_not_binds_tighter_than_or():
    """`not p or q` reads as `(not p) or q`."""
    assert ev("not p or q", p=True, q=True) is True


def test_not_covers_a_whole_comparison():
    """`not x > 1` negates the comparison."""
    assert ev("not x > 1", x=2.0) is False
    assert ev("not x > 1", x=0.5) is True


def test_parentheses_override_precedence():
    """`(p or q) and r` groups the `or` first."""
    assert ev("(p or q) and r", p=True) is False


def test_double_not():
    """`not not p` is `p`."""
    assert ev("not not p", p=True) is True


# --------------------------------------------------------------------------- comparisons and arithmetic


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("x == 2", True),
        ("x != 2", False),
        ("x < 2", False),
        ("x <= 2", True),
        ("x > 2", False),
        ("x >= 2", True),
    ],
)
def test_comparison_operators(text, expected):
    """Each comparison operator compares numbers."""
    assert ev(text, x=2.0) is expected


def test_integer_field_compares_with_number_literal():
    """An int field equals the matching number literal."""
    assert ev("n == 2", n=2) is True


def test_field_against_field():
    """Two number fields compare with each other."""
    assert ev("x < y", x=1.0, y=1.5) is True


@pytest.mark.parametrize(
    "text",
    [
        "1 + 2 * 3 == 7",
        "(1 + 2) * 3 == 9",
        "10 - 4 - 3 == 3",
        "8 / 4 / 2 == 1",
        "-2 * 3 == -6",
        "- -2 == 2",
    ],
)
def test_arithmetic_precedence_and_associativity(text):
    """`*` and `/` bind tighter than `+` and `-`; all are left-associative; unary minus works."""
    assert Condition(text, F).constant is True


def test_arithmetic_on_fields():
    """Arithmetic reads field values."""
    assert ev("x * 2 - y == 5", x=3.0, y=1.0) is True


def test_division_by_zero_is_signed_infinity():
    """x / 0 is +inf for positive x and -inf for negative x, never an exception."""
    assert ev("x / y > 1000000000", x=1.0, y=0.0) is True
    assert ev("x / y < -1000000000", x=-1.0, y=0.0) is True


def test_zero_divided_by_zero_is_zero():
    """0 / 0 evaluates to 0."""
    assert ev("x / y == 0", x=0.0, y=0.0) is True


def test_abs():
    """abs() takes one number."""
    assert ev("abs(x - 3) == 1", x=2.0) is True


def test_min_and_max_take_several_arguments():
    """min() and max() take two or more numbers."""
    assert ev("min(x, y, 5) == y", x=3.0, y=1.0) is True
    assert ev("max(x, y, 5) == 5", x=3.0, y=1.0) is True


# --------------------------------------------------------------------------- enums, lists, literals


def test_enum_equality_with_string_literal():
    """An enum field equals its value's YAML spelling."""
    assert ev("arm == 'sensing'", arm=ArmState.SENSING) is True
    assert ev("arm != 'sensing'", arm=ArmState.SENSING) is False


def test_enum_literal_on_left():
    """The literal may stand on the left of `==`."""
    assert ev("'waiting' == arm", arm=ArmState.WAITING) is True


def test_in_list_of_enum_values():
    """`in [...]` is true for a listed enum value and false for an unlisted one."""
    assert ev("arm in ['sensing', 'waiting']", arm=ArmState.WAITING) is True
    assert ev("arm in ['sensing', 'waiting']", arm=ArmState.LOADED_TRANSPORT) is False


def test_in_list_of_numbers():
    """`in [...]` works on numbers, including an int field."""
    assert ev("n in [1, 2]", n=2) is True
    assert ev("n in [1, 2]", n=3) is False


def test_in_accepts_double_quoted_strings_and_trailing_comma():
    """Strings may be double-quoted and the list may end with a comma."""
    assert ev('arm in ["sensing",]', arm=ArmState.SENSING) is True


def test_true_and_false_literals():
    """`true` and `false` are boolean literals usable against boolean fields."""
    assert ev("p == true", p=True) is True
    assert ev("p == false", p=True) is False
    assert ev("not false") is True


# --------------------------------------------------------------------------- constant, paths


@pytest.mark.parametrize(
    ("text", "value"),
    [("true", True), ("false", False), ("1 + 1 == 2", True), ("false or 1 > 2", False)],
)
def test_constant_of_field_free_condition(text, value):
    """A condition reading no field reports its value as `constant`."""
    assert Condition(text, F).constant is value


def test_constant_is_none_when_a_field_is_read():
    """A condition that reads a field is not constant, even if `true` is in it."""
    assert Condition("p or true", F).constant is None


def test_paths_are_listed_once_in_order():
    """`paths` lists the fields read, first occurrence first, without duplicates."""
    assert Condition("x > y and p and x < 3", F).paths == ["x", "y", "p"]


# --------------------------------------------------------------------------- why_not


def test_why_not_is_none_when_condition_holds():
    """A true condition has no failing clause."""
    assert Condition("p and q", F).why_not(facts(p=True, q=True)) is None


def test_why_not_names_first_failing_clause_of_and_chain():
    """Of several false clauses, the first is reported with the value it read."""
    assert Condition("p and q and r", F).why_not(facts(p=True)) == WhyNot("q", {"q": False})


def test_why_not_reports_comparison_values():
    """A failing comparison reports every field it read, once."""
    why = Condition("p and x + x > y", F).why_not(facts(p=True, x=1.0, y=5.0))
    assert why == WhyNot("x + x > y", {"x": 1.0, "y": 5.0})


def test_why_not_keeps_parentheses_of_a_group():
    """A failing parenthesised `or` group is reported with its parentheses and all its values."""
    why = Condition("p and (q or x > 1)", F).why_not(facts(p=True, x=0.5))
    assert why == WhyNot("(q or x > 1)", {"q": False, "x": 0.5})


def test_why_not_reports_negation():
    """A failing `not` clause is reported with the `not`."""
    assert Condition("p and not q", F).why_not(facts(p=True, q=True)) == WhyNot(
        "not q", {"q": True}
    )


def test_why_not_descends_into_nested_and_group():
    """Inside a parenthesised `and` group the first failing member is reported."""
    why = Condition("p and (q and r)", F).why_not(facts(p=True, q=True))
    assert why == WhyNot("r", {"r": False})


def test_why_not_of_top_level_or_is_whole_condition():
    """A false `or` has no single failing clause, so the whole text is reported."""
    why = Condition("p or x > 1", F).why_not(facts(x=0.0))
    assert why == WhyNot("p or x > 1", {"p": False, "x": 0.0})


def test_why_not_clause_has_no_surrounding_whitespace():
    """The clause is cut from the source text without the spaces around it."""
    why = Condition("  p   and   x > 1  ", F).why_not(facts(p=True))
    assert why.clause == "x > 1"


def test_why_not_render():
    """`render` shows the clause and its values in condition spelling."""
    why = Condition("p and arm == 'sensing' and not q", F).why_not(
        facts(p=True, arm=ArmState.WAITING)
    )
    assert why.render() == "arm == 'sensing'  [arm = 'waiting']"
    assert (
        Condition("p and x > 1.5", F).why_not(facts(p=True, x=0.25)).render()
        == "x > 1.5  [x = 0.25]"
    )


# --------------------------------------------------------------------------- unknown names


def test_unknown_field_suggests_close_name():
    """A misspelt field is rejected with a did-you-mean suggestion."""
    rejects(
        "self.zone.insid",
        "unknown field 'self.zone.insid' (did you mean 'self.zone.inside'?) (at column 1)",
    )


def test_unknown_field_without_close_match_lists_namespace():
    """With no close match, the fields under the same prefix are listed."""
    rejects(
        "zone.xyzzy",
        "unknown field 'zone.xyzzy'; fields under 'zone': zone.capacity, zone.occupants, zone.occupied (at column 1)",
    )


def test_unknown_field_column_points_at_the_field():
    """The column of an error is the 1-based start of the offending field."""
    with pytest.raises(ConditionError) as info:
        Condition("self.loaded and self.lodaed", FIELD_TYPES)
    assert info.value.column == 17
    assert info.value.message == "unknown field 'self.lodaed' (did you mean 'self.loaded'?)"


def test_unknown_enum_value_suggests_close_value():
    """A misspelt enum value is rejected, naming the choices and the closest one."""
    rejects(
        "self.arm == 'sensng'",
        f"'self.arm' is one of {ARM_CHOICES}, not 'sensng' (did you mean 'sensing'?) (at column 13)",
    )


def test_unknown_enum_value_in_list():
    """A misspelt enum value inside `in [...]` is rejected at its own column."""
    rejects(
        "self.arm in ['waiting', 'sensng']",
        f"'self.arm' is one of {ARM_CHOICES}, not 'sensng' (did you mean 'sensing'?) (at column 25)",
    )


def test_unknown_function():
    """A function outside abs/min/max is rejected with the list of available ones."""
    rejects(
        "abss(self.urgency) > 1",
        "unknown function 'abss' (did you mean 'abs'?); available: abs, min, max (at column 1)",
    )


@pytest.mark.parametrize(
    ("text", "name"),
    [("__import__(1)", "__import__"), ("eval('1')", "eval"), ("exec('x')", "exec")],
)
def test_python_builtins_are_not_functions(text, name):
    """Python builtins such as __import__ and eval are unknown functions."""
    rejects(text, f"unknown function '{name}'; available: abs, min, max (at column 1)")


def test_dunder_attribute_on_namespace_is_an_unknown_field():
    """`self.__class__` is just an unknown field name, never an attribute lookup."""
    with pytest.raises(ConditionError, match=r"^unknown field 'self\.__class__'"):
        Condition("self.__class__", FIELD_TYPES)


def test_dunder_attribute_on_name_is_an_unknown_field():
    """`x.__dict__` is an unknown field, with no suggestion."""
    rejects("x.__dict__", "unknown field 'x.__dict__' (at column 1)", F)


def test_attribute_of_parenthesised_value_is_a_syntax_error():
    """`().__class__` does not tokenise past the `.`."""
    rejects("().__class__", "unexpected character '.' (at column 3)", F)


def test_statement_separator_is_rejected():
    """A `;` cannot smuggle a second statement."""
    rejects("self.loaded; import os", "unexpected character ';' (at column 12)")


# --------------------------------------------------------------------------- type errors


def test_boolean_plus_number():
    """Arithmetic on a boolean field is rejected."""
    rejects("self.loaded + 1 > 0", "'+' needs numbers; 'self.loaded' is boolean (at column 1)")


def test_number_compared_with_enum_field():
    """A number field cannot be compared with an enum field."""
    rejects(
        "self.urgency == self.arm",
        f"cannot compare 'self.urgency' (number) with 'self.arm' (one of {ARM_CHOICES}) (at column 1)",
    )


def test_number_compared_with_string_literal():
    """A number field cannot be compared with a string."""
    rejects(
        "self.urgency == 'sensing'",
        "'self.urgency' is number, cannot compare it with 'sensing' (at column 17)",
    )


def test_boolean_compared_with_number_literal():
    """A boolean field cannot be compared with a number."""
    rejects("self.loaded == 1", "'self.loaded' is boolean, cannot compare it with 1 (at column 16)")


def test_enums_of_different_types_cannot_be_compared():
    """The arm state and the action are different enums."""
    rejects(
        "self.arm == self.action",
        f"cannot compare 'self.arm' (one of {ARM_CHOICES}) with 'self.action' "
        "(one of ['proceed', 'yield', 'wait', 'recover', 'back_off']) (at column 1)",
    )


def test_ordering_comparison_on_enum():
    """`<` compares numbers only."""
    rejects(
        "self.urgency < self.arm",
        f"'<' compares numbers; 'self.arm' is one of {ARM_CHOICES} (at column 16)",
    )


def test_not_on_number():
    """`not` needs a boolean operand."""
    rejects("not self.urgency", "'not' needs a boolean; 'self.urgency' is number (at column 5)")


def test_and_with_number():
    """`and` needs booleans on both sides."""
    rejects(
        "self.loaded and self.urgency",
        "'and' needs booleans on both sides; 'self.urgency' is number (at column 17)",
    )


def test_unary_minus_on_boolean():
    """Unary `-` needs a number."""
    rejects("-self.loaded == 1", "'-' needs a number; 'self.loaded' is boolean (at column 2)")


def test_function_on_boolean():
    """abs/min/max take numbers only."""
    rejects(
        "max(self.loaded, 1) > 0", "max() takes numbers, 'self.loaded' is boolean (at column 5)"
    )


def test_abs_arity():
    """abs() takes exactly one argument."""
    rejects("abs(1, 2) > 0", "abs() takes exactly one argument (at column 1)")


def test_min_arity():
    """min() needs at least two arguments."""
    rejects("min(1) > 0", "min() takes at least two arguments (at column 1)")


@pytest.mark.parametrize(
    ("text", "kind"),
    [
        ("self.urgency", "number"),
        ("self.urgency + 1", "number"),
        ("self.arm", f"one of {ARM_CHOICES}"),
    ],
)
def test_non_boolean_condition(text, kind):
    """A condition must evaluate to a boolean; the message has no column."""
    with pytest.raises(
        ConditionError,
        match="^" + re.escape(f"a condition must be true or false, '{text}' is {kind}") + "$",
    ) as info:
        Condition(text, FIELD_TYPES)
    assert info.value.column is None


def test_list_after_in_may_hold_only_literals():
    """`in` takes a list of literals, not fields."""
    rejects("self.arm in [other.arm]", "a list after 'in' may hold only literals (at column 14)")


def test_list_after_in_must_not_be_empty():
    """`in []` is rejected."""
    rejects("self.arm in []", "the list after 'in' is empty (at column 13)")


def test_in_needs_a_list():
    """`in` must be followed by `[`."""
    rejects("self.arm in 'sensing'", "expected '[', found \"'sensing'\" (at column 13)")


# --------------------------------------------------------------------------- syntax errors


def test_unclosed_parenthesis():
    """A missing `)` is reported at the end of the condition."""
    rejects("(self.loaded", "expected ')', found 'end of condition' (at column 13)")


def test_extra_closing_parenthesis():
    """A stray `)` is reported where it stands."""
    rejects("self.loaded)", "unexpected ')' (at column 12)")


@pytest.mark.parametrize(
    ("text", "column"),
    [("self.urgency >", 15), ("self.urgency > 1 +", 19), ("self.loaded and", 16)],
)
def test_trailing_operator(text, column):
    """A condition ending in an operator expects another value."""
    rejects(
        text, f"expected a value, a field or '(' but found 'end of condition' (at column {column})"
    )


def test_doubled_operator():
    """`== ==` is rejected at the second operator."""
    rejects("x == == 1", "expected a value, a field or '(' but found '==' (at column 6)", F)


def test_chained_comparison_is_rejected():
    """Comparisons do not chain."""
    rejects("p == true == false", "unexpected '==' (at column 11)", F)


@pytest.mark.parametrize("text", ["", "   "])
def test_empty_condition(text):
    """An empty or blank condition is rejected."""
    rejects(text, "condition is empty")


# --------------------------------------------------------------------------- limits


def test_condition_at_max_length_is_accepted():
    """A condition of exactly MAX_LENGTH characters compiles."""
    text = "true" + " " * (MAX_LENGTH - 4)
    assert len(text) == MAX_LENGTH
    assert Condition(text, F).constant is True


def test_condition_longer_than_max_length():
    """A condition over MAX_LENGTH characters is rejected before parsing."""
    rejects(
        "p" * (MAX_LENGTH + 1),
        f"condition is {MAX_LENGTH + 1} characters long, at most {MAX_LENGTH}",
        F,
    )


def test_nesting_at_max_depth_is_accepted():
    """MAX_DEPTH nested parentheses compile."""
    text = "(" * MAX_DEPTH + "true" + ")" * MAX_DEPTH
    assert Condition(text, F).constant is True


@pytest.mark.parametrize(
    "text",
    [
        "(" * (MAX_DEPTH + 1) + "true" + ")" * (MAX_DEPTH + 1),
        "not " * (MAX_DEPTH + 1) + "true",
        "-" * (MAX_DEPTH + 1) + "1 > 0",
        "abs(" * (MAX_DEPTH + 1) + "1" + ")" * (MAX_DEPTH + 1) + " > 0",
    ],
    ids=["parens", "not", "minus", "calls"],
)
def test_nesting_deeper_than_max_depth(text):
    """Parentheses, `not`, unary minus and calls all count towards MAX_DEPTH."""
    rejects(text, f"condition is nested more than {MAX_DEPTH} levels deep", F)


def test_largest_number_literal_is_accepted():
    """1e9 is the largest number literal."""
    assert Condition("1e9 == 1000000000", F).constant is True


@pytest.mark.parametrize("literal", ["1e10", "99999999999", "1e999"])
def test_huge_number_literal(literal):
    """Number literals beyond 1e9 (and overflowing ones) are rejected."""
    rejects(f"x > {literal}", f"number {literal} is out of range (|x| ≤ 1e+09) (at column 5)", F)


def test_long_flat_sum_within_length_limit_is_refused_cleanly():
    """A long `1+1+...` chain under MAX_LENGTH is a ConditionError, not a RecursionError."""
    text = "1" + "+1" * 700 + " > 0"
    assert len(text) <= MAX_LENGTH
    with pytest.raises(ConditionError, match="more than 100 operators in one chain"):
        Condition(text, F)


def test_flat_chain_of_45_terms_is_accepted():
    """A flat `+` chain is not nesting: 45 terms compile."""
    assert Condition("1" + "+1" * 44 + " > 0", F)({})


def test_unexpected_character_column_after_blanks():
    """The column of an unexpected character is where the character stands."""
    rejects("p  @", "unexpected character '@' (at column 4)", F)


# --- the generated function against the checker's closures -----------------------------------

_NUMBERS = st.sampled_from(["0", "1", "2.5", "0.25", "1e3", "x", "y", "n"])
_BOOLS = st.sampled_from(["p", "q", "r", "true", "false", "arm == 'sensing'", "'waiting' == arm"])


def _numeric(inner: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    return st.one_of(
        st.tuples(inner, st.sampled_from(["+", "-", "*", "/"]), inner).map(" ".join),
        inner.map(lambda e: f"-{e}"),
        inner.map(lambda e: f"({e})"),
        inner.map(lambda e: f"abs({e})"),
        st.tuples(st.sampled_from(["min", "max"]), inner, inner).map(
            lambda t: f"{t[0]}({t[1]}, {t[2]})"
        ),
    )


NUMERIC = st.recursive(_NUMBERS, _numeric, max_leaves=6)


def _boolean(inner: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    comparison = st.tuples(
        NUMERIC, st.sampled_from(["<", "<=", ">", ">=", "==", "!="]), NUMERIC
    ).map(" ".join)
    return st.one_of(
        comparison,
        st.tuples(inner, st.sampled_from(["and", "or"]), inner).map(" ".join),
        inner.map(lambda e: f"not {e}"),
        inner.map(lambda e: f"({e})"),
        inner.map(lambda e: f"({e}) == p"),
        NUMERIC.map(lambda e: f"{e} in [1, 2.5, 0]"),
        st.just("arm in ['sensing', 'waiting']"),
    )


BOOLEAN = st.recursive(_BOOLS, _boolean, max_leaves=8)
FACT_VALUES = st.fixed_dictionaries(
    {
        "p": st.booleans(),
        "q": st.booleans(),
        "r": st.booleans(),
        "x": st.floats(-3, 3, allow_nan=False) | st.sampled_from([0.0, -0.0, 1.0, 2.5]),
        "y": st.floats(-3, 3, allow_nan=False) | st.sampled_from([0.0, 1.0]),
        "n": st.integers(0, 3),
        "arm": st.sampled_from(list(ArmState)),
    }
)


def _same(a, b) -> bool:
    return a == b or (a != a and b != b)  # NaN (inf - inf) equals NaN here


@given(BOOLEAN, FACT_VALUES)
def test_generated_function_equals_the_closures(text, values):
    """Condition.fn (generated source) and the tree's closures agree, value and type (a
    condition that divides by a constant zero, which no rule file can load, is skipped)."""
    try:
        c = Condition(text, F)
    except ConditionError as exc:
        if "divides by zero" not in str(exc):
            raise
        reject()
    assert c.fn is not c.tree.fn  # the generated form, not the fallback
    fast, reference = c.fn(values), c.tree.fn(values)
    assert _same(fast, reference) and type(fast) is type(reference)


@given(NUMERIC, FACT_VALUES)
def test_generated_arithmetic_equals_the_closures(expr, values):
    """Arithmetic keeps its order of operations bit for bit (flat chains, division by zero).

    The tree is checked but not refused for a divisor that is always 0, which a rule file
    cannot load, so that the generator is tried on those divisions too."""
    tree = _Parser(expr).parse()
    _Checker(expr, F).check(tree)
    fast, reference = _generate(tree)(values), tree.fn(values)
    assert _same(fast, reference) and math.copysign(1, fast) == math.copysign(1, reference)


def test_precedence_survives_generation():
    """Parentheses the tree needs are written, those it does not are dropped, as Python reads them."""
    cases = {
        "not (p and q)": {"p": True, "q": False},
        "not p and q": {"p": False, "q": True},
        "x - (y - 1) > 0": {"x": 0.5, "y": 1.0},
        "-(x + 1) < 0": {"x": 0.0},
        "(x < 1) == p": {"x": 0.0, "p": True},
        "x / y / 2 == 1": {"x": 8.0, "y": 4.0},
        "2 * x / 4 == 1": {"x": 2.0},
    }
    for text, values in cases.items():
        c = Condition(text, F)
        assert c.fn(facts(**values)) == c.tree.fn(facts(**values)) is True, text


def test_a_tree_too_deep_for_python_keeps_its_closures():
    """Nested '/' chains become nested calls deeper than CPython's parser takes: closures run it."""
    group = "1"
    for _ in range(MAX_DEPTH - 1):
        group = f"({group} / 1 / 1 / 1 / 1 / 1 / 1)"
    c = Condition(f"{group} == 1", F)
    assert c.fn is c.tree.fn
    assert c(facts()) is True


def test_generated_source_holds_no_text_of_the_condition():
    """Field paths and literals reach the generated function as constants, never as source."""
    c = Condition("self.arm == 'sensing' and self.x_m < 1.5", FIELD_TYPES)
    code = c.fn.__code__
    assert "sensing" not in repr(code.co_consts) and 1.5 not in code.co_consts
    assert not any("self" in n or "sensing" in n for n in code.co_names + code.co_varnames)
    assert c.fn.__globals__["__builtins__"] == {}


# --------------------------------------------------------------------------- division by zero

# x may be anything, d is declared ≥ 0, k ≥ 1 (the ranges `check` reads from facts.FIELD_RANGES)
RANGES = {"d": (0.0, math.inf), "k": (1.0, math.inf)}
DF = {**F, "d": float, "k": int}


@pytest.mark.parametrize(
    ("text", "divisors"),
    [
        ("x / y > 1", [("y", "x / y", 5)]),
        ("x / d > 1", [("d", "x / d", 5)]),
        ("x / k > 1", []),
        ("x / (d + 0.5) > 1", []),
        ("x / (d - 0.5) > 1", [("(d - 0.5)", "x / (d - 0.5)", 5)]),
        ("x / (abs(y) + 1) > 1", []),
        ("x / abs(y) > 1", [("abs(y)", "x / abs(y)", 5)]),
        ("x / (y * k) > 1", [("(y * k)", "x / (y * k)", 5)]),
        ("x / max(k, y) > 1", []),
        ("x / min(k, y) > 1", [("min(k, y)", "x / min(k, y)", 5)]),
        ("x / 2 > 1", []),
        # a clause that holds before it (in an `and`) or fails before it (in an `or`) guards it
        ("y > 0 and x / y > 1", []),
        ("0 < y and x / y > 1", []),
        ("y < 0 and x / y > 1", []),
        ("y != 0 and x / y > 1", []),
        ("not (y == 0) and x / y > 1", []),
        ("y == 0 or x / y > 1", []),
        ("y <= 0 or x / y > 1", []),
        ("abs(y) > 0.01 and x / y > 1", []),
        ("p and y >= 1 and (q or x / y > 1)", []),
        ("y >= 0 and x / y > 1", [("y", "x / y", 16)]),
        ("y > -1 and x / y > 1", [("y", "x / y", 16)]),
        ("y > 0 or x / y > 1", [("y", "x / y", 14)]),
        ("(y > 0 or p) and x / y > 1", [("y", "x / y", 22)]),
        ("x / y > 1 and y > 0", [("y", "x / y", 5)]),
    ],
)
def test_divisors_that_can_be_zero(text, divisors):
    """A divisor can be 0 when a field it reads can be and no clause evaluated before it
    rules that out; each is reported with its text, its division and its column."""
    found = Condition(text, DF, RANGES).divisors
    assert [(d.text, d.quotient, d.column) for d in found] == divisors


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("x / 0 > 1", "'x / 0' divides by zero (at column 5)"),
        ("0 / 0 > 1", "'0 / 0' divides by zero (at column 5)"),
        (
            "x / (1 - 1) > 1",
            "'x / (1 - 1)' divides by zero: '(1 - 1)' is always 0 here (at column 5)",
        ),
        (
            "x / (y * 0) > 1",
            "'x / (y * 0)' divides by zero: '(y * 0)' is always 0 here (at column 5)",
        ),
        (
            "x / min(0, d) > 1",
            "'x / min(0, d)' divides by zero: 'min(0, d)' is always 0 here (at column 5)",
        ),
        ("y == 0 and x / y > 1", "'x / y' divides by zero: 'y' is always 0 here (at column 16)"),
        (
            "p and abs(y) <= 0 and x / y > 1",
            "'x / y' divides by zero: 'y' is always 0 here (at column 27)",
        ),
        (
            "x > " + " * ".join(["1e9"] * 35),
            "'" + " * ".join(["1e9"] * 35) + "' is inf (numbers must stay within ±1e+09) "
            "(at column 5)",
        ),
    ],
)
def test_a_divisor_that_is_always_zero_is_refused(text, message):
    """Dividing by what is always 0 (or computing inf from constants) fails the load."""
    with pytest.raises(ConditionError) as exc:
        Condition(text, DF, RANGES)
    assert str(exc.value) == message


@pytest.mark.parametrize(
    ("text", "values", "undefined"),
    [
        ("x / y > 1", {"x": 1.0, "y": 0.0}, [("x / y", math.inf, True)]),
        ("x / y < 1", {"x": -2.0, "y": 0.0}, [("x / y", -math.inf, True)]),
        ("x / y == 0", {"x": 0.0, "y": 0.0}, [("x / y", 0.0, True)]),
        ("x / y > 1", {"x": 1.0, "y": 2.0}, []),
        (
            "x / y * 0 > 1",
            {"x": 1.0, "y": 0.0},
            [("x / y", math.inf, True), ("x / y * 0", math.nan, False)],
        ),
        (
            "(x / y) - (x / y) == 0",
            {"x": 1.0, "y": 0.0},
            [("(x / y)", math.inf, True), ("(x / y) - (x / y)", math.nan, False)],
        ),
        ("min(x / y, 5) > 1", {"x": 1.0, "y": 0.0}, [("x / y", math.inf, True)]),
        # what short-circuiting skips is not evaluated, so not reported
        ("y > 0 and x / y > 1", {"x": 1.0, "y": 0.0}, []),
        ("y == 0 or x / y > 1", {"x": 1.0, "y": 0.0}, []),
        ("p or x / y > 1", {"p": False, "x": 1.0, "y": 0.0}, [("x / y", math.inf, True)]),
    ],
)
def test_undefined_values_met_on_the_way(text, values, undefined):
    """`undefined` names each division by 0 and each non-finite number a comparison read,
    as the condition's own evaluation meets them."""
    found = Condition(text, F).undefined(facts(**values))
    got = [(u.expr, u.value, u.by_zero) for u in found]
    assert [(e, b) for e, _, b in got] == [(e, b) for e, _, b in undefined]
    assert all(
        (math.isnan(g) and math.isnan(w)) or g == w
        for (_, g, _), (_, w, _) in zip(got, undefined, strict=True)
    )


@given(st.floats(-5, 5), st.sampled_from([0.0, 0.5, -2.0]), st.booleans())
def test_undefined_evaluates_as_the_condition_does(x, y, p):
    """Tracing a condition for `undefined` never changes its value (same short-circuits)."""
    from sa_rules.conditions import _Tracer

    for text in ("p or x / y > 1", "y != 0 and x / y < 2", "min(x / y, 1) >= abs(x) * 0.5"):
        c = Condition(text, F)
        f = facts(x=x, y=y, p=p)
        tracer = _Tracer(text, f)
        assert bool(tracer.eval(c.tree)) == c(f)
