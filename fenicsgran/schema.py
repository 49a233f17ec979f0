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
import os
import typing
from dataclasses import field


class ConfigError(ValueError):
    """A bad configuration value; the message is one line naming the key."""


class UnreadKeyError(ConfigError):
    """A key the problem's driver would not read (``key``: ``section.name``); a script that
    passes one set of overrides to several problems may leave it out of this one."""

    def __init__(self, message: str, key: str):
        super().__init__(message)
        self.key = key


MAX_STEPS = 10_000_000
"""Steps above which a run's time span is refused (a step near the time's resolution, or a run
of months)."""


@dataclasses.dataclass(frozen=True)
class When:
    """A condition on another key's value for ``bounds(only_for=...)``, where a list of values
    cannot say it (``When(lambda v: v > 0, "> 0")``: the key is read only then)."""

    test: typing.Callable
    text: str

    def __contains__(self, value) -> bool:
        return bool(self.test(value))


POSITIVE = When(lambda v: v > 0, "> 0")
"""``only_for`` condition: the other key is positive (a zone, a noise, a length switched on)."""


@dataclasses.dataclass(frozen=True)
class SetBy:
    """For ``bounds(set_by=...)``: another key that, when it passes ``when``, sets this key's
    value to ``value(other)`` (described by ``text``); both given must agree to ``rel_tol``."""

    other: str
    value: typing.Callable
    text: str
    when: When = POSITIVE
    rel_tol: float = 1e-6


def bounds(
    lo: float = -math.inf,
    hi: float = math.inf,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    doc: str = "",
    choices: typing.Sequence | None = None,
    only_for: dict | None = None,
    set_by: SetBy | None = None,
    default=dataclasses.MISSING,
):
    """A dataclass field whose value must lie in [lo, hi] (open ends as flagged), or in ``choices``.

    ``only_for``: ``{other_field: allowed values}`` — the key belongs to those
    variants only (e.g. ``{"variant": ("constant_angles",)}``, or a :class:`When` such as
    ``{"weak_zone_size": POSITIVE}``); giving it for another variant is an error, not a
    silently unused value.  ``set_by``: a :class:`SetBy` — another key that overrides this one
    when set; this key given beside it must agree (:func:`check_set_by_keys`).  Numbers must be
    finite whatever the range.
    """
    meta = {
        "lo": lo,
        "hi": hi,
        "lo_open": lo_open,
        "hi_open": hi_open,
        "doc": doc,
        "choices": tuple(choices) if choices else None,
        "only_for": {k: (v if isinstance(v, When) else tuple(v))
                     for k, v in (only_for or {}).items()},
        "set_by": set_by,
    }
    return field(default=default, metadata=meta)


MAX_EXACT_INT = 2**53
"""Largest integer a config value may be (exact as a float; larger ones are typos)."""


def short_repr(value) -> str:
    """A value for a message, a huge integer cut to its first digits."""
    text = repr(value)
    return text if len(text) <= 24 else f"{text[:12]}…({len(text)} digits)"


def _interval(meta) -> str:
    """The allowed range as text; an infinite end is always open ("(0, inf)")."""
    left = "(" if meta["lo_open"] or math.isinf(meta["lo"]) else "["
    right = ")" if meta["hi_open"] or math.isinf(meta["hi"]) else "]"
    return f"{left}{meta['lo']:g}, {meta['hi']:g}{right}"


def field_bounds(obj, name: str) -> tuple:
    """(lo, hi) of the :func:`bounds` field ``name`` of the config dataclass ``obj``."""
    meta = {f.name: f.metadata for f in dataclasses.fields(obj)}[name]
    return meta.get("lo", -math.inf), meta.get("hi", math.inf)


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
        if isinstance(value, int) and abs(value) > MAX_EXACT_INT:
            raise ConfigError(f"{key} = {short_repr(value)} is not a usable number (allowed range "
                              f"{_interval(meta)})")
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(
                f"{key} = {value!r} is not a finite number; allowed range {_interval(meta)}"
            )
        lo, hi = meta["lo"], meta["hi"]
        below = value <= lo if meta["lo_open"] else value < lo
        above = value >= hi if meta["hi_open"] else value > hi
        if below or above:
            raise ConfigError(f"{key} = {value!r} is outside the allowed range {_interval(meta)}")


def check_variant_keys(section: str, obj, given) -> None:
    """Refuse keys the user gave (``given``) of another variant (``bounds(only_for=...)``)."""
    for f in dataclasses.fields(obj):
        if f.name not in given:
            continue
        for other, allowed in f.metadata.get("only_for", {}).items():
            value = getattr(obj, other)
            if value not in allowed:
                which = (allowed.text if isinstance(allowed, When)
                         else "= " + " or ".join(repr(a) for a in allowed))
                raise ConfigError(
                    f"{section}.{f.name} is read only when {section}.{other} {which}, but "
                    f"{section}.{other} = {value!r}: remove it or set {section}.{other}"
                )


def check_set_by_keys(section: str, obj, given) -> None:
    """Refuse a key the user gave (``given``) beside the key that sets it
    (``bounds(set_by=...)``) when the two disagree: the given value would go unused."""
    for f in dataclasses.fields(obj):
        rule = f.metadata.get("set_by")
        if rule is None or f.name not in given:
            continue
        other = getattr(obj, rule.other)
        if other not in rule.when:
            continue
        implied, value = rule.value(other), getattr(obj, f.name)
        if not math.isclose(value, implied, rel_tol=rule.rel_tol):
            raise ConfigError(
                f"{section}.{f.name} = {value!r} and {section}.{rule.other} = {other!r} "
                f"disagree: with {section}.{rule.other} {rule.when.text}, {rule.text} = "
                f"{implied:.6g}; give one of them")


def require_file(key: str, path: str) -> None:
    """Raise ConfigError unless ``path`` (the value of ``key``) is empty or an existing file."""
    if path and not os.path.isfile(path):
        what = "is a directory, not a file" if os.path.isdir(path) else "does not exist"
        raise ConfigError(f"{key} = {path!r} {what}")


def require(condition: bool, message: str) -> None:
    """Raise ConfigError(message) unless condition holds (cross-field checks)."""
    if not condition:
        raise ConfigError(message)
