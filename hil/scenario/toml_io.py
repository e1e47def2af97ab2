"""Typed configuration from TOML: strict loading into dataclasses, ``--set`` overrides, TOML output.

A configuration is a tree of frozen dataclasses whose fields carry type hints (float, int, bool,
str, tuples of those, ``X | None`` and nested dataclasses). :func:`load_typed` builds one from a
mapping and rejects unknown keys with a "did you mean" suggestion; :func:`apply_overrides` applies
``KEY=VALUE`` strings whose values are TOML values (a bare word is a string); :func:`dump_toml`
writes any such tree back as TOML, every key included, so a printed scenario can be edited and run.
"""

from __future__ import annotations

import dataclasses
import difflib
import enum
import functools
import math
import types
import typing
from collections.abc import Mapping
from typing import Annotated, Any, TypeVar

from hil.checks import did_you_mean
from hil.errors import ParameterError, ScenarioError
from hil.scenario import toml_text

T = TypeVar("T")

#: A float field that may also be ``inf`` (a limit that can be absent, e.g. a speed limit);
#: every other float must be finite.
Limit = Annotated[float, "inf allowed"]

#: How a scenario writes "no value" for an optional key whose default is a value (TOML has no
#: null), e.g. ``workspace = "none"``.
NONE = "none"

#: TOML basic-string escapes (the TOML 1.0 spec); other control characters become \uXXXX.
_ESCAPES = {
    "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r", '"': '\\"', "\\": "\\\\",
}  # fmt: skip


def load_typed(
    cls: type[T], data: Mapping[str, Any], where: str = "", source: str = "", base: T | None = None
) -> T:
    """Build dataclass ``cls`` from ``data``, strictly.

    A key missing from ``data`` takes its value from ``base`` when given, else the field's
    default. A nested table given in part keeps the other keys of the field's default (so
    ``--set firmware.gains.kp=1`` keeps the default ``ki``); a nested dataclass without a
    default needs all its required keys.

    Parameters
    ----------
    cls : dataclass type
    data : mapping of field name to value (as parsed from TOML)
    where : dotted key prefix for error messages (e.g. ``"controller"``)
    source : file or scenario name for error messages
    base : cls instance or None
        Where missing keys come from, instead of the field defaults.

    Raises
    ------
    ScenarioError
        On an unknown key (with the closest known one), a missing required key or a value of the
        wrong type; the message names the full dotted key.
    """
    if not isinstance(data, Mapping):
        what = where or "scenario"
        raise ScenarioError(_msg(source, f"{what} must be a table, got {_show(data)}"))
    hints = _hints(typing.cast(type, cls), True)  # type[T] is hashable, as every class
    known = {f.name: f for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
    for key in data:
        if key not in known:
            hint = did_you_mean(key, known)
            raise ScenarioError(_msg(source, f"unknown key {_join(where, key)!r}{hint}"))
    kwargs = {}
    for name, f in known.items():
        key = _join(where, name)
        if name in data:
            value, hint = data[name], _strip_optional(hints[name])
            default = getattr(base, name) if base is not None else _field_default(f)
            if isinstance(value, Mapping) and dataclasses.is_dataclass(default):
                kwargs[name] = load_typed(hint, value, key, source, base=default)
            else:
                kwargs[name] = _convert(hints[name], value, key, source)
        elif base is not None:
            kwargs[name] = getattr(base, name)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ScenarioError(_msg(source, f"missing key {key!r}"))
    try:
        return cls(**kwargs)
    except ParameterError as exc:  # a check of the section's own class: name it in full
        raise ScenarioError(_msg(source, _in_section(where, str(exc), known))) from None
    except ScenarioError as exc:
        raise ScenarioError(_msg(source, str(exc))) from None


def _field_default(f: dataclasses.Field) -> Any:
    """The default value of field ``f`` (its factory called), or None without one."""
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None


def apply_overrides(data: dict[str, Any], overrides: list[str], cls: type | None = None) -> None:
    """Apply ``KEY=VALUE`` overrides to the raw mapping ``data`` in place.

    ``VALUE`` is parsed as a TOML value (``20``, ``[0.5, 0.3, 1.57]``, ``true``, ``"text"``); a
    bare word that is not valid TOML is taken as a string, so ``controller.kind=pure_pursuit``
    works (one that opens ``[``, ``{`` or a quote and is not valid TOML is an error).
    When ``cls`` is given, keys are checked against it first, so a typo is reported with a
    suggestion even when the table does not exist in ``data`` yet.
    """
    for item in overrides:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(f"--set {item!r}: expected KEY=VALUE, e.g. run.duration=20")
        try:
            value = parse_value(text.strip())
        except ScenarioError as exc:
            raise ScenarioError(f"--set {key}: {exc}") from None
        parts = key.split(".")
        if cls is not None:
            _check_key(cls, parts)
        node = data
        for i, part in enumerate(parts[:-1]):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ScenarioError(f"--set {key}: {'.'.join(parts[: i + 1])!r} is not a table")
            node = child
        node[parts[-1]] = value


def parse_value(text: str) -> Any:
    """A TOML value from a command-line string; a bare word (not valid TOML) is a string.

    Raises
    ------
    ScenarioError
        The value is nested too deep (:data:`hil.scenario.toml_text.MAX_DEPTH`), or it opens
        an array, a table or a quoted string and is not valid TOML.
    """
    return toml_text.parse_value(text)


def dump_toml(obj: Any, header: str = "") -> str:
    """The dataclass tree ``obj`` as TOML: scalars first, then one ``[table]`` per nested dataclass.

    ``None`` values are written as comments (TOML has no null) so every key stays visible.
    """
    lines: list[str] = [f"# {line}" for line in header.splitlines()]
    _dump_table(obj, "", lines)
    return "\n".join(lines).strip("\n") + "\n"


def to_mapping(obj: Any) -> dict[str, Any]:
    """The dataclass tree ``obj`` as plain dicts, lists and scalars (None values dropped)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if value is None:
            continue
        if dataclasses.is_dataclass(value):
            out[f.name] = to_mapping(value)
        elif isinstance(value, tuple):
            out[f.name] = [to_mapping(v) if dataclasses.is_dataclass(v) else v for v in value]
        else:
            out[f.name] = value
    return out


# -- internals --------------------------------------------------------------------------------


def _convert(hint: Any, value: Any, key: str, source: str) -> Any:
    """``value`` (from TOML) as the type ``hint`` of key ``key``, or a ScenarioError."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin is Annotated:
        if hint == Limit and value == math.inf:
            return math.inf
        return _convert(args[0], value, key, source)
    if origin in (types.UnionType, typing.Union):
        return _convert_union(args, value, key, source)
    if origin is typing.Literal:
        if value not in args:
            choices = ", ".join(repr(a) for a in args)
            raise ScenarioError(_msg(source, f"{key} must be one of {choices}, got {_show(value)}"))
        return value
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return load_typed(hint, value, key, source)
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        try:
            return hint(value)
        except ValueError:
            choices = ", ".join(repr(m.value) for m in hint)
            raise ScenarioError(
                _msg(source, f"{key} must be one of {choices}, got {_show(value)}")
            ) from None
    if origin is tuple:
        return _convert_tuple(args, value, key, source)
    return _convert_scalar(hint, value, key, source)


def _convert_union(args: tuple[Any, ...], value: Any, key: str, source: str) -> Any:
    """``X | None`` (``None`` or ``"none"`` for None) or a union tried option by option."""
    options = [a for a in args if a is not type(None)]
    if type(None) in args and (value is None or (value == NONE and str not in options)):
        return None
    errors = []
    for option in options:
        try:
            return _convert(option, value, key, source)
        except ScenarioError as exc:
            errors.append(exc)
    raise errors[0]


def _convert_tuple(args: tuple[Any, ...], value: Any, key: str, source: str) -> tuple:
    """A TOML list as a fixed-length tuple, or as ``tuple[X, ...]``."""
    if not isinstance(value, list | tuple):
        raise ScenarioError(_msg(source, f"{key} must be a list, got {_show(value)}"))
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_convert(args[0], v, f"{key}[{i}]", source) for i, v in enumerate(value))
    if len(value) != len(args):
        raise ScenarioError(
            _msg(source, f"{key} must be a list of {len(args)} values, got {len(value)}")
        )
    pairs = enumerate(zip(args, value, strict=True))
    return tuple(_convert(a, v, f"{key}[{i}]", source) for i, (a, v) in pairs)


def _convert_scalar(hint: Any, value: Any, key: str, source: str) -> Any:
    """A bool, int, finite float or str."""
    if hint is bool:
        if not isinstance(value, bool):
            raise ScenarioError(_msg(source, f"{key} must be true or false, got {_show(value)}"))
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(_msg(source, f"{key} must be an integer, got {_show(value)}"))
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(_msg(source, f"{key} must be a number, got {_show(value)}"))
        if not math.isfinite(value):
            raise ScenarioError(_msg(source, f"{key} must be finite, got {value}"))
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ScenarioError(_msg(source, f"{key} must be a string, got {_show(value)}"))
        return value
    raise TypeError(f"unsupported configuration type {hint!r} for {key}")


def _check_key(cls: type, parts: list[str]) -> None:
    node: Any = cls
    for i, part in enumerate(parts):
        hints = _hints(node, False)
        if part not in hints:
            where = ".".join(parts[:i])
            close = difflib.get_close_matches(part, list(hints), n=1)
            hint = f" (did you mean {_join(where, close[0])!r}?)" if close else ""
            raise ScenarioError(f"--set: unknown key {_join(where, part)!r}{hint}")
        hint = _strip_optional(hints[part])
        if i < len(parts) - 1:
            if not dataclasses.is_dataclass(hint):
                raise ScenarioError(f"--set: {'.'.join(parts[: i + 1])!r} is not a table")
            node = hint


def _strip_optional(hint: Any) -> Any:
    if typing.get_origin(hint) in (types.UnionType, typing.Union):
        options = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(options) == 1:
            return options[0]
    return hint


def _dump_table(obj: Any, prefix: str, lines: list[str]) -> None:
    tables = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            tables.append((f.name, value))
        elif value is None and _field_default(f) is None:
            lines.append(f"# {f.name} =  (not set)")
        elif value is None:  # not the default: say so, as the loader reads it back
            lines.append(f'{f.name} = "{NONE}"')
        else:
            lines.append(f"{f.name} = {toml_value(value)}")
    for name, value in tables:
        lines.append("")
        lines.append(f"[{_join(prefix, name)}]")
        _dump_table(value, _join(prefix, name), lines)


def toml_value(value: Any) -> str:
    """``value`` (a scalar, an enum, a list, a dataclass) written as a TOML value."""
    if isinstance(value, enum.Enum):
        value = value.value
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return '"' + "".join(_escape(c) for c in value) + '"'
    if isinstance(value, tuple | list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if dataclasses.is_dataclass(value):
        items = (f"{k} = {toml_value(v)}" for k, v in to_mapping(value).items())
        return "{" + ", ".join(items) + "}"
    raise TypeError(f"cannot write {value!r} as TOML")


def _in_section(where: str, message: str, fields: Mapping[str, Any]) -> str:
    """``message`` of a check inside section ``where``: a message that starts with a field's
    name (``rate_hz must be > 0 Hz``) names it as ``where.rate_hz``; one that names its key in
    full (``faults.drop must be ...`` in ``faults``) is left as it is; any other is
    prefixed ``where:``."""
    if not where or message.startswith((f"{where}.", f"{where}[")):
        return message
    head = message.split(" ", 1)[0].split("[", 1)[0].split(".", 1)[0].rstrip(":")
    return _join(where, message) if head in fields else f"{where}: {message}"


def _escape(char: str) -> str:
    """``char`` as it stands in a TOML basic string."""
    if char in _ESCAPES:
        return _ESCAPES[char]
    return f"\\u{ord(char):04X}" if ord(char) < 0x20 or ord(char) == 0x7F else char


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _msg(source: str, text: str) -> str:
    return text if not source or text.startswith(f"{source}:") else f"{source}: {text}"


def _show(value: Any) -> str:
    return repr(value) if not isinstance(value, dict) else "a table"


@functools.cache
def _hints(cls: type, annotated: bool) -> dict[str, Any]:
    """The type hints of dataclass ``cls``, ``Annotated`` kept when ``annotated``; evaluated
    once per class (read them, never change them)."""
    return typing.get_type_hints(cls, include_extras=annotated)
