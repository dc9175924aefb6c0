"""TOML files -> frozen dataclasses, strictly (unknown keys and wrong types are errors).

Every parameter the tool uses lives in a file the user can replace (vehicle, analysis
tuning, missions, mappings); this module is the one way they are read, so a typo in a
key is reported with the file and the key path instead of being silently ignored.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import tomllib
import types
import typing
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

from .errors import ConfigError

T = TypeVar("T")


def read_toml(path: str | Path) -> dict[str, Any]:
    from .paths import check_input_file

    path = check_input_file(path, error=ConfigError, what="TOML file")
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML ({exc})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML (not UTF-8 text: byte 0x{exc.object[exc.start]:02x} "
                          f"at offset {exc.start})") from None
    except RecursionError:
        raise ConfigError(f"{path}: invalid TOML (nested too deeply)") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from None


def packaged_data(name: str) -> Path:
    """Path of a file shipped in ``mares_logs/data`` (e.g. ``"vehicle_mares.toml"``)."""
    return Path(str(resources.files("mares_logs") / "data" / name))


def _coerce(tp: Any, value: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a table, got {type(value).__name__}")
        return from_dict(tp, value, where)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        last: ConfigError | None = None
        for a in args:
            try:
                return _coerce(a, value, where)
            except ConfigError as exc:
                last = exc
        raise last or ConfigError(f"{where}: invalid value {value!r}")
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: expected an array, got {type(value).__name__}")
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(args[0], v, f"{where}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(f"{where}: expected {len(args)} items, got {len(value)}")
        return tuple(_coerce(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a table, got {type(value).__name__}")
        _, vt = typing.get_args(tp)
        return {k: _coerce(vt, v, f"{where}.{k}") for k, v in value.items()}
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        try:
            v = float(value)
        except OverflowError:
            raise ConfigError(f"{where}: number too large ({str(value)[:20]}...)") from None
        if not math.isfinite(v):  # nan / inf are valid TOML, never a valid setting here
            raise ConfigError(f"{where}: must be a finite number, is {value!r}")
        return v
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if tp is Any:
        return value
    raise ConfigError(f"{where}: unsupported type {tp}")  # a bug in the dataclass declaration


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    """``typing.get_type_hints`` once per class: it evaluates every string annotation anew
    (2,300 evaluations, half the 0.1 s of loading the built-in mappings at each start)."""
    return typing.get_type_hints(cls)


def from_dict(cls: type[T], data: dict[str, Any], where: str = "") -> T:
    """Build dataclass ``cls`` from ``data``; missing keys take the dataclass defaults."""
    hints = _hints(cls)
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"{where or cls.__name__}: unknown key(s) {unknown}; known: {sorted(names)}")
    kwargs = {}
    for f in dataclasses.fields(cls):
        if not f.init or f.name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:  # type: ignore[misc]
                raise ConfigError(f"{where or cls.__name__}: missing key '{f.name}'")
            continue
        kwargs[f.name] = _coerce(hints[f.name], data[f.name], f"{where}.{f.name}" if where else f.name)
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{where or cls.__name__}: {exc}") from None


#: field metadata key: leave the field out of :func:`to_dict` (and so of hashes and recorded
#: configurations) while it holds its default, so adding an optional key to a dataclass does not
#: change the recorded configuration of files that do not use it
OMIT_DEFAULT = "omit_when_default"


def require_positive(obj: Any, names: list[str]) -> None:
    """For ``__post_init__`` of config dataclasses: each named field must be > 0."""
    for n in names:
        v = getattr(obj, n)
        if not v > 0:
            raise ValueError(f"{n} must be > 0, is {v}")


def require_non_negative(obj: Any, names: list[str]) -> None:
    """For ``__post_init__`` of config dataclasses: each named field must be >= 0."""
    for n in names:
        v = getattr(obj, n)
        if not v >= 0:
            raise ValueError(f"{n} must be >= 0, is {v}")


def to_dict(obj: Any) -> Any:
    """Dataclass -> plain dict (for recording the effective configuration)."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if not (f.metadata.get(OMIT_DEFAULT) and getattr(obj, f.name) == f.default)}
    if isinstance(obj, tuple | list):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj


#: keys that say where a configuration was read from, not what it is: recorded, never hashed, so
#: the same configuration has the same hash whatever the install path or file name (issue 15)
PATH_KEYS = frozenset({"source", "vehicle_source", "analysis_file"})
#: how deep the file-path keys sit in the hashed objects ({"analysis": {"source": ...}}, a vehicle's
#: own "source"); deeper "source" keys are descriptions (a thrust curve's citation) and stay hashed
PATH_DEPTH = 2


def _without_paths(obj: Any, depth: int = 0) -> Any:
    """``obj`` with the values of :data:`PATH_KEYS` blanked (kept as "", so a configuration recorded
    with an empty source hashes as before)."""
    if isinstance(obj, dict):
        return {k: ("" if k in PATH_KEYS and depth <= PATH_DEPTH else _without_paths(v, depth + 1))
                for k, v in obj.items()}
    if isinstance(obj, list):
        return [_without_paths(v, depth + 1) for v in obj]
    return obj


def config_hash(obj: Any) -> str:
    """Short stable hash of an effective configuration: its values, not the paths of the files
    they came from (:data:`PATH_KEYS` blanked)."""
    blob = json.dumps(_without_paths(to_dict(obj)), sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:12]


def load(cls: type[T], path: str | Path | None, *, default_file: str | None = None, record_source: bool = False,
         edit: Any = None) -> T:
    """Load ``cls`` from a TOML file: strict keys and types, errors as one
    :class:`~mares_logs.errors.ConfigError` line starting with the file's path.

    ``path`` None: the shipped ``default_file`` (:func:`packaged_data`). ``record_source``: set the
    ``source`` key to the file's path unless the file sets it. ``edit(data) -> data`` changes the
    table before it is checked (e.g. command-line overrides)."""
    if path is None:
        if default_file is None:
            raise TypeError("config.load: give a path or a default_file")
        path = packaged_data(default_file)
    path = Path(path)
    data = dict(read_toml(path))
    if edit is not None:
        data = edit(data)
    if record_source:
        data.setdefault("source", str(path))
    try:
        return from_dict(cls, data, where=str(path))
    except ConfigError as exc:
        msg = str(exc)
        raise ConfigError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None
