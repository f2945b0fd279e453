"""Typed controller settings: declare them once, coerce ``--set ctrl.NAME=VALUE`` against them.

A controller declares its settings as a frozen dataclass whose fields carry real types
(``bool``, ``int``, ``float``, ``str``, ``Literal[...]``, ``X | None``) and are made with
:func:`option`, which attaches a one-line doc and optional bounds::

    @dataclasses.dataclass(frozen=True)
    class MySettings:
        horizon: int = option(20, "prediction horizon N, steps", low=1, high=400)
        r: float = option(1.0, "input weight, 1/V^2", low=0.0, low_exclusive=True)
        solver: Literal["daqp", "osqp"] = option("daqp", "QP solver")

    settings = settings_from_options(MySettings(), context.options, "my_controller")

Values arrive from the command line as ``float`` or ``str`` (``--set`` turns numeric text into
a float) or as Python values from the API; each is coerced against the field's *declared*
type (``typing.get_type_hints``), so ``ctrl.horizon=40`` gives ``40`` (an int) and
``ctrl.terminal_set=off`` gives ``False``. Every rejection is a one-line ConfigError naming
the controller, the option and what was expected, e.g.
``controller mpc: ctrl.horizon: expected a whole number in [1, 400], got 1000000``.

:func:`describe_settings` and :func:`format_options` turn the same declarations into the
option table of ``furuta-bench list --controller NAME``. Contestant packages may import this
module (it depends only on the standard library and :mod:`furuta_bench.core.errors`).

The judge declares its own settings the same way: the scenario's scalar fields, the sensor,
actuator and success specs and every physical parameter of every device carry :func:`option`
(or, for a field without a default, :func:`quantity`) metadata, and their ``__post_init__``
calls :func:`check_declared_fields`. One validator, one wording: ``actuator.delay_periods:
expected a whole number in [0, 1000], got 1.5``. A field of type :class:`InputFile` names a file
whose bytes belong to the run's identity (:func:`input_file_digests`).
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import hashlib
import inspect
import math
import numbers
import pathlib
import textwrap
import types
import typing
from collections.abc import Mapping
from typing import Any, Literal

from furuta_bench.core.errors import ConfigError

__all__ = [
    "option",
    "quantity",
    "InputFile",
    "OptionInfo",
    "settings_from_options",
    "validate_settings",
    "check_declared_fields",
    "coerce_declared",
    "coerce_value",
    "declared_bounds",
    "input_file_digests",
    "input_file_defaults",
    "has_input_files",
    "describe_settings",
    "format_options",
]

_DOC, _LOW, _HIGH, _LOW_EXCLUSIVE = "doc", "low", "high", "low_exclusive"
_TRUE = frozenset({"true", "yes", "on", "1"})
_FALSE = frozenset({"false", "no", "off", "0"})
_NONE_TEXT = "none"


class InputFile(str):
    """A settings type: the path of an existing file the run reads (a policy, a data set).

    Coerced from non-empty text naming a readable file (``~`` expanded); the file's sha256
    enters the run key (:func:`input_file_digests`), so editing the file never resumes stale
    results. The value stays the path text as given.
    """


def option(default: Any, doc: str, *, low: float | None = None, high: float | None = None, low_exclusive: bool = False) -> Any:
    """A settings field: ``default``, a one-line ``doc`` and optional inclusive bounds.

    ``low``/``high`` bound numeric fields (``int``, ``float``, and their ``| None`` forms; None
    itself is never bounded); ``low_exclusive=True`` makes the lower bound strict
    (``float > 0``), for weights that must be positive.
    """
    if not isinstance(doc, str) or not doc.strip() or "\n" in doc.strip():
        raise ValueError(f"option doc must be one non-empty line, got {doc!r}")
    metadata = {_DOC: doc.strip(), _LOW: low, _HIGH: high, _LOW_EXCLUSIVE: bool(low_exclusive)}
    return dataclasses.field(default=default, metadata=metadata)


def quantity(
    *, low: float | None = None, high: float | None = None, low_exclusive: bool = False, default: Any = dataclasses.MISSING, doc: str = ""
) -> Any:
    """A declared field of a judge record (a physical parameter, a scenario's duration) whose
    range is stated where it is declared; unlike :func:`option` it may have no default and its
    doc may stay in the attribute docstring."""
    return dataclasses.field(default=default, metadata={_DOC: doc.strip(), _LOW: low, _HIGH: high, _LOW_EXCLUSIVE: bool(low_exclusive)})


@dataclasses.dataclass(frozen=True)
class OptionInfo:
    """One option as ``list --controller`` shows it."""

    name: str
    type_text: str
    """``bool``, ``int in [1, 400]``, ``float >= 0``, ``'daqp' | 'osqp'``, ``float > 0 or none``..."""
    default: Any
    doc: str


# --- type analysis -------------------------------------------------------------------------------


def _is_optional(tp) -> tuple[bool, Any]:
    """``(True, X)`` for ``X | None`` / ``Optional[X]``, else ``(False, tp)``."""
    origin = typing.get_origin(tp)
    if origin is typing.Union or origin is types.UnionType:
        arguments = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(arguments) == len(typing.get_args(tp)) - 1 and len(arguments) == 1:
            return True, arguments[0]
        raise TypeError(f"unsupported settings type {tp!r}: only X | None unions are allowed")
    return False, tp


def _format_number(value: float) -> str:
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return f"{value:g}" if isinstance(value, float) else str(value)


def _bounds_text(field: dataclasses.Field) -> str:
    low, high = field.metadata.get(_LOW), field.metadata.get(_HIGH)
    strict = field.metadata.get(_LOW_EXCLUSIVE, False)
    if low is not None and high is not None:
        return f" in {'(' if strict else '['}{_format_number(low)}, {_format_number(high)}]"
    if low is not None:
        return f" {'>' if strict else '>='} {_format_number(low)}"
    if high is not None:
        return f" <= {_format_number(high)}"
    return ""


def _base_text(tp, field: dataclasses.Field) -> str:
    if typing.get_origin(tp) is Literal:
        return " | ".join(repr(v) for v in typing.get_args(tp))
    if tp is bool:
        return "bool"
    if tp is int:
        return "int" + _bounds_text(field)
    if tp is float:
        return "float" + _bounds_text(field)
    if tp is InputFile:
        return "file"
    if tp is str:
        return "str"
    raise TypeError(f"unsupported settings type {tp!r} for field {field.name!r}")


def _type_text(tp, field: dataclasses.Field) -> str:
    optional, inner = _is_optional(tp)
    text = _base_text(inner, field)
    return f"{text} or none" if optional else text


def _expected(tp, field: dataclasses.Field) -> str:
    """What a rejection message says was expected."""
    optional, inner = _is_optional(tp)
    if typing.get_origin(inner) is Literal:
        text = "one of " + ", ".join(repr(v) for v in typing.get_args(inner))
    elif inner is bool:
        text = "a boolean (true/false, yes/no, on/off, 1/0)"
    elif inner is int:
        text = "a whole number" + _bounds_text(field)
    elif inner is float:
        text = "a real number" + _bounds_text(field)
    elif inner is InputFile:
        text = "the path of a readable file"
    else:
        text = "text"
    return f"{text} or none" if optional else text


# --- coercion ------------------------------------------------------------------------------------


class _Rejected(Exception):
    """The value does not fit the declared type (the caller words the message)."""


def _is_boolean(value) -> bool:
    """A Python bool or a numpy boolean scalar."""
    return isinstance(value, bool) or (getattr(value, "dtype", None) is not None and value.dtype.kind == "b" and value.shape == ())


def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not _is_boolean(value)


def _to_bool(value) -> bool:
    if _is_boolean(value):
        return bool(value)
    if _is_number(value) and value in (0, 1):
        return bool(value)
    if isinstance(value, str):
        text = value.strip().lower()
        if text in _TRUE:
            return True
        if text in _FALSE:
            return False
    raise _Rejected


def _to_int(value) -> int:
    if not _is_number(value):
        raise _Rejected
    number = float(value)
    if not math.isfinite(number) or not number.is_integer():
        raise _Rejected
    return int(value) if isinstance(value, numbers.Integral) else int(number)


def _to_float(value) -> float:
    if not _is_number(value):
        raise _Rejected
    number = float(value)
    if not math.isfinite(number):
        raise _Rejected
    return number


def _to_literal(value, allowed: tuple) -> Any:
    for candidate in allowed:
        try:
            if isinstance(candidate, bool):
                if _to_bool(value) is candidate:
                    return candidate
            elif isinstance(candidate, int):
                if _to_int(value) == candidate:
                    return candidate
            elif isinstance(candidate, float):
                if _to_float(value) == candidate:
                    return candidate
            elif isinstance(value, str) and value == candidate:
                return candidate
        except _Rejected:
            continue
    raise _Rejected


def _in_bounds(number: float, field: dataclasses.Field) -> bool:
    low, high = field.metadata.get(_LOW), field.metadata.get(_HIGH)
    if low is not None and (number < low or (field.metadata.get(_LOW_EXCLUSIVE, False) and number == low)):
        return False
    return high is None or number <= high


def _coerce(value, tp, field: dataclasses.Field) -> Any:
    optional, inner = _is_optional(tp)
    if optional and (value is None or (isinstance(value, str) and value.strip().lower() == _NONE_TEXT)):
        return None
    if typing.get_origin(inner) is Literal:
        return _to_literal(value, typing.get_args(inner))
    if inner is bool:
        return _to_bool(value)
    if inner is int:
        result = _to_int(value)
    elif inner is float:
        result = _to_float(value)
    elif inner is InputFile:
        if not isinstance(value, str) or not value.strip() or not pathlib.Path(value).expanduser().is_file():
            raise _Rejected
        return InputFile(value)
    elif inner is str:
        if not isinstance(value, str):
            raise _Rejected
        return value
    else:
        raise TypeError(f"unsupported settings type {tp!r} for field {field.name!r}")
    if not _in_bounds(result, field):
        raise _Rejected
    return result


def _shown(value) -> str:
    """The rejected value as the message shows it (whole floats as integers: ``1000000``)."""
    if isinstance(value, float) and math.isfinite(value) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return repr(value)


def _fields_and_types(settings_type) -> tuple[tuple[dataclasses.Field, ...], Mapping[str, Any]]:
    cls = settings_type if isinstance(settings_type, type) else type(settings_type)
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls.__name__} is not a settings dataclass")
    return _class_fields_and_types(cls)


@functools.lru_cache(maxsize=None)
def _class_fields_and_types(cls: type) -> tuple[tuple[dataclasses.Field, ...], Mapping[str, Any]]:
    """A dataclass's fields and resolved type hints, once per class: ``typing.get_type_hints`` costs
    ~0.3 ms a call, and every scenario check asks for a dozen records' (a page of 72 episodes read the
    library 210 times: 20 s of type hints)."""
    return dataclasses.fields(cls), types.MappingProxyType(typing.get_type_hints(cls))


def _declared(field: dataclasses.Field) -> bool:
    """Whether a field was made with :func:`option` or :func:`quantity` (only those are checked)."""
    return _DOC in field.metadata


def _coerce_field(value, field: dataclasses.Field, hints: Mapping[str, Any], where: str) -> Any:
    tp = hints[field.name]
    try:
        return _coerce(value, tp, field)
    except _Rejected:
        raise ConfigError(f"{where}{field.name}: expected {_expected(tp, field)}, got {_shown(value)}") from None


def coerce_declared(defaults, values: Mapping[str, Any], where: str):
    """``defaults`` (an instance of a declared dataclass) with ``values`` applied, each coerced
    against its field's declared type and bounds.

    ``where`` prefixes every message and the field name (``"actuator."``); an unknown name
    raises a ConfigError listing the declared ones.
    """
    if not isinstance(values, Mapping):
        raise ConfigError(f"{where.rstrip('.')}: expected a table of names to values, got {type(values).__name__}")
    fields, hints = _fields_and_types(defaults)
    declared = {f.name: f for f in fields if _declared(f)}
    for name in values:
        if name not in declared:
            raise ConfigError(f"{where}{name}: unknown field; expected one of {', '.join(sorted(declared))}")
    changed = {name: _coerce_field(value, declared[name], hints, where) for name, value in values.items()}
    return dataclasses.replace(defaults, **changed) if changed else defaults


def coerce_value(record, name: str, value, where: str):
    """``value`` coerced for the declared field ``name`` of ``record`` (a declared dataclass or its
    class), without building a new record (fields that constrain each other are checked when it is
    built). ConfigError names ``where`` + ``name``: unknown, or what was expected."""
    fields, hints = _fields_and_types(record)
    declared = {f.name: f for f in fields if _declared(f)}
    if name not in declared:
        raise ConfigError(f"{where}{name}: unknown field; expected one of {', '.join(sorted(declared))}")
    return _coerce_field(value, declared[name], hints, where)


def declared_bounds(record, name: str) -> tuple[float | None, float | None]:
    """``(low, high)`` a declared field states (None where it states none): for searches that must
    stay inside what the record accepts (a grey-box fit of physical parameters)."""
    fields, _ = _fields_and_types(record)
    field = next((f for f in fields if f.name == name and _declared(f)), None)
    if field is None:
        raise KeyError(f"{name!r} is not a declared field of {getattr(record, '__name__', type(record).__name__)}")
    return field.metadata.get(_LOW), field.metadata.get(_HIGH)


def check_declared_fields(instance, where: str) -> None:
    """Check (and normalise in place: ``1`` -> ``1.0`` for a float field) every declared field of
    a frozen dataclass instance; called from its ``__post_init__``. ConfigError names
    ``where`` + the field and what was expected."""
    fields, hints = _fields_and_types(instance)
    for field in fields:
        if _declared(field):
            object.__setattr__(instance, field.name, _coerce_field(getattr(instance, field.name), field, hints, where))


def settings_from_options(defaults, options: Mapping[str, Any], controller: str):
    """``defaults`` (a frozen settings dataclass instance) with ``options`` applied.

    Each value is coerced against its field's declared type and bounds; unknown names, values
    of the wrong type and values out of range raise a one-line ConfigError naming
    ``controller`` and the option. The defaults themselves are checked too (a settings class
    whose default breaks its own declaration is a bug, reported the same way).
    """
    fields, hints = _fields_and_types(defaults)
    names = {f.name for f in fields}
    unknown = sorted(str(name) for name in set(options) - names)
    if unknown:
        known = ", ".join("ctrl." + n for n in sorted(names)) or "none"
        raise ConfigError(f"controller {controller}: unknown option(s) {', '.join('ctrl.' + u for u in unknown)}; options: {known}")
    values = {}
    for field in fields:
        raw = options[field.name] if field.name in options else getattr(defaults, field.name)
        values[field.name] = _coerce_field(raw, field, hints, f"controller {controller}: ctrl.")
    changed = {name: value for name, value in values.items() if name in options}
    return dataclasses.replace(defaults, **changed) if changed else defaults


def validate_settings(settings, controller: str) -> None:
    """ConfigError (as :func:`settings_from_options` words it) if any field of ``settings``
    breaks its declared type or bounds; for settings built directly in Python."""
    settings_from_options(settings, {}, controller)


def has_input_files(settings_type) -> bool:
    """Whether a settings dataclass declares an :class:`InputFile` field (``X`` or ``X | None``)."""
    fields, hints = _fields_and_types(settings_type)
    return any(_is_optional(hints[f.name])[1] is InputFile for f in fields)


def input_file_defaults(settings_type) -> dict[str, str | None]:
    """``{field: default}`` for every :class:`InputFile` field of a settings dataclass (``X`` or ``X | None``)."""
    fields, hints = _fields_and_types(settings_type)
    defaults = settings_type()
    return {f.name: getattr(defaults, f.name) for f in fields if _is_optional(hints[f.name])[1] is InputFile}


def input_file_digests(settings) -> dict[str, str]:
    """``{field: sha256 of the file's bytes}`` for every :class:`InputFile` field of ``settings``
    that is set: what enters the run key beside the path text."""
    fields, hints = _fields_and_types(settings)
    digests = {}
    for field in fields:
        value = getattr(settings, field.name)
        if _is_optional(hints[field.name])[1] is InputFile and value:
            digests[field.name] = hashlib.sha256(pathlib.Path(value).expanduser().read_bytes()).hexdigest()
    return digests


def attribute_docstrings(cls: type) -> dict[str, str]:
    """The first line of each field's attribute docstring (the string literal under it in the
    class body, as Sphinx and mkdocstrings read it), for fields declared without a doc; {} when
    the source is not available."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
        except (OSError, TypeError, SyntaxError):
            continue
        body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
        for statement, following in zip(body, body[1:]):
            if isinstance(statement, ast.AnnAssign) and isinstance(statement.target, ast.Name):
                if isinstance(following, ast.Expr) and isinstance(following.value, ast.Constant) and isinstance(following.value.value, str):
                    docs[statement.target.id] = following.value.value.strip().splitlines()[0]
    return docs


def describe_settings(settings_type_or_instance) -> list[OptionInfo]:
    """The options of a settings dataclass (class: its defaults; instance: its values), in order."""
    fields, hints = _fields_and_types(settings_type_or_instance)
    instance = None if isinstance(settings_type_or_instance, type) else settings_type_or_instance
    infos = []
    attribute_docs: dict[str, str] | None = None
    for field in fields:
        if not _declared(field):  # a record's structural field (a judge record's id, its tables): not a setting
            continue
        if instance is not None:
            default = getattr(instance, field.name)
        elif field.default is not dataclasses.MISSING:
            default = field.default
        elif field.default_factory is not dataclasses.MISSING:
            default = field.default_factory()
        else:
            default = dataclasses.MISSING
        doc = field.metadata.get(_DOC, "")
        if not doc:
            attribute_docs = (
                attribute_docstrings(type(settings_type_or_instance) if instance is not None else settings_type_or_instance)
                if attribute_docs is None
                else attribute_docs
            )
            doc = attribute_docs.get(field.name, "")
        infos.append(OptionInfo(field.name, _type_text(hints[field.name], field), default, doc))
    return infos


def _default_text(value) -> str:
    if value is None:
        return "none"
    if value is dataclasses.MISSING:
        return "(required)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return repr(value)
    return str(value)


def format_options(infos: list[OptionInfo], prefix: str = "ctrl.", default_word: str = "default") -> str:
    """A plain-text table: ``ctrl.NAME  TYPE  default DEFAULT  DOC``, one option a line."""
    if not infos:
        return "  (no options)"
    rows = [(f"{prefix}{i.name}", i.type_text, f"{default_word} {_default_text(i.default)}", i.doc) for i in infos]
    widths = [max(len(row[column]) for row in rows) for column in range(3)]
    return "\n".join(
        "  " + "  ".join(cell.ljust(width) for cell, width in zip(row[:3], widths, strict=True)) + ("  " + row[3] if row[3] else "") for row in rows
    )
