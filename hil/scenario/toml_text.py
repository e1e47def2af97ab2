"""Parsing TOML text: nesting bounded, and errors that name the place, never the content.

``tomllib`` parses nested arrays and inline tables recursively, so a value nested a few hundred
deep raises ``RecursionError`` (a traceback thousands of lines long), and the configuration code
that walks a parsed value recurses too. :func:`parse_document` and :func:`parse_value` turn that
into one line, and refuse anything nested deeper than :data:`MAX_DEPTH` before it is walked.
Some of ``tomllib``'s messages quote the document (a key declared twice, an invalid character);
a file given by mistake may be a secret, so the message says what and where (line and column),
with the quoted text left out.
"""

from __future__ import annotations

import re
import tomllib
from typing import Any

from hil.errors import ScenarioError

MAX_DEPTH = 32
"""Deepest nesting of tables and arrays in a scenario (a scenario uses about 5 levels)."""

_POSITION = re.compile(r"\s*\((at line \d+, column \d+|at end of document)\)\s*$")
# tomllib's messages that quote the document, by how they start, and what to say instead
_QUOTING = {
    "Found invalid character": "an invalid character",
    "Illegal character": "an illegal character",
    "Cannot declare": "a table declared twice",
    "Cannot mutate immutable namespace": "a key set again in an inline table or array",
    "Cannot redefine namespace": "a table defined again",
    "Duplicate inline table key": "a key repeated in an inline table",
}
_QUOTED = re.compile(r"'[^']{4,}'|\"[^\"]{4,}\"|\([^)]*\)")  # longer than a delimiter


def parse_document(text: str, source: str) -> dict[str, Any]:
    """The TOML document ``text`` (from ``source``, named in errors) as a dict.

    Raises
    ------
    ScenarioError
        Not valid TOML (what and where, without the document's content), or nested deeper than
        :data:`MAX_DEPTH`.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {describe(exc)}") from None
    except RecursionError:
        raise ScenarioError(f"{source}: {_too_deep()}") from None
    if depth(data) > MAX_DEPTH:
        raise ScenarioError(f"{source}: {_too_deep()}")
    return data


def parse_value(text: str) -> Any:
    """A TOML value from a command-line string; a bare word (not valid TOML) is a string.

    Raises
    ------
    ScenarioError
        The value is nested deeper than :data:`MAX_DEPTH`, or it opens an array, a table or a
        quoted string (``[``, ``{``, a quote: no bare word) and is not valid TOML (the message
        does not name the key: callers prefix it).
    """
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError as exc:
        if text[:1] in ("[", "{", '"', "'"):
            reason = str(exc).split(" (at ", 1)[0]
            raise ScenarioError(
                f'{text!r} is not a valid TOML value ({reason}), e.g. [0.5, 0.3, 1.57] or "text"'
            ) from None
        return text
    except RecursionError:
        raise ScenarioError(_too_deep()) from None
    if depth(value) > MAX_DEPTH:
        raise ScenarioError(_too_deep())
    return value


def depth(value: Any) -> int:
    """How deeply ``value`` nests dicts and lists (0 for a scalar), found without recursion."""
    deepest = 0
    stack = [(value, 0)]
    while stack:
        item, level = stack.pop()
        if isinstance(item, dict):
            children: Any = item.values()
        elif isinstance(item, list):
            children = item
        else:
            continue
        deepest = max(deepest, level + 1)
        if deepest > MAX_DEPTH:
            return deepest  # deep enough to refuse: no need to walk the rest
        stack.extend((child, level + 1) for child in children)
    return deepest


def describe(exc: tomllib.TOMLDecodeError) -> str:
    """What ``tomllib`` found wrong and where (line and column), without quoting the text."""
    message = " ".join(str(exc).split())
    match = _POSITION.search(message)
    body = message[: match.start()] if match else message
    for start, instead in _QUOTING.items():
        if body.startswith(start):
            body = instead
            break
    else:
        body = _QUOTED.sub("'...'", body)
    return f"{body} ({match.group(1)})" if match else body


def _too_deep() -> str:
    return f"TOML nested too deep: at most {MAX_DEPTH} levels of tables and arrays"
