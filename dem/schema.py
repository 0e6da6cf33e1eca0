"""Typed, documented configuration blocks loaded from plain dicts (YAML) with errors that name the key.

A block is a frozen, keyword-only dataclass (decorate with :func:`block`) whose fields are declared
with :func:`spec`::

    @block
    class Material:
        youngs_modulus_Pa: float = spec("Young's modulus E", unit="Pa", gt=0)
        poisson_ratio: float = spec("Poisson's ratio", gt=-1, lt=0.5)

    material = load(Material, {"youngs_modulus_Pa": 2e11, "poisson_ratio": 0.3}, "dem.materials.ysz")

Supported field types: ``float``, ``int``, ``bool``, ``str``, ``Literal[...]``, fixed-length
``tuple[float, ...]``, ``list[X]``, ``dict[str, X]``, ``X | None``, unions (``float | Literal["auto"]``,
or dataclasses told apart by their ``type`` field) and nested dataclasses. Unknown keys are refused
with the closest valid name; numbers written as strings by PyYAML (``2.0e11``) are read as numbers.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import types
import typing
from dataclasses import MISSING
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin

import yaml

from dem.errors import InputError

T = typing.TypeVar("T")


def block(cls: type[T]) -> type[T]:
    """Make `cls` a configuration block: a frozen dataclass with keyword-only fields."""
    return dataclasses.dataclass(frozen=True, kw_only=True)(cls)


def spec(
    doc: str,
    *,
    unit: str = "",
    default: Any = MISSING,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> Any:
    """Declare a documented field with its unit, default and allowed numeric range."""
    metadata = {"doc": doc, "unit": unit, "gt": gt, "ge": ge, "lt": lt, "le": le}
    if isinstance(default, (list, dict)):
        return dataclasses.field(
            default_factory=lambda: _copy(default), metadata=metadata
        )
    return dataclasses.field(default=default, metadata=metadata)


def _copy(value: Any) -> Any:
    if isinstance(value, list):
        return [_copy(v) for v in value]
    if isinstance(value, dict):
        return {k: _copy(v) for k, v in value.items()}
    return value


def load(cls: type[T], raw: Any, path: str = "") -> T:
    """Build dataclass `cls` from the mapping `raw`, validating every key; raise InputError."""
    return _convert(raw, cls, path, {})


def load_yaml_file(file: str | Path) -> dict:
    """Read a YAML mapping with ``yaml.safe_load``; malformed YAML gives file, line and column."""
    file = Path(file)
    if not file.is_file():
        raise InputError("", f"{file}: no such file")
    try:
        raw = yaml.safe_load(file.read_text())
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown position"
        raise InputError("", f"{file}: malformed YAML at {where}: {exc.problem}") from None
    except yaml.YAMLError as exc:
        raise InputError("", f"{file}: malformed YAML: {exc}") from None
    if not isinstance(raw, dict):
        raise InputError("", f"{file}: expected a mapping of keys at the top level")
    return raw


def apply_override(raw: dict, assignment: str) -> None:
    """Apply ``dotted.key=value`` to `raw` in place; the value is parsed as YAML (``1e-6``, ``[0,0,1]``).

    List items are addressed by index (``dem.pairs.0.restitution=0.5``).
    """
    key, sep, text = assignment.partition("=")
    if not sep or not key:
        raise InputError("--set", f"{assignment!r} is not of the form dotted.key=value")
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        raise InputError(key, f"cannot parse override value {text!r} as YAML") from None
    parts = key.split(".")
    node: Any = raw
    for depth, part in enumerate(parts[:-1]):
        here = ".".join(parts[: depth + 1])
        if isinstance(node, list):
            node = node[_list_index(node, part, here)]
        elif isinstance(node, dict):
            node = node.setdefault(part, {})
        else:
            raise InputError(here, "cannot set a key inside a scalar value")
    last = parts[-1]
    if isinstance(node, list):
        node[_list_index(node, last, key)] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise InputError(key, "cannot set a key inside a scalar value")


def _list_index(items: list, part: str, path: str) -> int:
    if not part.isdigit() or int(part) >= len(items):
        raise InputError(path, f"list index must be 0..{len(items) - 1}, got {part!r}")
    return int(part)


def dump(obj: Any) -> Any:
    """Turn a loaded block back into plain YAML/JSON-compatible data."""
    if dataclasses.is_dataclass(obj):
        return {f.name: dump(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [dump(v) for v in obj]
    if isinstance(obj, dict):
        return {k: dump(v) for k, v in obj.items()}
    return obj


def describe(cls: type, prefix: str = "") -> list[tuple[str, str, str, str]]:
    """Rows (key path, type, unit, doc) for every field of `cls` and its nested blocks."""
    rows = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        path = f"{prefix}{f.name}"
        hint = hints[f.name]
        rows.append((path, _type_name(hint), f.metadata.get("unit", ""), f.metadata.get("doc", "")))
        for inner in _dataclasses_in(hint):
            rows.extend(describe(inner, path + "."))
    return rows


def _dataclasses_in(hint: Any) -> list[type]:
    if dataclasses.is_dataclass(hint):
        return [hint]
    found = []
    for arg in get_args(hint):
        found.extend(_dataclasses_in(arg))
    return found


def _type_name(hint: Any) -> str:
    origin = get_origin(hint)
    if origin is Literal:
        return " | ".join(repr(a) for a in get_args(hint))
    if origin in (Union, types.UnionType):
        return " | ".join(_type_name(a) for a in get_args(hint))
    if origin is not None:
        args = ", ".join(_type_name(a) for a in get_args(hint) if a is not Ellipsis)
        return f"{origin.__name__}[{args}]"
    if hint is type(None):
        return "null"
    return getattr(hint, "__name__", str(hint))


def _convert(value: Any, hint: Any, path: str, meta: dict) -> Any:
    origin = get_origin(hint)
    if dataclasses.is_dataclass(hint):
        return _load_dataclass(hint, value, path)
    if origin in (Union, types.UnionType):
        return _convert_union(value, get_args(hint), path, meta)
    if origin is Literal:
        allowed = get_args(hint)
        if value not in allowed or isinstance(value, bool) != isinstance(allowed[0], bool):
            raise InputError(path, f"{value!r} is not allowed; allowed: {', '.join(map(repr, allowed))}")
        return value
    if origin is tuple:
        return _convert_tuple(value, get_args(hint), path, meta)
    if origin is list:
        if not isinstance(value, list):
            raise InputError(path, f"expected a list, got {_shown(value)}")
        (item,) = get_args(hint)
        return [_convert(v, item, f"{path}.{i}", meta) for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            raise InputError(path, f"expected a mapping, got {_shown(value)}")
        _, item = get_args(hint)
        return {str(k): _convert(v, item, f"{path}.{k}", meta) for k, v in value.items()}
    if hint is float:
        return _check_range(_to_float(value, path), path, meta)
    if hint is int:
        return _check_range(_to_int(value, path), path, meta)
    if hint is bool:
        if not isinstance(value, bool):
            raise InputError(path, f"expected true or false, got {_shown(value)}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise InputError(path, f"expected a string, got {_shown(value)}")
        return value
    if hint is type(None):
        if value is not None:
            raise InputError(path, f"expected null, got {_shown(value)}")
        return None
    if hint is Any:
        return value
    raise TypeError(f"schema type {hint!r} at {path} is not supported")


def _load_dataclass(cls: type, raw: Any, path: str) -> Any:
    if not isinstance(raw, dict):
        raise InputError(path, f"expected a mapping with keys {_names(cls)}, got {_shown(raw)}")
    names = [f.name for f in dataclasses.fields(cls)]
    for key in raw:
        if key not in names:
            close = difflib.get_close_matches(str(key), names, n=1)
            hint = f"did you mean '{close[0]}'?" if close else f"valid keys: {', '.join(names)}"
            raise InputError(_join(path, key), f"unknown key; {hint}")
    hints = typing.get_type_hints(cls)
    values = {}
    for f in dataclasses.fields(cls):
        here = _join(path, f.name)
        if f.name in raw:
            values[f.name] = _convert(raw[f.name], hints[f.name], here, f.metadata)
        elif f.default is MISSING and f.default_factory is MISSING:
            doc = f.metadata.get("doc", "")
            unit = f.metadata.get("unit", "")
            raise InputError(here, f"missing required key ({doc}{', in ' + unit if unit else ''})")
    try:
        return cls(**values)
    except InputError:
        raise
    except (ValueError, TypeError) as exc:
        raise InputError(path, str(exc)) from None


def _convert_union(value: Any, options: tuple, path: str, meta: dict) -> Any:
    if value is None and type(None) in options:
        return None
    options = tuple(o for o in options if o is not type(None))
    if len(options) == 1:
        return _convert(value, options[0], path, meta)
    tagged = [o for o in options if dataclasses.is_dataclass(o)]
    if tagged and len(tagged) == len(options) and isinstance(value, dict):
        by_type = {_type_tag(o): o for o in tagged}
        tag = value.get("type")
        if tag not in by_type:
            raise InputError(
                _join(path, "type"),
                f"{tag!r} is not allowed; allowed: {', '.join(map(repr, by_type))}",
            )
        return _load_dataclass(by_type[tag], value, path)
    range_error = None
    for option in options:
        try:
            return _convert(value, option, path, meta)
        except InputError as exc:
            if "out of range" in exc.message:
                range_error = exc
    if range_error is not None:
        raise range_error
    raise InputError(path, f"{_shown(value)} is not allowed; allowed: {' | '.join(_type_name(o) for o in options)}")


def _type_tag(cls: type) -> str:
    hint = typing.get_type_hints(cls).get("type")
    if get_origin(hint) is not Literal:
        raise TypeError(f"{cls.__name__} in a union needs a `type: Literal[...]` field")
    return get_args(hint)[0]


def _convert_tuple(value: Any, args: tuple, path: str, meta: dict) -> tuple:
    if not isinstance(value, (list, tuple)):
        raise InputError(path, f"expected a list of {len(args)} numbers, got {_shown(value)}")
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_convert(v, args[0], f"{path}.{i}", meta) for i, v in enumerate(value))
    if len(value) != len(args):
        raise InputError(path, f"expected a list of {len(args)} values, got {len(value)}")
    return tuple(_convert(v, a, f"{path}.{i}", meta) for i, (v, a) in enumerate(zip(value, args)))


def _to_float(value: Any, path: str) -> float:
    if isinstance(value, bool):
        raise InputError(path, f"expected a number, got {_shown(value)}")
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise InputError(path, f"expected a number, got {_shown(value)}") from None
    if not isinstance(value, (int, float)):
        raise InputError(path, f"expected a number, got {_shown(value)}")
    if not math.isfinite(value):
        raise InputError(path, f"{value} is not allowed; the value must be a finite number")
    return float(value)


def _to_int(value: Any, path: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise InputError(path, f"expected an integer, got {_shown(value)}")
    number = _to_float(value, path)
    if number != int(number):
        raise InputError(path, f"expected an integer, got {value!r}")
    return int(number)


def _check_range(number: float, path: str, meta: dict) -> float:
    bounds = [
        ("gt", lambda b: number > b),
        ("ge", lambda b: number >= b),
        ("lt", lambda b: number < b),
        ("le", lambda b: number <= b),
    ]
    for key, ok in bounds:
        bound = meta.get(key)
        if bound is not None and not ok(bound):
            raise InputError(path, f"{number!r} is out of range; allowed: {_range_text(meta)}")
    return number


def _range_text(meta: dict) -> str:
    low = f"{meta['gt']} < " if meta.get("gt") is not None else (
        f"{meta['ge']} <= " if meta.get("ge") is not None else "")
    high = f" < {meta['lt']}" if meta.get("lt") is not None else (
        f" <= {meta['le']}" if meta.get("le") is not None else "")
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    return f"{low}value{high}{unit}"


def _names(cls: type) -> str:
    return ", ".join(f.name for f in dataclasses.fields(cls))


def _join(path: str, key: Any) -> str:
    return f"{path}.{key}" if path else str(key)


def _shown(value: Any) -> str:
    kind = type(value).__name__
    text = repr(value)
    return f"{kind} {text if len(text) < 60 else text[:57] + '...'}"
