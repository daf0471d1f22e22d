"""Load YAML from ``configs/`` into frozen typed structs, with includes and ``--set`` overrides.

* A string value ending in ``.yaml`` is an include: it is replaced by that file's content
  (path relative to the configs directory), at any depth.
* ``--set a.b.c=VALUE`` overrides one field; VALUE is parsed as YAML, so numbers, lists and maps
  work. A VALUE that names a ``.yaml`` file is included like any other.
* Floats are read as YAML 1.2 reads them: ``3e-3`` is a number in a file and in ``--set``
  (PyYAML's YAML 1.1 rules need a dot, ``3.0e-3``, and turn ``3e-3`` into a string, which the
  typed field then rejects).
* A validation error names the file that supplied the field (or the ``--set`` that did) and the
  field's dotted path.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, TypeVar

import msgspec
import yaml

T = TypeVar("T")
_INCLUDE = re.compile(r"^[\w./-]+\.yaml$")
_PATH_IN_ERROR = re.compile(r" - at `\$((?:\.[\w-]+|\[\d+\])*)`")


class ConfigError(ValueError):
    """A configuration file, field or override is invalid; the message says which."""


class _Loader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that also reads a float without a dot (``3e-3``, ``1E+5``)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def yaml_load(text: Any) -> Any:
    """``yaml.safe_load`` with :class:`_Loader`'s float rule (every config file is read with it)."""
    return yaml.load(text, Loader=_Loader)  # a SafeLoader: plain data only, no objects


def _read_yaml(path: Path) -> Any:
    try:
        with path.open() as f:
            return yaml_load(f)
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: invalid YAML: {err}") from None


def _resolve(
    node: Any, where: tuple[str, ...], root: Path, sources: dict[tuple[str, ...], str]
) -> Any:
    """Replace include strings under ``node`` by file contents; note each file's position."""
    if isinstance(node, str) and _INCLUDE.match(node):
        path = root / node
        sources[where] = str(path)
        return _resolve(_read_yaml(path), where, root, sources)
    if isinstance(node, dict):
        return {k: _resolve(v, (*where, str(k)), root, sources) for k, v in node.items()}
    return node


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split ``a.b.c=VALUE`` into its path and its YAML-parsed value."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set {text!r}: expected KEY=VALUE, e.g. sim.domain.mass_scale=1.1")
    try:
        parsed = yaml_load(value) if value.strip() else ""
    except yaml.YAMLError as err:
        raise ConfigError(f"--set {text!r}: VALUE is not valid YAML: {err}") from None
    return key.strip().split("."), parsed


def _apply(raw: dict[str, Any], path: list[str], value: Any, text: str) -> None:
    node = raw
    for part in path[:-1]:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(f"--set {text!r}: {part!r} is not a section")
        node = child
    node[path[-1]] = value


def load(
    cls: type[T],
    root: Path,
    top: str,
    overrides: list[str] | tuple[str, ...] = (),
    extra: dict[str, Any] | None = None,
) -> T:
    """Load ``root/top`` (with includes), apply ``extra`` then ``overrides``, validate as ``cls``."""
    sources: dict[tuple[str, ...], str] = {(): str(root / top)}
    raw = _resolve(_read_yaml(root / top) or {}, (), root, sources)
    if not isinstance(raw, dict):
        raise ConfigError(f"{root / top}: expected a mapping at the top level")
    for key, value in (extra or {}).items():
        raw[key] = _resolve(value, (key,), root, sources)
    for text in overrides:
        path, value = parse_override(text)
        _apply(raw, path, value, text)
        sources[tuple(path)] = f"--set {text}"
        parent = raw
        for part in path[:-1]:
            parent = parent[part]
        parent[path[-1]] = _resolve(value, tuple(path), root, sources)
    try:
        return msgspec.convert(raw, cls)
    except msgspec.ValidationError as err:
        raise ConfigError(_explain(err, sources)) from None


def _explain(err: msgspec.ValidationError, sources: dict[tuple[str, ...], str]) -> str:
    """Rewrite msgspec's ``- at `$.a.b``` into ``file: field a.b: problem``."""
    text = str(err)
    match = _PATH_IN_ERROR.search(text)
    dotted = match.group(1).lstrip(".") if match else ""
    problem = _PATH_IN_ERROR.sub("", text)
    parts = tuple(p for p in re.split(r"\.|\[", dotted) if p and not p.endswith("]"))
    if problem.startswith("Object contains unknown field"):
        unknown = problem.split("`")[1] if "`" in problem else "?"
        parts = (*parts, unknown)
        problem = "unknown field"
    best = max((k for k in sources if parts[: len(k)] == k), key=len, default=())
    field = ".".join(parts) or "(top level)"
    return f"{sources[best]}: field {field}: {problem}"
