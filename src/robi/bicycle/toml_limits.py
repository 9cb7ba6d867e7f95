"""Bounds on TOML text, checked in one linear pass before :mod:`tomllib` reads it.

:mod:`tomllib` is quadratic in time and memory on a long dotted key (``a.a.a…`` of 20,000
parts, 40 kB, takes seconds and over a gigabyte) and recursive on nested arrays and inline
tables (600 levels raise :class:`RecursionError`). A bicycle file needs a handful of each, so
text that goes past :data:`MAX_KEY_PARTS` parts in one key, :data:`MAX_NESTING` levels of
arrays and inline tables or :data:`MAX_CHARS` characters is refused, with its line, before
it is parsed.

The scan follows TOML's strings (basic, literal, multi-line) and comments, so a dot or a
bracket inside them does not count, and one outside them cannot hide from the count.
"""

from __future__ import annotations

import tomllib

__all__ = ["MAX_CHARS", "MAX_KEY_PARTS", "MAX_NESTING", "TomlTooComplex", "check_toml_shape",
           "read_toml"]

#: the most parts in one dotted key or table header (``a.b.c`` has 3)
MAX_KEY_PARTS = 32
#: the deepest nesting of arrays and inline tables
MAX_NESTING = 32
#: the longest text, in characters
MAX_CHARS = 1_000_000


class TomlTooComplex(ValueError):
    """TOML text past one of the bounds of :mod:`robi.bicycle.toml_limits`."""


def read_toml(text: str, source: str, error: type[ValueError]) -> dict:
    """Parse TOML text within the bounds; a bad text raises ``error`` naming ``source``.

    The shape first (:func:`check_toml_shape`), then :mod:`tomllib`: what a bicycle file and a
    course file are both read with.
    """
    try:
        check_toml_shape(text)
        return tomllib.loads(text)
    except TomlTooComplex as exc:
        raise error(f"{source}: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not valid TOML: {exc}") from None


def check_toml_shape(text: str) -> None:
    """Refuse TOML text longer, deeper or with longer dotted keys than the bounds allow.

    Parameters
    ----------
    text : str
        The TOML text. It need not be valid TOML: :mod:`tomllib` judges that afterwards.

    Raises
    ------
    TomlTooComplex
        Naming the line, what was found and what is allowed.
    """
    if len(text) > MAX_CHARS:
        raise TomlTooComplex(f"the text has {len(text)} characters; allowed: at most "
                             f"{MAX_CHARS}")
    n, i, line = len(text), 0, 1
    stack: list[str] = []  # open arrays "[" and inline tables "{"
    in_key, parts = True, 1  # a line starts with a key (or a table header)
    while i < n:
        c = text[i]
        if c == '"' or c == "'":
            i, newlines = _skip_string(text, i)
            line += newlines
            continue
        if c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        if c == "\n":
            line += 1
            if not stack:
                in_key, parts = True, 1
        elif in_key:
            if c == ".":
                parts += 1
                if parts > MAX_KEY_PARTS:
                    raise TomlTooComplex(f"line {line}: a dotted key of more than "
                                         f"{MAX_KEY_PARTS} parts; allowed: at most "
                                         f"{MAX_KEY_PARTS}")
            elif c == "=":
                in_key = False
            elif c == "}" and stack and stack[-1] == "{":  # an empty inline table
                stack.pop()
                in_key = False
        elif c in "[{":
            stack.append(c)
            if len(stack) > MAX_NESTING:
                raise TomlTooComplex(f"line {line}: arrays or inline tables nested more than "
                                     f"{MAX_NESTING} deep; allowed: at most {MAX_NESTING}")
            if c == "{":
                in_key, parts = True, 1
        elif c in "]}":
            if stack and stack[-1] == ("[" if c == "]" else "{"):
                stack.pop()
        elif c == "," and stack and stack[-1] == "{":
            in_key, parts = True, 1
        i += 1


def _skip_string(text: str, i: int) -> tuple[int, int]:
    """Skip the string that starts at ``i``: the index after it, and the newlines in it."""
    q = text[i]
    basic = q == '"'
    if text.startswith(q * 3, i):
        j, end = i + 3, q * 3
        k = text.find(end, j)
        if basic:
            # a quote after an odd run of backslashes is escaped
            while k >= 0 and _escaped(text, k, j):
                k = text.find(end, k + 1)
        if k < 0:
            return len(text), text.count("\n", i)
        k += 3
        extra = 0
        while k < len(text) and text[k] == q and extra < 2:  # """" closes after a quote
            k, extra = k + 1, extra + 1
        return k, text.count("\n", i, k)
    j = i + 1
    while j < len(text):
        c = text[j]
        if c == "\n":  # a one-line string cannot span lines: TOML reports it, the line resumes
            return j, 0
        if basic and c == "\\":
            j += 2
            continue
        if c == q:
            return j + 1, 0
        j += 1
    return len(text), 0


def _escaped(text: str, k: int, start: int) -> bool:
    """Tell whether the character at ``k`` follows an odd run of backslashes (from ``start``)."""
    b = k - 1
    while b >= start and text[b] == "\\":
        b -= 1
    return (k - 1 - b) % 2 == 1
