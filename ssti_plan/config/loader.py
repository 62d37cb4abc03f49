"""Loading the configuration: package defaults < user YAML file < explicit overrides.

Errors are :class:`ConfigError` naming the file (or ``--set``) and the dotted key.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from ssti_plan.config.schema import Config

DEFAULT_SOURCE = "default"
OVERRIDE_SOURCE = "override"


class ConfigError(ValueError):
    """A configuration file or override is invalid; the message names the source and key."""

    def __init__(self, message: str, source: str = "", key: str = "") -> None:
        super().__init__(message)
        self.source = source
        self.key = key


@dataclass(frozen=True)
class LoadedConfig:
    """The effective config plus where every leaf value came from (dotted key -> source)."""

    config: Config
    sources: Mapping[str, str]


def _default_text() -> str:
    return resources.files("ssti_plan.config").joinpath("default.yaml").read_text("utf-8")


def _read_yaml(text: str, source: str) -> dict[str, Any]:
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{source}:{mark.line + 1}" if mark is not None else source
        raise ConfigError(f"{where}: not valid YAML: {exc}", source) from exc
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: the top level must be a mapping of sections", source)
    return data


def _key_lines(text: str) -> dict[str, int]:
    """Dotted key -> 1-based line number in a YAML text (best effort; {} if unparsable)."""
    try:
        root = yaml.compose(text)
    except yaml.YAMLError:
        return {}
    out: dict[str, int] = {}

    def walk(node: yaml.Node, prefix: str) -> None:
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                key = f"{prefix}{k.value}"
                out[key] = k.start_mark.line + 1
                walk(v, key + ".")

    if root is not None:
        walk(root, "")
    return out


def _leaves(d: Mapping[str, Any], prefix: str = "") -> Iterable[tuple[str, Any]]:
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            yield from _leaves(v, key + ".")
        else:
            yield key, v


def _merge(base: dict[str, Any], upd: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in upd.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _merge(dict(out[k]), v)
        else:
            out[k] = v
    return out


def _validate(data: Mapping[str, Any], source_of: Mapping[str, str]) -> Config:
    try:
        return Config.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(p) for p in err["loc"])
        # the most specific source that set this key (or a parent of it)
        src = source_of.get(key)
        if src is None:
            parents = [k for k in source_of if key.startswith(k + ".") or k.startswith(key + ".")]
            src = source_of[parents[0]] if parents else DEFAULT_SOURCE
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown key (typo?)"
        raise ConfigError(f"{src}: {key}: {msg} (got {err.get('input')!r})", src, key) from exc


def parse_override(text: str) -> tuple[str, Any]:
    """``"vehicle.length_m=5.0"`` -> ``("vehicle.length_m", 5.0)`` (value parsed as YAML)."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: expected KEY=VALUE, e.g. vehicle.length_m=5.0",
                          OVERRIDE_SOURCE)
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ConfigError(f"--set {text!r}: malformed key", OVERRIDE_SOURCE, key)
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError as exc:
        raise ConfigError(f"--set {text!r}: bad value: {exc}", OVERRIDE_SOURCE, key) from exc
    return key, value


def _nest(key: str, value: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    cur = out
    parts = key.split(".")
    for p in parts[:-1]:
        cur[p] = {}
        cur = cur[p]
    cur[parts[-1]] = value
    return out


MAX_YAML_BYTES = 1024 * 1024
"""Largest config or scenario file read (real ones are a few kB)."""


def read_yaml_file(path: str | Path, what: str, max_bytes: int = MAX_YAML_BYTES) -> str:
    """The UTF-8 text of a config or scenario file: a regular file of at most ``max_bytes``
    (a device or FIFO is refused without blocking), ConfigError naming the file otherwise."""
    from rndf import ParseError
    from rndf.parser import read_bounded

    try:
        data = read_bounded(path, max_bytes)
    except ParseError as exc:
        msg = str(exc).split(":0: ", 1)[-1]
        raise ConfigError(f"{path}: cannot read {what}: {msg}", str(path)) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: {what} is not UTF-8 text (byte {exc.start})",
                          str(path)) from None
    if "\x00" in text:
        raise ConfigError(f"{path}: {what} contains a NUL byte (a binary file?)", str(path))
    return text


def load_config(
    path: str | Path | None = None,
    overrides: Mapping[str, Any] | Iterable[str] | None = None,
) -> LoadedConfig:
    """Load the effective configuration.

    path: a user YAML file (partial: only the keys it changes).
    overrides: ``{"vehicle.length_m": 5.0}`` or ``["vehicle.length_m=5.0", ...]``.
    """
    data = _read_yaml(_default_text(), DEFAULT_SOURCE)
    sources = {k: DEFAULT_SOURCE for k, _ in _leaves(data)}
    layers: list[tuple[str, dict[str, Any]]] = []
    line_sources: dict[str, str] = {}  # key -> "file:line" for error messages
    if path is not None:
        p = Path(path)
        text = read_yaml_file(p, "config file")
        lines = _key_lines(text)
        layer = _read_yaml(text, str(p))
        line_sources.update({k: f"{p}:{n}" for k, n in lines.items()})
        layers.append((str(p), layer))
    if overrides:
        items = (
            overrides.items() if isinstance(overrides, Mapping)
            else (parse_override(s) for s in overrides)
        )
        for key, value in items:
            layers.append((OVERRIDE_SOURCE, _nest(key, value)))
    for src, layer in layers:
        for k, _ in _leaves(layer):
            sources[k] = src
        data = _merge(data, layer)
        # validate after each layer so the error names the layer (file and line) that broke it
        _validate(data, {**sources, **line_sources} if src != OVERRIDE_SOURCE else sources)
    return LoadedConfig(config=_validate(data, sources), sources=sources)


def default_config() -> Config:
    """The package defaults."""
    return load_config().config
