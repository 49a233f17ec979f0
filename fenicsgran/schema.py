"""Config field declarations and their checks; imports nothing of the package.

Every config dataclass field (of the problems, the models, the solver) is
declared with :func:`bounds`: its allowed range or choices and a one-line doc.
:func:`check_fields` checks a built dataclass against them, :func:`require`
states a cross-field condition.  Both raise :class:`ConfigError`, whose
message is one line naming the key, the value and what is allowed; the
command line turns it into exit code 2.  This module sits at the bottom of
the import graph so that materials, problems and :mod:`fenicsgran.config`
can all use it without importing each other.
"""
from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import field


class ConfigError(ValueError):
    """A bad configuration value; the message is one line naming the key."""


def bounds(lo: float = -math.inf, hi: float = math.inf, *, lo_open: bool = False,
           hi_open: bool = False, doc: str = "", choices: typing.Sequence | None = None,
           default=dataclasses.MISSING):
    """A dataclass field whose value must lie in [lo, hi] (open ends as flagged)."""
    meta = {"lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open, "doc": doc,
            "choices": tuple(choices) if choices else None}
    return field(default=default, metadata=meta)


def _interval(meta) -> str:
    left = "(" if meta["lo_open"] else "["
    right = ")" if meta["hi_open"] else "]"
    return f"{left}{meta['lo']:g}, {meta['hi']:g}{right}"


def check_fields(section: str, obj) -> None:
    """Check every bounded field of a config dataclass; raise ConfigError on the first bad one."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        meta = f.metadata
        key = f"{section}.{f.name}"
        if meta.get("choices"):
            if value not in meta["choices"]:
                raise ConfigError(f"{key} = {value!r} is not one of {list(meta['choices'])}")
            continue
        if "lo" not in meta or isinstance(value, (str, bool)) or value is None:
            continue
        if not isinstance(value, (int, float)) or math.isnan(value):
            raise ConfigError(f"{key} = {value!r} is not a number; allowed range {_interval(meta)}")
        lo, hi = meta["lo"], meta["hi"]
        below = value <= lo if meta["lo_open"] else value < lo
        above = value >= hi if meta["hi_open"] else value > hi
        if below or above:
            raise ConfigError(f"{key} = {value!r} is outside the allowed range {_interval(meta)}")


def require(condition: bool, message: str) -> None:
    """Raise ConfigError(message) unless condition holds (cross-field checks)."""
    if not condition:
        raise ConfigError(message)
