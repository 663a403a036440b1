"""Declarative schemas for natmo's YAML files (robot, terrain, primitive spec, bench suite).

A schema is built from a few field specs: :class:`Num`, :class:`Str`, :class:`Bool`,
:class:`Const`, :class:`Anything`, :class:`ListOf`, :class:`MapOf`, :class:`Interval`,
:class:`Section` (a mapping with fixed keys), :class:`Tagged` (a section whose keys depend on a
tag such as ``type``) and :class:`AnyOf` (one of several shapes, picked by the value's type).
:func:`validate` checks a parsed mapping against one and returns the checked values (numbers as
``float`` or ``int``, defaults filled in); the first problem is a
:class:`~natmo.errors.ConfigError` naming the file, the key as a dotted path and the offending
value::

    configs/bench/ladder.yaml: family.spacing[1]: must be a finite number, got 'wide'
    configs/terrain/ladder.yaml: ladder.colour: unknown key; allowed keys of ladder: [...], got 'red'

YAML values are taken as they are: no string is read as a number, ``true`` is no number, and
numbers must be finite. Every field is required unless it has a ``default`` (filled in) or
``default=OPTIONAL`` (left out when absent); ``nullable=True`` reads an explicit ``null`` as
absent. Checks between fields (``low <= high`` across keys, names defined elsewhere in the file)
stay with the loader, which reports them the same way through :func:`fail`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from typing import Any, NoReturn

from natmo.errors import ConfigError

__all__ = [
    "OPTIONAL",
    "REQUIRED",
    "Spec",
    "Num",
    "Str",
    "Bool",
    "Const",
    "Anything",
    "ListOf",
    "MapOf",
    "Interval",
    "Section",
    "Tagged",
    "AnyOf",
    "validate",
    "fail",
    "dotted",
]


class _Marker:
    def __init__(self, name: str):
        self.name = name

    def __repr__(self) -> str:
        return self.name


#: A field without a default: absent is an error.
REQUIRED: Any = _Marker("REQUIRED")
#: A field that may be absent: it is then left out of the checked mapping.
OPTIONAL: Any = _Marker("OPTIONAL")
_NO_VALUE: Any = _Marker("NO_VALUE")

Path = tuple[str | int, ...]


class Invalid(Exception):
    """A value that does not fit its spec (raised inside a check, reported by :func:`validate`)."""

    def __init__(self, path: Path, message: str, value: Any = _NO_VALUE):
        super().__init__(path, message, value)
        self.path, self.message, self.value = path, message, value


def dotted(path: Path | str) -> str:
    """``("family", "spacing", 1)`` -> ``"family.spacing[1]"``."""
    if isinstance(path, str):
        return path
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 160 else text[:157] + "..."


def fail(where: str, path: Path | str, message: str, value: Any = _NO_VALUE) -> NoReturn:
    """Raise the :class:`ConfigError` ``"{where}: {path}: {message}, got {value!r}"``."""
    key = dotted(path)
    text = f"{where}: {key}: {message}" if key else f"{where}: {message}"
    if value is not _NO_VALUE:
        text += f", got {_show(value)}"
    raise ConfigError(text)


def validate(spec: Spec, value: Any, where: str) -> Any:
    """Check ``value`` (a parsed YAML document) against ``spec``; ``where`` names it (the file).

    Returns:
        The checked value: numbers as float (int for integer fields), defaults filled in.

    Raises:
        ConfigError: The first problem, naming ``where``, the dotted key and the value.
    """
    try:
        return spec.check(value, ())
    except Invalid as exc:
        fail(where, exc.path, exc.message, exc.value)


class Spec:
    """A field spec: what values fit (``what``), its default, whether ``null`` means absent."""

    what = "a value"

    def __init__(self, *, default: Any = REQUIRED, nullable: bool = False):
        self.default = default
        self.nullable = nullable

    def accepts(self, value: Any) -> bool:
        """Whether the value has this spec's type (picks the shape in :class:`AnyOf`)."""
        return True

    def check(self, value: Any, path: Path) -> Any:
        if not self.accepts(value):
            raise Invalid(path, f"must be {self.what}", value)
        return value


class Anything(Spec):
    """Any value, unchecked (free-form sections, descriptions)."""


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


class Num(Spec):
    """A number (``integer=True``: an int) within optional bounds; finite unless ``finite=False``."""

    def __init__(self, *, gt=None, ge=None, lt=None, le=None, integer=False, finite=True, **kw):
        super().__init__(**kw)
        self.gt, self.ge, self.lt, self.le, self.integer, self.finite = gt, ge, lt, le, integer, finite
        bounded = any(b is not None for b in (gt, ge, lt, le))
        noun = "an integer" if integer else ("a finite number" if finite and not bounded else "a number")
        low = f"[{ge:g}" if ge is not None else (f"({gt:g}" if gt is not None else None)
        high = f"{le:g}]" if le is not None else (f"{lt:g})" if lt is not None else None)
        if low and high:
            self.what = f"{noun} in {low}, {high}"
        elif low:
            self.what = f"{noun} {'>=' if ge is not None else '>'} {low[1:]}"
        elif high:
            self.what = f"{noun} {'<=' if le is not None else '<'} {high[:-1]}"
        else:
            self.what = noun

    def accepts(self, value: Any) -> bool:
        return isinstance(value, int) and not isinstance(value, bool) if self.integer else _is_number(value)

    def check(self, value: Any, path: Path) -> Any:
        ok = self.accepts(value) and (math.isfinite(value) or not self.finite)
        ok = ok and (self.gt is None or value > self.gt) and (self.ge is None or value >= self.ge)
        ok = ok and (self.lt is None or value < self.lt) and (self.le is None or value <= self.le)
        if not ok:
            raise Invalid(path, f"must be {self.what}", value)
        return int(value) if self.integer else float(value)


class Str(Spec):
    """A non-empty string, optionally one of ``choices`` or matching ``pattern`` (described by ``what``)."""

    def __init__(self, *, choices: Iterable[str] | None = None, pattern: str | None = None, what: str = "", **kw):
        super().__init__(**kw)
        self.choices = tuple(choices) if choices is not None else None
        self.pattern = re.compile(pattern) if pattern else None
        self.what = what or (f"one of {list(self.choices)}" if self.choices else "a non-empty string")

    def accepts(self, value: Any) -> bool:
        return isinstance(value, str) and value != ""

    def check(self, value: Any, path: Path) -> Any:
        ok = self.accepts(value) and (self.choices is None or value in self.choices)
        if not ok or (self.pattern is not None and not self.pattern.fullmatch(value)):
            raise Invalid(path, f"must be {self.what}", value)
        return value


class Bool(Spec):
    """``true`` or ``false``."""

    what = "true or false"

    def accepts(self, value: Any) -> bool:
        return isinstance(value, bool)


class Const(Spec):
    """Exactly one value (a file's ``format`` version)."""

    def __init__(self, value: Any, **kw):
        super().__init__(**kw)
        self.value = value
        self.what = repr(value)

    def accepts(self, value: Any) -> bool:
        return type(value) is type(self.value) and value == self.value


class ListOf(Spec):
    """A list of ``item`` values, with ``min_len`` or an exact ``length``."""

    def __init__(self, item: Spec, *, min_len: int = 0, length: int | None = None, **kw):
        super().__init__(**kw)
        self.item, self.min_len, self.length = item, min_len, length
        size = f" of {length}" if length is not None else (f" of at least {min_len}" if min_len > 1 else "")
        self.what = f"{'a non-empty list' if min_len == 1 else 'a list'}{size} (each {item.what})"

    def accepts(self, value: Any) -> bool:
        return isinstance(value, list)

    def check(self, value: Any, path: Path) -> Any:
        if (
            not self.accepts(value)
            or len(value) < self.min_len
            or (self.length is not None and len(value) != self.length)
        ):
            raise Invalid(path, f"must be {self.what}", value)
        return [self.item.check(v, (*path, i)) for i, v in enumerate(value)]


class Interval(Spec):
    """``[low, high]`` with ``low <= high`` -> ``(low, high)`` as floats."""

    def __init__(self, *, finite: bool = True, **kw):
        super().__init__(**kw)
        self.pair = ListOf(Num(finite=finite), length=2)
        self.what = "[low, high] with low <= high"

    def accepts(self, value: Any) -> bool:
        return isinstance(value, list)

    def check(self, value: Any, path: Path) -> Any:
        if not self.accepts(value) or len(value) != 2:
            raise Invalid(path, f"must be {self.what}", value)
        low, high = self.pair.check(value, path)
        if not low <= high:
            raise Invalid(path, f"must be {self.what}", value)
        return (low, high)


class MapOf(Spec):
    """A mapping from names (non-empty strings) to ``value`` entries, at least ``min_len`` of them."""

    def __init__(self, value: Spec, *, min_len: int = 0, **kw):
        super().__init__(**kw)
        self.value, self.min_len = value, min_len
        self.what = f"{'a non-empty mapping' if min_len else 'a mapping'} of names to {value.what}"

    def accepts(self, value: Any) -> bool:
        return isinstance(value, Mapping)

    def check(self, value: Any, path: Path) -> Any:
        if not self.accepts(value) or len(value) < self.min_len:
            raise Invalid(path, f"must be {self.what}", value)
        out = {}
        for key, entry in value.items():
            if not isinstance(key, str) or not key:
                raise Invalid((*path, str(key)), "a name must be a non-empty string", key)
            out[key] = self.value.check(entry, (*path, key))
        return out


class Section(Spec):
    """A mapping with fixed keys ``fields`` (name -> spec); other keys are refused, or checked by ``extra``.

    A section that is absent reads as ``{}`` (its fields' defaults apply) unless ``default=REQUIRED``.
    """

    what = "a mapping"

    def __init__(self, fields: Mapping[str, Spec], *, extra: Spec | None = None, label: str = "", **kw):
        kw.setdefault("default", {})
        super().__init__(**kw)
        self.fields, self.extra, self.label = dict(fields), extra, label

    def accepts(self, value: Any) -> bool:
        return isinstance(value, Mapping)

    def check(self, value: Any, path: Path) -> Any:
        if not self.accepts(value):
            raise Invalid(path, "must be a mapping", value)
        if self.extra is None:
            for key in value:
                if key not in self.fields:
                    where = f"allowed keys of {dotted(path)}" if path else "allowed keys"
                    where += f" ({self.label})" if self.label else ""
                    raise Invalid((*path, str(key)), f"unknown key; {where}: {sorted(self.fields)}", value[key])
        out = {}
        for name, spec in self.fields.items():
            given = value.get(name, _NO_VALUE)
            if given is _NO_VALUE or (given is None and spec.nullable):
                if spec.default is REQUIRED:
                    raise Invalid((*path, name), "required key is missing")
                if spec.default is not OPTIONAL:
                    out[name] = spec.check(spec.default, (*path, name))
                continue
            out[name] = spec.check(given, (*path, name))
        for key in value:
            if key not in self.fields:
                out[key] = self.extra.check(value[key], (*path, str(key)))  # type: ignore[union-attr]
        return out


class Tagged(Spec):
    """A mapping whose ``tag`` key (``type``, ``kind``) picks the :class:`Section` that checks it."""

    def __init__(self, tag: str, variants: Mapping[str, Section], **kw):
        super().__init__(**kw)
        self.tag = tag
        self.choice = Str(choices=variants)
        self.variants = {
            name: Section({tag: Anything(), **sec.fields}, extra=sec.extra, label=f"{tag} {name!r}")
            for name, sec in variants.items()
        }
        self.what = f"a mapping with {tag} {self.choice.what}"

    def accepts(self, value: Any) -> bool:
        return isinstance(value, Mapping)

    def check(self, value: Any, path: Path) -> Any:
        if not self.accepts(value):
            raise Invalid(path, "must be a mapping", value)
        if self.tag not in value:
            raise Invalid((*path, self.tag), f"required key is missing (one of {list(self.variants)})")
        return self.variants[self.choice.check(value[self.tag], (*path, self.tag))].check(value, path)


class AnyOf(Spec):
    """One of several shapes (``a count or a list``), picked by the value's type."""

    def __init__(self, *options: Spec, **kw):
        super().__init__(**kw)
        self.options = options
        self.what = " or ".join(o.what for o in options)

    def accepts(self, value: Any) -> bool:
        return any(o.accepts(value) for o in self.options)

    def check(self, value: Any, path: Path) -> Any:
        for option in self.options:
            if option.accepts(value):
                return option.check(value, path)
        raise Invalid(path, f"must be {self.what}", value)
