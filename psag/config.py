"""Typed, frozen stage configs loaded from params.yaml.

params.yaml holds `profile: <name>`, one section per stage (`corpus:`, `robot:`, ...) and
`profiles: {<name>: {<section>: {...}}}`. The chosen profile's entry for a section is deep-merged
over that section, then the result is checked against the stage's frozen dataclass: an unknown key,
a missing required key or a value of the wrong type raises ConfigError naming the dotted key.
The profile is, in order of precedence: the `profile` argument, env PSAG_PROFILE, the file's choice.

The same path reads other YAML files into frozen dataclasses (`load_yaml`: scene specs, robot
scenarios): `from_mapping` checks keys and types; a dataclass's `__post_init__` checks what spans
fields; a field made with `keyed()` is written as a mapping from each item's name to the rest of it;
a class with a `from_config(data, key)` classmethod reads itself (a YAML form unlike its fields).
"""
from __future__ import annotations

import dataclasses
import math
import os
import pathlib
import types
import typing
from typing import Any, Literal, Mapping, Union

import yaml

PROFILE_ENV = "PSAG_PROFILE"


class ConfigError(ValueError):
    """A problem in a configuration file (params.yaml, a scene spec, a robot scenario); the message
    names the file and the dotted key."""


def read_params(params_path: str | os.PathLike = "params.yaml") -> dict:
    """The raw mapping of params.yaml (a missing or malformed file is a ConfigError)."""
    return read_yaml(params_path, "parameter file")


def read_yaml(path: str | os.PathLike, what: str = "file") -> dict:
    """The top-level mapping of YAML file `path` (missing, malformed or not a mapping: ConfigError)."""
    path = pathlib.Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError(f"{path}: {what} not found") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping, got {type(data).__name__}")
    return data


def resolve_profile(params: dict, profile: str | None = None, source: str = "params.yaml") -> str:
    """The profile name in force: argument, then env PSAG_PROFILE, then the file's `profile`."""
    name = profile or os.environ.get(PROFILE_ENV) or params.get("profile")
    profiles = params.get("profiles") or {}
    if not isinstance(profiles, dict):
        raise ConfigError(f"{source}: key 'profiles' must be a mapping of profile names")
    if name is None:
        return ""  # no profile chosen anywhere: sections are used as written
    if not isinstance(name, str):
        raise ConfigError(f"{source}: key 'profile' must be a string, got {name!r}")
    if name not in profiles:
        known = ", ".join(sorted(profiles)) or "none"
        raise ConfigError(f"{source}: unknown profile {name!r} (profiles defined: {known})")
    return name


def deep_merge(base: Any, over: Any) -> Any:
    """`over` merged into `base`: mappings merge key by key, anything else is replaced."""
    if isinstance(base, dict) and isinstance(over, dict):
        out = dict(base)
        for key, value in over.items():
            out[key] = deep_merge(base[key], value) if key in base else value
        return out
    return over


def section_params(section: str, params_path: str | os.PathLike = "params.yaml",
                   profile: str | None = None) -> tuple[dict, str]:
    """The raw mapping of `section` after the profile is applied, and the profile's name."""
    params = read_params(params_path)
    source = str(params_path)
    name = resolve_profile(params, profile, source)
    if section not in params:
        raise ConfigError(f"{source}: no section {section!r}")
    base = params[section] or {}
    if not isinstance(base, dict):
        raise ConfigError(f"{source}: section {section!r} must be a mapping")
    over = ((params.get("profiles") or {}).get(name) or {}).get(section) or {} if name else {}
    if not isinstance(over, dict):
        raise ConfigError(f"{source}: profiles.{name}.{section} must be a mapping")
    return deep_merge(base, over), name


def load_config(section: str, cls: type, params_path: str | os.PathLike = "params.yaml",
                profile: str | None = None):
    """The `section` of params.yaml, with the profile applied, as an instance of frozen dataclass `cls`."""
    if not (dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen):
        raise TypeError(f"{cls!r} must be a frozen dataclass")
    raw, name = section_params(section, params_path, profile)
    try:
        return check_output_paths(from_mapping(cls, raw, section), section)
    except ConfigError as exc:
        where = f" (profile {name!r})" if name else ""
        raise ConfigError(f"{params_path}{where}: {exc}") from None


def load_yaml(path: str | os.PathLike, cls: type, given: Mapping[str, Any] | None = None,
              what: str = "file"):
    """YAML file `path` as frozen dataclass `cls`; `given` fills fields the file does not hold
    (its name, its digest). Every error is a ConfigError naming the file and the dotted key."""
    data = read_yaml(path, what)
    try:
        return from_mapping(cls, data, "", given)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


KEYED = "psag.keyed"  # field metadata: a tuple of named items written as {name: item}


def keyed(default: Any = dataclasses.MISSING):
    """A `tuple[Item, ...]` field written in YAML as a mapping from each item's `name` to the rest."""
    return dataclasses.field(default=default, metadata={KEYED: True})


def from_mapping(cls: type, data: Any, key: str, given: Mapping[str, Any] | None = None):
    """Build dataclass `cls` from a plain mapping, checking every value; `key` is the dotted prefix.
    `given` holds values of fields that do not come from the mapping (a key naming one is unknown)."""
    given = dict(given or {})
    if not isinstance(data, dict):
        raise ConfigError(f"{key or 'top level'}: expected a mapping for {cls.__name__}, got {_show(data)}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init and f.name not in given}
    unknown = sorted(set(data) - set(fields), key=str)
    if unknown:
        allowed = ", ".join(fields)
        raise ConfigError(f"{_join(key, unknown[0])}: unknown key (allowed: {allowed})")
    values = given
    for name, field in fields.items():
        dotted = _join(key, name)
        if name in data:
            if field.metadata.get(KEYED):
                values[name] = _keyed_items(hints[name], data[name], dotted)
            else:
                values[name] = convert(hints[name], data[name], dotted)
        elif field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{dotted}: missing required key ({_type_name(hints[name])})")
    try:
        return cls(**values)
    except (ValueError, TypeError) as exc:  # a __post_init__ check of the dataclass itself
        raise ConfigError(_post_init_message(cls, key, str(exc))) from None


def _post_init_message(cls: type, key: str, msg: str) -> str:
    """A __post_init__ message under `key`; one that starts with "<field>: " names that field's key."""
    head = msg.split(":", 1)[0]
    if head in {f.name for f in dataclasses.fields(cls)}:
        return _join(key, msg)
    return f"{key}: {msg}" if key else msg


def _keyed_items(tp: Any, value: Any, key: str) -> tuple:
    """{name: {...}} as a tuple of dataclass items whose `name` is the key."""
    item = typing.get_args(tp)[0]
    if value is None:
        return ()
    if not isinstance(value, dict):
        raise ConfigError(f"{key}: expected a mapping of names to {item.__name__}, got {_show(value)}")
    return tuple(from_mapping(item, v if v is not None else {}, _join(key, n), {"name": str(n)})
                 for n, v in value.items())


def convert(tp: Any, value: Any, key: str) -> Any:
    """`value` checked against type `tp` (and converted: list -> tuple, int -> float, str -> Path)."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if isinstance(tp, type) and hasattr(tp, "from_config"):  # a type with its own YAML form
        return tp.from_config(value, key)
    if origin is Union or origin is types.UnionType:
        if value is None and type(None) in args:
            return None
        errors = []
        for option in args:
            if option is type(None):
                continue
            try:
                return convert(option, value, key)
            except ConfigError as exc:
                errors.append(exc)
        raise ConfigError(f"{key}: expected {_type_name(tp)}, got {_show(value)}")
    if origin is Literal:
        if value in args and not (isinstance(value, bool) and not any(a is value for a in args)):
            return value
        raise ConfigError(f"{key}: expected one of {list(args)}, got {_show(value)}")
    if dataclasses.is_dataclass(tp):
        return from_mapping(tp, value, key)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected {_type_name(tp)} (a list), got {_show(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(convert(args[0], v, _item_key(key, i, v)) for i, v in enumerate(value))
        if args and len(value) != len(args):
            raise ConfigError(f"{key}: expected {len(args)} items ({_type_name(tp)}), got {len(value)}")
        if not args:
            return tuple(value)
        return tuple(convert(a, v, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if origin is list:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected {_type_name(tp)}, got {_show(value)}")
        item = args[0] if args else Any
        return [convert(item, v, _item_key(key, i, v)) for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{key}: expected {_type_name(tp)}, got {_show(value)}")
        ktype, vtype = args if args else (Any, Any)
        return {convert(ktype, k, f"{key}.{k}"): convert(vtype, v, _join(key, k)) for k, v in value.items()}
    if tp is bool:
        if isinstance(value, bool):
            return value
        raise ConfigError(f"{key}: expected bool, got {_show(value)}")
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise ConfigError(f"{key}: expected int, got {_show(value)}")
    if tp is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        if isinstance(value, str) and value.strip().lower() in ("inf", "+inf", "-inf", "infinity"):
            return -math.inf if value.strip().startswith("-") else math.inf
        raise ConfigError(f"{key}: expected float, got {_show(value)}")
    if tp is str:
        if isinstance(value, str):
            return value
        raise ConfigError(f"{key}: expected str, got {_show(value)}")
    if tp is pathlib.Path:
        if isinstance(value, str):
            return pathlib.Path(value)
        raise ConfigError(f"{key}: expected a path string, got {_show(value)}")
    raise TypeError(f"{key}: config type {tp!r} is not supported by psag.config")


OUTPUT_PATH = "psag.output_path"  # field metadata marking a path a stage writes to


def output_path(default: str):
    """A config field holding a path a stage writes to (checked by check_output_paths)."""
    return dataclasses.field(default=default, metadata={OUTPUT_PATH: True})


def check_output_paths(cfg: Any, key: str) -> Any:
    """`cfg`, after checking that every output path in it (fields made with output_path, nested
    configs included) stays inside the repository's data/ folder: a relative path must lie below
    data/ (no `..` out of it); an absolute path is taken as meant. The error names the dotted key."""
    for f in dataclasses.fields(cfg):
        value, dotted = getattr(cfg, f.name), _join(key, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            check_output_paths(value, dotted)
        elif f.metadata.get(OUTPUT_PATH) and value is not None:
            path = pathlib.PurePosixPath(os.path.normpath(str(value)))
            if not path.is_absolute() and (path.parts[:1] != ("data",) or len(path.parts) < 2):
                raise ConfigError(f"{dotted}: output path {str(value)!r} is outside the repository's data/ "
                                  "folder; use a path below data/ (or an absolute path, on purpose)")
    return cfg


def to_plain(obj: Any) -> Any:
    """A config (or part of one) as JSON-able plain data: dataclasses -> dicts, tuples -> lists."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): to_plain(v) for k, v in obj.items()}
    if isinstance(obj, pathlib.PurePath):
        return str(obj)
    if isinstance(obj, float) and math.isinf(obj):
        return "inf" if obj > 0 else "-inf"  # JSON has no infinity
    return obj


def _item_key(key: str, i: int, value: Any) -> str:
    """A list item's dotted key: by its `name` where it has one (objects.dough), else by index."""
    name = value.get("name") if isinstance(value, dict) else None
    return _join(key, name) if isinstance(name, str) and name else f"{key}[{i}]"


def _join(prefix: str, name: Any) -> str:
    return f"{prefix}.{name}" if prefix else str(name)


def _show(value: Any) -> str:
    text = repr(value)
    return f"{type(value).__name__} {text if len(text) < 60 else text[:57] + '...'}"


def _type_name(tp: Any) -> str:
    if isinstance(tp, type) and typing.get_origin(tp) is None:
        return tp.__name__
    return str(tp).replace("typing.", "")
