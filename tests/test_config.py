"""Strict typed configuration: unknown keys, types, overrides, and the TOML round trip."""

import tomllib
from dataclasses import dataclass, field

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hil.errors import ScenarioError
from hil.scenario.toml_io import apply_overrides, dump_toml, load_typed, parse_value


@dataclass(frozen=True)
class Inner:
    rate_hz: float = 50.0
    kind: str = "ekf"
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    limit: float | None = None


@dataclass(frozen=True)
class Outer:
    seed: int = 0
    quiet: bool = False
    inner: Inner = field(default_factory=Inner)
    windows: tuple[Inner, ...] = ()


def test_unknown_key_is_named_with_a_suggestion():
    expected = r"unknown key 'inner.rate_hx' \(did you mean 'rate_hz'\?\)"
    with pytest.raises(ScenarioError, match=expected):
        load_typed(Outer, {"inner": {"rate_hx": 3}})


def test_source_is_named_once():
    with pytest.raises(ScenarioError) as info:
        load_typed(Outer, {"inner": {"kind": 3}}, source="my.toml")
    assert str(info.value) == "my.toml: inner.kind must be a string, got 3"


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"seed": 1.5}, "seed must be an integer"),
        ({"seed": True}, "seed must be an integer"),
        ({"quiet": 1}, "quiet must be true or false"),
        ({"inner": {"rate_hz": "fast"}}, "inner.rate_hz must be a number"),
        ({"inner": {"pose": [1, 2]}}, r"inner.pose must be a list of 3 values, got 2"),
        ({"inner": {"pose": [1, "a", 2]}}, r"inner.pose\[1\] must be a number"),
        ({"inner": 3}, "inner must be a table"),
    ],
)
def test_wrong_types_are_named(data, message):
    with pytest.raises(ScenarioError, match=message):
        load_typed(Outer, data)


@dataclass(frozen=True)
class Required:
    kp: float
    ki: float


@dataclass(frozen=True)
class WithDefaults:
    gains: Required = field(default_factory=lambda: Required(kp=0.7, ki=20.0))
    extra: Required | None = None


def test_a_partial_table_keeps_the_rest_of_the_fields_default():
    cfg = load_typed(WithDefaults, {"gains": {"kp": 1.5}})
    assert cfg.gains == Required(kp=1.5, ki=20.0)
    with pytest.raises(ScenarioError, match=r"missing key 'extra\.ki'"):
        load_typed(WithDefaults, {"extra": {"kp": 1.5}})


def test_numbers_accept_integers_and_tuples_accept_lists():
    cfg = load_typed(Outer, {"inner": {"rate_hz": 20, "pose": [1, 2, 3.5], "limit": 2}})
    assert cfg.inner.rate_hz == 20.0 and isinstance(cfg.inner.rate_hz, float)
    assert cfg.inner.pose == (1.0, 2.0, 3.5)
    assert cfg.inner.limit == 2.0


def test_overrides_parse_toml_values_and_bare_words():
    data: dict = {}
    apply_overrides(
        data,
        ["inner.pose=[0.5, 0.3, 1.57]", "seed=7", "inner.kind=ukf", "quiet=true"],
        cls=Outer,
    )
    cfg = load_typed(Outer, data)
    assert cfg.inner.pose == (0.5, 0.3, 1.57)
    assert cfg.seed == 7 and cfg.quiet is True and cfg.inner.kind == "ukf"


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("inner.rat_hz=3", r"unknown key 'inner.rat_hz' \(did you mean 'inner.rate_hz'\?\)"),
        ("seed", "expected KEY=VALUE"),
        ("seed.x=1", "'seed' is not a table"),
        # no bare word opens with [ { or a quote: an unclosed one is a TOML error, not a string
        ("inner.pose=[1,2", r"inner.pose: '\[1,2' is not a valid TOML value \(Unclosed array\)"),
        ("inner.kind={a=1", r"inner.kind: '\{a=1' is not a valid TOML value"),
        ('inner.kind="ukf', "is not a valid TOML value \\(Unterminated string\\)"),
    ],
)
def test_bad_overrides_are_named(item, message):
    with pytest.raises(ScenarioError, match=message):
        apply_overrides({}, [item], cls=Outer)


def test_dump_round_trips_every_key():
    cfg = Outer(
        seed=3,
        inner=Inner(rate_hz=30.0, kind='a "quoted" \\ word', limit=1.5),
        windows=(Inner(rate_hz=1.0), Inner(kind="x")),
    )
    text = dump_toml(cfg, header="a header\nline two")
    assert text.startswith("# a header\n# line two\n")
    assert load_typed(Outer, tomllib.loads(text)) == cfg


def test_dump_keeps_unset_optional_keys_visible():
    text = dump_toml(Outer())
    assert "# limit =" in text
    assert load_typed(Outer, tomllib.loads(text)) == Outer()


@given(st.floats(allow_nan=False, allow_infinity=False) | st.integers(-(2**62), 2**62))
def test_parse_value_round_trips_numbers(x):
    assert parse_value(repr(x)) == x
