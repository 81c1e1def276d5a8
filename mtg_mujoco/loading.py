"""Loading a scenario: YAML text to plain data, `--set` overrides into it, and plain data to the
schema's frozen dataclasses, every key coerced to its annotated type and checked against its
range. What it builds is data; what must be built to be checked (the domain, the field, the
starts, the plug-ins) is checked by the Problem (scenario.py composes the two).

`build(data, source, resolve=False)` reads a stored record: no plug-in outside the package is
imported, so no user code runs; their settings are kept as data (`schema.Raw`).
"""

from __future__ import annotations

import dataclasses
import math
import re
import types
import typing
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from .checks import check
from .config import ScenarioError
from .registry import Registry
from .schema import Names, Plugins, Raw, Scenario, Tagged, sections

# The scenario files shipped inside the package, found by name from anywhere.
PACKAGED = Path(str(resources.files("mtg_mujoco") / "scenarios"))


def resolve_path(path: str | Path) -> Path:
    """A scenario file by path, or by the name of a packaged one ('static', 'moving.yaml')."""
    p = Path(path)
    if not p.exists() and p.parent == Path(".") and (PACKAGED / f"{p.stem}.yaml").is_file():
        return PACKAGED / f"{p.stem}.yaml"
    return p


def packaged() -> list[str]:
    """Names of the scenario files shipped with the package."""
    return sorted(p.stem for p in PACKAGED.glob("*.yaml"))


# --- YAML ------------------------------------------------------------------------------------

MAX_ALIASES = 100  # a configuration repeats a few things; a YAML "billion laughs" repeats many


class Loader(yaml.SafeLoader):
    """YAML for configuration: a key given twice, a key that is not a plain value, or more than
    MAX_ALIASES aliases are errors, and 1e6 is a number (YAML 1.1 wants 1.0e+6)."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self._aliases = getattr(self, "_aliases", 0) + 1
            if self._aliases > MAX_ALIASES:
                raise BadYaml(self.peek_event().start_mark.line + 1,
                              f"at most {MAX_ALIASES} aliases (*name)")
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            line = key_node.start_mark.line + 1
            if not isinstance(key, str | int | float | bool) and key is not None:
                raise BadYaml(line, "keys that are plain values (a list or mapping is given)")
            if key in seen:
                raise BadYaml(line, f"each key once ('{key}' is given again)")
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


class BadYaml(yaml.YAMLError):
    """YAML that parses but is not configuration: where (a line) and what was expected."""

    def __init__(self, line: int, expected: str):
        self.line, self.expected = line, expected


Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def parse_yaml(text: str, source: str) -> Any:
    """YAML text to plain data with `Loader`; raises ScenarioError naming the line."""
    try:
        return yaml.load(text, Loader=Loader)  # noqa: S506 - a SafeLoader subclass
    except BadYaml as e:
        raise ScenarioError(source, f"line {e.line}", e.expected) from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else "file"
        raise ScenarioError(source, where, "valid YAML") from None


def read_text(path: Path) -> str:
    """A configuration file's text (UTF-8); raises ScenarioError otherwise."""
    source = str(path)
    if not path.is_file():
        raise ScenarioError(source, None, "an existing scenario file, or one of the names "
                            + ", ".join(packaged()))
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise ScenarioError(source, None, f"a UTF-8 text file (byte {e.start} is not)") from None
    except OSError as e:
        raise ScenarioError(source, None, f"a readable file ({e.strerror})") from None


def read_yaml(path: Path) -> dict:
    source = str(path)
    data = parse_yaml(read_text(path), source)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError(source, "", "a mapping of keys at the top level", data)
    return data


# the keys whose value is a path: (section, key); a run folder keeps a copy of each file
FILES = (("field", "file"), ("domain", "file"), ("learned", "policy"))
FILE_KEYS = tuple(f"{sec}.{key}" for sec, key in FILES)


def absolute_files(data: dict, base: Path) -> None:
    """Make a relative path of FILES (`field.file`, `domain.file`, `learned.policy`)
    absolute, from `base` (a resolved scenario re-runs anywhere)."""
    for section, key in FILES:
        f = data.get(section)
        if isinstance(f, dict) and isinstance(f.get(key), str) and f[key]:
            f[key] = str((base / Path(f[key]).expanduser()).resolve())


# --- coercion --------------------------------------------------------------------------------


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return " or ".join(_type_name(a) for a in args) + " or null"
    if origin is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of ({_type_name(args[0])})"
        return f"a list of {len(args)} numbers"
    if dataclasses.is_dataclass(tp) or origin is dict:
        return "a mapping"
    if tp is Any:
        return "a value"
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}[tp]


INF = re.compile(r"[+-]?\.?inf(inity)?", re.IGNORECASE)


def coerce(tp: Any, value: Any, key: str, source: str, resolve: bool = True) -> Any:
    """Convert YAML data to the annotated type, or raise ScenarioError naming `key`."""
    origin = typing.get_origin(tp)

    def bad() -> ScenarioError:  # built only when raised: a message costs a repr
        return ScenarioError(source, key, _type_name(tp), value)

    if tp is Any:
        return value
    if origin is dict:  # dotted keys to values, checked where they are used
        if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
            raise bad()
        return dict(value)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return coerce(args[0], value, key, source, resolve)
    if origin is Literal:
        if value not in typing.get_args(tp):
            raise bad()
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list | tuple):
            raise bad()
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(coerce(args[0], v, f"{key}[{i}]", source, resolve)
                         for i, v in enumerate(value))
        if len(value) != len(args):
            raise bad()
        return tuple(coerce(a, v, f"{key}[{i}]", source, resolve)
                     for i, (a, v) in enumerate(zip(args, value)))
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise bad()
        return build_section(tp, value, key, source, resolve)
    return _scalar(tp, value, bad)


def _scalar(tp: type, value: Any, bad) -> Any:
    if tp is bool:
        if not isinstance(value, bool):
            raise bad()
        return value
    if tp is int:  # numpy's integers too (np.int64 from arrays), never a bool
        if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
            raise bad()
        return int(value)
    if tp is float:
        if isinstance(value, str) and INF.fullmatch(value.strip()):
            # 'inf' as written by hand (YAML's own spelling is .inf), or by JSON writers.
            return -math.inf if value.strip().startswith("-") else math.inf
        if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer
                                                                 | np.floating) \
                or math.isnan(value):
            raise bad()
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise bad()
        return value
    raise TypeError(f"unsupported annotation {tp!r}")


def _keys(cls: type) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(cls) if not f.metadata.get("hidden")}


def _checked(f: dataclasses.Field, v: Any, value: Any, key: str, source: str,
             resolve: bool) -> None:
    """A key's own check: a predicate and its description (or the names of plug-ins)."""
    check = f.metadata.get("check")
    if check is None:
        return
    if isinstance(check, Names):
        if not check.ok(v, resolve):
            raise ScenarioError(source, key, check.text(v), value)
        return
    if not check[0](v):
        raise ScenarioError(source, key, check[1](v) if callable(check[1]) else check[1], value)


def build_section(cls: type, data: dict, prefix: str, source: str, resolve: bool = True,
                  also: tuple[str, ...] = ()) -> Any:
    """`cls` from `data`, every key checked (a Tagged section's kind's keys and a section's
    plug-ins' sections too); `also`: further keys to offer in the message."""
    plugins = _plugin_sections(cls, data, resolve) if issubclass(cls, Plugins) else {}
    if issubclass(cls, Tagged):
        return _build_tagged(cls, data, prefix, source, resolve, plugins)
    fields = _keys(cls)
    kwargs = _build_keys(cls, fields, data, prefix, source, resolve, [*plugins, *also])
    if plugins:
        kwargs[cls.PLUGINS[0]] = _build_plugins(plugins, data, prefix, source, resolve)
    return cls(**kwargs)


def _where(prefix: str, key: Any) -> str:
    return f"{prefix}.{key}" if prefix else str(key)


def _unknown(key: str, prefix: str, names) -> str:
    """What a key that is not in the schema was expected to be."""
    from .registry import METHODS

    if not prefix and key in METHODS.on_request():  # a method's section, the method unnamed
        return f"to be left out unless methods names {key} (the method it sets)"
    return "one of the keys " + ", ".join(names)


def _build_keys(cls, fields, data, prefix, source, resolve, extra) -> dict:
    """The section's own keys from `data` (the keys in `extra`, its plug-ins', left out)."""
    for key in data:
        if key not in fields and key not in extra:
            raise ScenarioError(source, _where(prefix, key),
                                _unknown(key, prefix, [*fields, *extra]))
    for name, f in fields.items():
        if name not in data and f.default is dataclasses.MISSING \
                and f.default_factory is dataclasses.MISSING:
            raise ScenarioError(source, _where(prefix, name), "a value (this key is required)")
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, value in data.items():
        if name not in fields:
            continue
        key = _where(prefix, name)
        v = coerce(hints[name], value, key, source, resolve)
        _checked(fields[name], v, value, key, source, resolve)
        kwargs[name] = v
    return kwargs


def _plugin_sections(cls: type, data: dict, resolve: bool) -> dict[str, type | None]:
    """The plug-ins' sections a Plugins section may hold: every registered plug-in with
    settings, those its naming key names, and (reading a record) any other key, kept as data."""
    _, reg, named, _ = cls.PLUGINS
    out = sections(reg, data.get(named, _default(cls, named)), resolve)
    if not resolve:  # a record's sections of plug-ins that are not imported: kept as data
        known = set(_keys(cls)) | set(out)
        tagged = issubclass(cls, Tagged)
        if tagged:  # beside a kind's keys, which are plain values (a section is a mapping)
            tag, kinds = cls.TAG
            known |= set(kind_keys(kinds, data.get(tag, _default(cls, tag)), False) or [])
        out.update({k: None for k, v in data.items()
                    if k not in known and (isinstance(v, dict) or not tagged)})
    return out


def _default(cls: type, name: str) -> Any:
    f = _keys(cls)[name]
    return f.default if f.default_factory is dataclasses.MISSING else f.default_factory()


def _build_plugins(plugins: dict, data: dict, prefix: str, source: str,
                   resolve: bool) -> tuple[tuple[str, Any], ...]:
    out = []
    for sec, config in plugins.items():
        value = data.get(sec, {})
        key = _where(prefix, sec)
        if config is None:  # not imported: its settings as they were written
            if not isinstance(value, dict):
                raise ScenarioError(source, key, "a mapping", value)
            if sec in data:
                out.append((sec, Raw(value)))
            continue
        out.append((sec, coerce(config, value, key, source, resolve)))
    return tuple(out)


def kind_keys(reg: Registry, kind: str, resolve: bool = True) -> list[str] | None:
    """The keys of a kind's own settings ([] for one without, or one that cannot be loaded;
    None for one whose code is not imported here)."""
    if not resolve and not reg.trusted(kind):
        return None
    try:
        config = reg.config(kind)
    except KeyError:
        return []
    return [f.name for f in dataclasses.fields(config)] if config is not None else []


def _build_tagged(cls: type, data: dict, prefix: str, source: str, resolve: bool,
                  plugins: dict) -> Any:
    """A Tagged section: its own keys, then its kind's, each checked; a key of another kind is
    refused naming the kinds it belongs to."""
    tag, reg = cls.TAG
    common = _keys(cls)
    section = _Plain.of(cls)(**_build_keys(cls, common, {k: v for k, v in data.items()
                                                         if k in common}, prefix, source,
                                           resolve, []))
    kind = getattr(section, tag)
    keys = kind_keys(reg, kind, resolve)
    rest = {k: v for k, v in data.items() if k not in common and k not in plugins}
    if keys is None:  # a record's kind whose code is not imported: its keys kept as data
        own: Any = Raw(rest) if rest else None
    else:
        for key in rest:
            if key in keys:
                continue
            owners = [n for n in reg.names() if key in (kind_keys(reg, n, resolve) or [])]
            if owners:
                chosen = " (auto runs a filter with its defaults: name the kind to set its " \
                    "keys)" if kind == "auto" else ""
                raise ScenarioError(source, _where(prefix, key), f"to be left out unless "
                                    f"{prefix}.{tag} is " + " or ".join(owners) + chosen,
                                    data[key])
            raise ScenarioError(source, _where(prefix, key), "one of the keys "
                                + ", ".join([*common, *keys, *plugins]))
        try:
            config = reg.config(kind) if kind in reg else None
        except KeyError:  # a registered kind whose module does not import
            raise ScenarioError(source, f"{prefix}.{tag}", reg.expected(kind), kind) from None
        own = None if config is None else build_section(config, rest, prefix, source, resolve)
    kwargs = {k: getattr(section, k) for k in common}
    if plugins:
        kwargs[cls.PLUGINS[0]] = _build_plugins(plugins, data, prefix, source, resolve)
    return cls(**kwargs, own=own)


class _Plain:
    """A Tagged section's own keys alone, as a plain dataclass to build and check."""

    _made: dict[type, type] = {}

    @classmethod
    def of(cls, tagged: type) -> type:
        if tagged not in cls._made:
            fields = [(f.name, typing.get_type_hints(tagged)[f.name], dataclasses.field(
                default=f.default, default_factory=f.default_factory, metadata=f.metadata))
                for f in dataclasses.fields(tagged) if not f.metadata.get("hidden")]
            cls._made[tagged] = dataclasses.make_dataclass(f"{tagged.__name__}Keys", fields,
                                                           frozen=True)
        return cls._made[tagged]


# --- overrides -------------------------------------------------------------------------------


def _schema_keys(cls: Any, node: dict) -> tuple[list[str], dict[str, type | None]]:
    """The keys `--set` may name below a section of type `cls` (its own, its kinds', its
    plug-ins'), and its plug-ins' sections."""
    if not dataclasses.is_dataclass(cls):
        return [], {}
    names = list(_keys(cls))
    plugins = _plugin_sections(cls, node, True) if issubclass(cls, Plugins) else {}
    names += [p for p in plugins if p not in names]
    if issubclass(cls, Tagged):  # any kind's key: which kind it must belong to is checked later
        tag, reg = cls.TAG
        kinds = list(reg.names())
        if reg.known(node.get(tag)) and node[tag] not in kinds:  # a kind named by entry point
            kinds.append(node[tag])
        for n in kinds:
            names += [k for k in (kind_keys(reg, n) or []) if k not in names]
    return names, plugins


def set_key(data: dict, dotted: str, value: Any) -> None:
    """Put `value` at `a.b.c` in nested dicts, checking the path against the schema."""
    parts = dotted.split(".")
    cls: Any = Scenario
    node = data
    for i, part in enumerate(parts):
        names, plugins = _schema_keys(cls, node)
        tagged = isinstance(cls, type) and issubclass(cls, Tagged)
        if part not in names:
            raise ScenarioError("--set", ".".join(parts[: i + 1]),
                                _unknown(part, ".".join(parts[:i]), names) if names else
                                "no sub-key")
        if i == len(parts) - 1:
            if tagged and part == cls.TAG[0] and node.get(part) != value:  # its keys go
                _, reg = cls.TAG
                keep = [f.name for f in dataclasses.fields(cls)] + list(plugins) + (
                    kind_keys(reg, value) or [] if reg.known(value) else [])
                for k in [k for k in node if k not in keep]:
                    del node[k]
            node[part] = value
            return
        own = {f.name for f in dataclasses.fields(cls)}
        sub = plugins[part] if part in plugins else \
            typing.get_type_hints(cls)[part] if part in own else None
        if not dataclasses.is_dataclass(sub):  # a kind's key, or a plain value
            raise ScenarioError("--set", ".".join(parts[: i + 2]), "no sub-key")
        cls = sub
        child = node.get(part)
        if not isinstance(child, dict):
            child = {}
            node[part] = child
        node = child


def parse_overrides(items: list[str]) -> list[tuple[str, Any]]:
    """`key.path=value` strings to (key, YAML-parsed value) pairs."""
    out = []
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ScenarioError("--set", item, "key.path=value")
        try:
            value = yaml.load(text, Loader=Loader)  # noqa: S506 - a SafeLoader subclass
        except yaml.YAMLError:
            raise ScenarioError("--set", key, "a YAML value", text) from None
        out.append((key.strip(), value))
    return out


# --- plain data to a Scenario ----------------------------------------------------------------


def build(data: dict, source: str = "<dict>", resolve: bool = True) -> Scenario:
    """A Scenario from plain data, every key checked, and the checks of one key against
    another (checks.py); nothing is built. With `resolve` false, plug-ins outside the package
    are not imported (a stored record)."""
    s = build_section(Scenario, data, "", source, resolve)
    check(s, source)
    return s
