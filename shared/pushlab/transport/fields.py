"""Field checks for typed messages, built once from a dataclass's annotations.

Strict JSON types: an ``int`` field takes a non-negative JSON integer (no bool, no float), a
``float`` field a finite number (no bool, no string), a ``str`` field a string; lists have a
bounded length (an exact one where the robot fixes it). Checks are plain functions, one per
field, so the 200 Hz state / command path pays a few µs (no pydantic there).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import MISSING, dataclass
from dataclasses import fields as dataclass_fields
from typing import Any

#: Longest list any stream carries (polygon vertices, pushes of an episode, body names).
MAX_ITEMS = 256

Check = Callable[[Any], bool]


def is_num(x: Any) -> bool:
    """A finite JSON number (int or float, not bool)."""
    return (type(x) is float and math.isfinite(x)) or type(x) is int


def is_count(v: Any) -> bool:
    """A non-negative JSON integer (not bool)."""
    return type(v) is int and v >= 0


def is_nums(v: Any, n: int | None = None) -> bool:
    """A list of finite numbers (of length ``n``, else at most ``MAX_ITEMS``): one ``sum`` in C
    instead of a Python loop (strings, None, lists and dicts make it raise; NaN / inf make the
    total non-finite); bools, which ``sum`` takes as numbers, are refused by their type."""
    if type(v) is not list or (len(v) != n if n is not None else len(v) > MAX_ITEMS):
        return False
    try:
        ok = math.isfinite(sum(v))
    except TypeError:
        return False
    return ok and bool not in map(type, v)


def is_vectors(v: Any, dim: int, n: int | None = None, n_max: int = MAX_ITEMS) -> bool:
    """A list of ``dim``-vectors of finite numbers: exactly ``n`` of them, else 1 to ``n_max``."""
    if type(v) is not list or (len(v) != n if n is not None else not 1 <= len(v) <= n_max):
        return False
    return all(is_nums(x, dim) for x in v)


def _list_of(item: Check, n: int | None) -> Check:
    def check(v: Any) -> bool:
        if type(v) is not list or (len(v) != n if n is not None else len(v) > MAX_ITEMS):
            return False
        return all(item(x) for x in v)

    return check


def _str(v: Any) -> bool:
    return type(v) is str


def _bool(v: Any) -> bool:
    return type(v) is bool


def _dict(v: Any) -> bool:
    return type(v) is dict


_BASE: dict[str, Callable[[int | None], Check]] = {
    "int": lambda n: is_count,
    "float": lambda n: is_num,
    "str": lambda n: _str,
    "bool": lambda n: _bool,
    "dict": lambda n: _dict,
    "list[float]": lambda n: lambda v: is_nums(v, n),
    "list[str]": lambda n: _list_of(_str, n),
    "list[bool]": lambda n: _list_of(_bool, n),
    "list[dict]": lambda n: _list_of(_dict, n),
    "list[list[float]]": lambda n: _list_of(is_nums, n),
    "list[list[float]|None]": lambda n: _list_of(lambda x: x is None or is_nums(x), n),
}


def check_for(annotation: str, length: int | None = None, extra: dict[str, Check] | None = None) -> Check:
    """The check of one annotation (``"list[float] | None"`` etc.); ``extra`` names further types."""
    a = annotation.replace(" ", "")
    nullable = a.endswith("|None")
    a = a.removesuffix("|None")
    if extra and a in extra:
        base = extra[a]
    elif a in _BASE:
        base = _BASE[a](length)
    else:
        raise TypeError(f"no check for the annotation {annotation!r}")
    return (lambda v: v is None or base(v)) if nullable else base


@dataclass(frozen=True)
class Row:
    name: str
    check: Check
    required: bool
    convert: Callable[[Any], Any] | None = None  # e.g. nested objects into their dataclasses


def table(cls: type, lengths: dict[str, int] | None = None, extra: dict[str, Check] | None = None,
          convert: dict[str, Callable[[Any], Any]] | None = None,
          checks: dict[str, Check] | None = None) -> tuple[Row, ...]:
    """One row per dataclass field: its check, whether it is required, how to convert it.

    ``checks`` gives a field's own check by name (e.g. the exact shape of a nested list), in
    place of the one its annotation and ``lengths`` give."""
    lengths, convert, checks = lengths or {}, convert or {}, checks or {}
    return tuple(
        Row(f.name, checks.get(f.name) or check_for(str(f.type), lengths.get(f.name), extra),
            f.default is MISSING and f.default_factory is MISSING, convert.get(f.name))
        for f in dataclass_fields(cls)
    )
