"""Option overrides by dotted path (``--set hand_finder.tip_front_m=0``).

A tracker option is a field of a frozen dataclass (``TrackerOptions`` and the stage options it
holds); ``apply_overrides(options, ["a.b=v", ...])`` returns a copy with each named field
replaced, built with :func:`dataclasses.replace` so that every stage's own validation runs on
the new values. The value is read as JSON (``0.1``, ``true``, ``[1, 2]``, ``"rgbd"``) or, when it
is not JSON, as a bare string; it must fit the field's current type (an int field takes no
0.5, a tuple field takes a list). Any mistake is one :class:`ConfigError` naming the override
and what to write instead.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

from .errors import ConfigError


def parse_override(text: str) -> tuple[list[str], Any]:
    """``"a.b=v"`` -> (["a", "b"], v)."""
    path, sep, raw = text.partition("=")
    names = [p.strip() for p in path.split(".")]
    if not sep or not all(names):
        raise ConfigError(f"--set {text}: write OPTION=VALUE, e.g. --set "
                          "hand_finder.tip_front_m=0.1")
    raw = raw.strip()
    try:
        value = json.loads(raw)
    except ValueError:
        value = raw
    return names, value


def _coerce(text: str, name: str, old: Any, value: Any) -> Any:
    """``value`` in the type of the field's current value ``old``."""
    if isinstance(old, bool):
        if isinstance(value, bool):
            return value
    elif isinstance(old, int) and not isinstance(old, bool):
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif isinstance(old, float):
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif isinstance(old, tuple):
        if isinstance(value, list):
            return tuple(value)
    elif isinstance(old, str):
        if isinstance(value, str):
            return value
    elif old is None:  # (an optional field: its own validation judges the value)
        if value is None or isinstance(value, (str, int, float)):
            return value
    raise ConfigError(f"--set {text}: {name} is {type(old).__name__} ({old!r}), not "
                      f"{json.dumps(value)}")


def _replace(text: str, obj: Any, names: list[str], value: Any) -> Any:
    fields = {f.name for f in dataclasses.fields(obj)}
    name = names[0]
    if name not in fields:
        near = sorted(f for f in fields if not f.startswith("_"))
        raise ConfigError(f"--set {text}: {type(obj).__name__} has no option {name!r} "
                          f"(its options: {', '.join(near)})")
    old = getattr(obj, name)
    if len(names) > 1 and not dataclasses.is_dataclass(old):
        raise ConfigError(f"--set {text}: {name} is no group of options (it is "
                          f"{type(old).__name__}, {old!r}); write {name}=VALUE")
    if len(names) == 1 and dataclasses.is_dataclass(old):
        raise ConfigError(f"--set {text}: {name} is a group of options; name one of them "
                          f"({name}.OPTION=VALUE)")
    new = (_replace(text, old, names[1:], value) if len(names) > 1
           else _coerce(text, name, old, value))
    try:
        return dataclasses.replace(obj, **{name: new})
    except ConfigError as exc:
        raise ConfigError(f"--set {text}: {exc.message}") from None
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"--set {text}: {exc}") from None


def apply_overrides(options: Any, overrides: list[str] | tuple[str, ...] | None) -> Any:
    """``options`` with each ``"a.b=v"`` of ``overrides`` applied in turn (see the module)."""
    for text in overrides or ():
        names, value = parse_override(text)
        options = _replace(text, options, names, value)
    return options
