"""A small typed parser from plain YAML data to frozen dataclasses, with located errors.

The scene model (:mod:`generator.scene.config`) is a tree of frozen dataclasses. This module turns
the plain data that YAML gives (dicts, lists, numbers, strings) into that tree, checking
every value against the field's annotation, and raises :class:`~generator.errors.UserError`
with the key path (``cameras[0].intrinsics.fx``), what was expected and what came.

Supported annotations: ``bool``, ``int``, ``float`` (finite unless the field allows
otherwise), ``str``, ``Literal[...]``, ``X | None``, unions of scalar forms (``float | Vec3``),
fixed tuples ``tuple[float, float, float]``, variadic tuples ``tuple[X, ...]`` (YAML lists),
nested dataclasses, and unions of dataclasses told apart by a shared ``Literal`` field
(``shape: sphere``). A dataclass may define ``_coerce(value)`` (classmethod) to accept a
shorthand (``material: plaster``) and ``_check(self, fail)`` for checks across fields;
``fail(key, message)`` raises at ``path.key``.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

from generator.errors import UserError, did_you_mean

_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _HINTS:
        _HINTS[cls] = get_type_hints(cls)
    return _HINTS[cls]


def _join(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def _describe(value: Any) -> str:
    """A short rendering of a bad value for an error message."""
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    if isinstance(value, str):
        return repr(value) if len(value) < 60 else repr(value[:57] + "...")
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if value is None:
        return "nothing (null)"
    text = repr(value)
    return text if len(text) < 60 else text[:57] + "..."


def _type_name(tp: Any) -> str:
    origin = get_origin(tp)
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is str:
        return "a string"
    if tp is bool:
        return "true or false"
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin is tuple:
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            item = _type_name(args[0])
            if item in ("a number", "an integer", "a string", "a mapping"):
                return f"a list of {item.removeprefix('a ').removeprefix('an ')}s"
            return f"a list, each item {item}"
        if all(a is float for a in args):
            return f"a list of {len(args)} numbers"
        return f"a list of {len(args)} items"
    if origin in (Union, types.UnionType):
        names = dict.fromkeys(_type_name(a) for a in get_args(tp) if a is not type(None))  # once each, in order
        return " or ".join(names)
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    return str(tp)


def parse(tp: Any, value: Any, path: str = "") -> Any:
    """Convert plain data ``value`` to type ``tp``; raise UserError at ``path`` if it does not fit."""
    origin = get_origin(tp)
    if tp is Any:
        return value
    if origin in (Union, types.UnionType):
        return _parse_union(tp, value, path)
    if origin is Literal:
        choices = get_args(tp)
        if value in choices and type(value) is type(choices[0]):
            return value
        hint = did_you_mean(value, [str(c) for c in choices]) if isinstance(value, str) else ""
        raise UserError(f"expected {_type_name(tp)}, got {_describe(value)}{hint}", path=path)
    if tp is bool:
        if isinstance(value, bool):
            return value
        raise UserError(f"expected true or false, got {_describe(value)}", path=path)
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise UserError(f"expected an integer, got {_describe(value)}", path=path)
    if tp is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            try:
                number = float(value)
            except OverflowError:  # an integer beyond ±1.8e308 (YAML ints have no size limit)
                raise UserError(f"expected a finite number, got an integer of {len(str(abs(value)))} digits",
                                path=path) from None
            if not math.isfinite(number):
                raise UserError(f"expected a finite number, got {value}", path=path)
            return number
        raise UserError(f"expected a number, got {_describe(value)}", path=path)
    if tp is str:
        if isinstance(value, str):
            return value
        raise UserError(f"expected a string, got {_describe(value)}", path=path)
    if origin is tuple:
        return _parse_tuple(tp, value, path)
    if dataclasses.is_dataclass(tp):
        return parse_dataclass(tp, value, path)
    raise TypeError(f"schema: unsupported annotation {tp!r} at {path}")  # a bug, not user input


def _parse_tuple(tp: Any, value: Any, path: str) -> tuple:
    args = get_args(tp)
    if not isinstance(value, (list, tuple)):
        raise UserError(f"expected {_type_name(tp)}, got {_describe(value)}", path=path)
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(parse(args[0], item, _join(path, i)) for i, item in enumerate(value))
    if len(value) != len(args):
        raise UserError(f"expected {_type_name(tp)}, got {_describe(value)}", path=path)
    return tuple(parse(a, item, _join(path, i)) for i, (a, item) in enumerate(zip(args, value)))


def _discriminator(classes: list[type]) -> str | None:
    """The Literal field that all dataclasses of a union share (e.g. ``shape`` or ``type``)."""
    common = None
    for cls in classes:
        names = {n for n, h in _hints(cls).items() if get_origin(h) is Literal}
        common = names if common is None else common & names
    return sorted(common)[0] if common else None


def _parse_union(tp: Any, value: Any, path: str) -> Any:
    args = [a for a in get_args(tp) if a is not type(None)]
    if value is None:
        if len(args) < len(get_args(tp)):
            return None
        raise UserError(f"expected {_type_name(tp)}, got nothing (null)", path=path)
    classes = [a for a in args if dataclasses.is_dataclass(a)]
    if len(classes) > 1:
        key = _discriminator(classes)
        if key is None:  # pragma: no cover - a schema bug
            raise TypeError(f"schema: union of dataclasses without a shared Literal at {path}")
        table = {get_args(_hints(c)[key])[0]: c for c in classes}
        if not isinstance(value, dict):
            raise UserError(f"expected a mapping with a '{key}' key, got {_describe(value)}", path=path)
        if key not in value:
            raise UserError(f"missing key '{key}': expected one of {', '.join(map(repr, table))}", path=path)
        kind = value[key]
        if not isinstance(kind, str) or kind not in table:
            hint = did_you_mean(kind, table) if isinstance(kind, str) else ""
            raise UserError(
                f"expected one of {', '.join(map(repr, table))}, got {_describe(kind)}{hint}",
                path=_join(path, key),
            )
        return parse_dataclass(table[kind], value, path)
    # Scalar forms (float | Vec3, str | Mapping ...): the first that fits wins; order matters.
    errors = []
    for arg in args:
        try:
            return parse(arg, value, path)
        except UserError as exc:
            errors.append(exc)
    if len(args) == 1:
        raise errors[0]
    raise UserError(f"expected {_type_name(tp)}, got {_describe(value)}", path=path)


def parse_dataclass(cls: type, value: Any, path: str = "") -> Any:
    """Build dataclass ``cls`` from a mapping; unknown keys and missing required keys are errors."""
    coerce = getattr(cls, "_coerce", None)
    if coerce is not None:
        try:
            value = coerce(value)
        except UserError as exc:
            raise UserError(exc.message, path=path) from None
    if not isinstance(value, dict):
        raise UserError(f"expected a mapping, got {_describe(value)}", path=path)
    hints = _hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in value:
        if key not in fields:
            hint = did_you_mean(key, fields)
            allowed = ", ".join(fields)
            shown = _describe(key) if isinstance(key, str) else repr(key)  # repr: a newline stays on the line
            raise UserError(f"unknown key {shown}{hint}; allowed keys: {allowed}", path=path)
    kwargs = {}
    for name, f in fields.items():
        if name in value:
            kwargs[name] = parse(hints[name], value[name], _join(path, name))
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise UserError(f"missing required key '{name}' ({_type_name(hints[name])})", path=path)
    obj = cls(**kwargs)
    check = getattr(obj, "_check", None)
    if check is not None:

        def fail(key: str | int | None, message: str) -> typing.NoReturn:
            raise UserError(message, path=_join(path, key) if key is not None else path)

        check(fail)
    return obj


def to_plain(obj: Any) -> Any:
    """The plain-data (YAML/JSON) form of a parsed tree: dataclasses → dicts, tuples → lists.

    Fields whose value is ``None`` are left out, so that a dumped tree parses back to itself.
    """
    if dataclasses.is_dataclass(obj):
        out = {}
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if v is not None and f.init:
                out[f.name] = to_plain(v)
        return out
    if isinstance(obj, (tuple, list)):
        return [to_plain(v) for v in obj]
    if type(obj).__module__ == "numpy":  # numpy scalars → Python numbers (YAML/JSON-safe)
        return obj.item()
    return obj
