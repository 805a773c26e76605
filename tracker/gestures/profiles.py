"""Mapping profiles: TOML files that bind gestures to desktop actions (schema 1).

The schema is documented in ``docs/profile-schema.md``. :func:`load_profile` parses and validates
one file; every problem raises :class:`~tracker.errors.ConfigError` naming the file, the line and
the field. :class:`ProfileManager` holds a default profile plus per-application profiles, picks
one by the foreground window (a :class:`~tracker.gestures.foreground.ForegroundProvider`), and
reloads a file when it changes on disk (polling its modification time); a file that became
invalid is reported and the previous version stays in force.
"""

from __future__ import annotations

import math
import os
import re
import time
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

from ..errors import ConfigError
from .foreground import ForegroundProvider, ForegroundWindow
from .keys import parse_combo
from .options import GESTURE_NAMES, TWO_HAND_GESTURES, GestureOptions, OneEuroParams

SCHEMA_VERSION = 1
ACTION_KINDS: tuple[str, ...] = ("key", "text", "move", "click", "scroll", "pointer", "lock",
                                 "shell")
_TOP_KEYS = {"schema", "name", "description", "allow_shell", "default", "match", "options",
             "pointer", "bindings"}
_MATCH_KEYS = {"wm_class", "title"}
_POINTER_KEYS = {"hand", "min_cutoff", "beta", "d_cutoff", "dwell_s", "move_cursor"}
_ACTION_FIELDS: dict[str, set[str]] = {
    "key": {"keys"}, "text": {"text"}, "move": {"x", "y", "dx", "dy"},
    "click": {"button", "count"}, "scroll": {"dx", "dy"}, "pointer": {"mode"},
    "lock": {"mode"}, "shell": {"argv"},
}
_BINDING_KEYS = {"gesture", "hand", "action"}
_OPTION_FIELDS = {f.name for f in fields(GestureOptions)} - {"smoothing", "pointer_filter"}


@dataclass(frozen=True)
class Action:
    """One desktop action. ``kind`` is one of :data:`ACTION_KINDS`."""

    kind: str
    keys: tuple[str, ...] = ()
    text: str = ""
    x: float | None = None
    y: float | None = None
    dx: float = 0.0
    dy: float = 0.0
    button: str = "left"
    count: int = 1
    mode: str = "toggle"
    argv: tuple[str, ...] = ()

    def describe(self) -> str:
        if self.kind == "key":
            return "key " + "+".join(self.keys)
        if self.kind == "text":
            return f"type {self.text!r}"
        if self.kind == "move":
            return (f"move to ({self.x:g}, {self.y:g})" if self.x is not None
                    else f"move by ({self.dx:g}, {self.dy:g}) px")
        if self.kind == "click":
            return f"{'double-' if self.count == 2 else ''}click {self.button}"
        if self.kind == "scroll":
            return f"scroll ({self.dx:g}, {self.dy:g})"
        if self.kind in ("pointer", "lock"):
            return f"{self.kind} {self.mode}"
        return "run " + " ".join(self.argv)


@dataclass(frozen=True)
class Binding:
    gesture: str
    hand: str  # "any", "left", "right" or "both"
    action: Action
    line: int = 0


@dataclass(frozen=True)
class Profile:
    path: Path
    name: str
    bindings: tuple[Binding, ...] = ()
    description: str = ""
    allow_shell: bool = False
    default: bool = False
    wm_class: tuple[str, ...] = ()
    title: tuple[str, ...] = ()
    options: Mapping[str, Any] = field(default_factory=dict)
    pointer: Mapping[str, Any] = field(default_factory=dict)
    stamp: tuple[int, int] = (0, 0)  # (mtime_ns, size) when loaded

    @property
    def per_application(self) -> bool:
        return bool(self.wm_class or self.title)

    def lookup(self, gesture: str, hand: str) -> Binding | None:
        """The binding for ``gesture`` by ``hand``: a hand-specific one first, then "any"."""
        fallback = None
        for b in self.bindings:
            if b.gesture != gesture:
                continue
            if b.hand == hand:
                return b
            if b.hand == "any" and fallback is None:
                fallback = b
        return fallback

    def matches(self, window: ForegroundWindow | None) -> str | None:
        """Why this profile matches ``window`` (a short phrase), or ``None``."""
        if window is None:
            return None
        classes = [c.lower() for c in window.wm_class]
        for w in self.wm_class:
            if w.lower() in classes:
                return f"the foreground window's WM_CLASS is {w!r}"
        for t in self.title:
            if t.lower() in window.title.lower():
                return f"the foreground window's title contains {t!r}"
        return None

    def gesture_options(self, base: GestureOptions | None = None) -> GestureOptions:
        base = base or GestureOptions()
        kw: dict[str, Any] = dict(self.options)
        if "disabled" in kw:
            kw["disabled"] = frozenset(kw["disabled"])
        pf = {k: self.pointer[k] for k in ("min_cutoff", "beta", "d_cutoff") if k in self.pointer}
        if pf:
            kw["pointer_filter"] = replace(base.pointer_filter, **pf)
        if "hand" in self.pointer:
            kw["pointer_hand"] = self.pointer["hand"]
        if "dwell_s" in self.pointer:
            kw["dwell_s"] = self.pointer["dwell_s"]
        return replace(base, **kw)


# ----------------------------------------------------------------------------- line finding
_HEADER = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")


def _line_of(text: str, table: str | None, key: str | None, index: int = 0) -> int:
    """1-based line of ``key`` in ``[table]`` (or the ``index``-th ``[[table]]``); 0 if unknown."""
    lines = text.splitlines()
    start, end = 0, len(lines)
    if table is not None:
        seen = -1
        start = -1
        for i, ln in enumerate(lines):
            m = _HEADER.match(ln)
            if m and m.group(1).strip().replace('"', "") == table:
                seen += 1
                if seen == index:
                    start = i
                    break
        if start < 0:
            return 0
        for j in range(start + 1, len(lines)):
            if _HEADER.match(lines[j]):
                end = j
                break
    else:
        for j, ln in enumerate(lines):
            if _HEADER.match(ln):
                end = j
                break
    if key is not None:
        pat = re.compile(r"^\s*\"?" + re.escape(key) + r"\"?\s*=")
        for j in range(start, end):
            if pat.match(lines[j]):
                return j + 1
    return start + 1 if table is not None else 0


class _Checker:
    def __init__(self, path: Path, text: str) -> None:
        self.path, self.text = path, text

    def fail(self, table: str | None, key: str | None, msg: str, index: int = 0) -> None:
        line = _line_of(self.text, table, key, index)
        where = f"{self.path}:{line}" if line else str(self.path)
        fld = ".".join(x for x in (table, key) if x)
        fld = f"{table}[{index}].{key}" if table == "bindings" and key else fld
        raise ConfigError(f"{where}: field '{fld or '(file)'}': {msg}")


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


# ----------------------------------------------------------------------------- parsing
def load_profile(path: str | os.PathLike) -> Profile:
    """Read and validate one profile; raise ConfigError naming the file, line and field."""
    path = Path(path)
    try:
        st = path.stat()
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the profile ({exc.strerror or exc}); "
                          "check the path") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: the profile is not UTF-8 text") from None
    return parse_profile(text, path, (st.st_mtime_ns, st.st_size))


def parse_profile(text: str, path: Path, stamp: tuple[int, int] = (0, 0)) -> Profile:
    c = _Checker(path, text)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        where = f"{path}:{m.group(1)}" if m else str(path)
        raise ConfigError(f"{where}: not valid TOML ({exc})") from None
    for k in doc:
        if k not in _TOP_KEYS:
            c.fail(None, k, f"unknown field (known: {', '.join(sorted(_TOP_KEYS))})")
    if "schema" not in doc:
        c.fail(None, None, f"missing field 'schema' (write 'schema = {SCHEMA_VERSION}' at the top)")
    if doc["schema"] != SCHEMA_VERSION or isinstance(doc["schema"], bool):
        c.fail(None, "schema", f"unsupported schema {doc['schema']!r}; this bodydesk reads "
                               f"schema {SCHEMA_VERSION}")
    if "name" not in doc:
        c.fail(None, None, "missing field 'name'")
    if not isinstance(doc["name"], str) or not doc["name"].strip():
        c.fail(None, "name", "must be a non-empty string")
    for k in ("allow_shell", "default"):
        if k in doc and not isinstance(doc[k], bool):
            c.fail(None, k, "must be true or false")
    if "description" in doc and not isinstance(doc["description"], str):
        c.fail(None, "description", "must be a string")
    allow_shell = bool(doc.get("allow_shell", False))

    wm_class: tuple[str, ...] = ()
    title: tuple[str, ...] = ()
    if "match" in doc:
        mt = doc["match"]
        if not isinstance(mt, dict):
            c.fail(None, "match", "must be a table: [match]")
        for k, v in mt.items():
            if k not in _MATCH_KEYS:
                c.fail("match", k, f"unknown field (known: {', '.join(sorted(_MATCH_KEYS))})")
            if isinstance(v, str):
                v = [v]
            if not isinstance(v, list) or not v or not all(isinstance(x, str) and x for x in v):
                c.fail("match", k, "must be a string or a list of non-empty strings")
            if k == "wm_class":
                wm_class = tuple(v)
            else:
                title = tuple(v)

    options: dict[str, Any] = {}
    if "options" in doc:
        op = doc["options"]
        if not isinstance(op, dict):
            c.fail(None, "options", "must be a table: [options]")
        for k, v in op.items():
            if k not in _OPTION_FIELDS:
                c.fail("options", k, "unknown gesture option (see docs/profile-schema.md)")
            if k == "disabled":
                if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
                    c.fail("options", k, "must be a list of gesture names")
                for g in v:
                    if g not in GESTURE_NAMES:
                        c.fail("options", k, f"unknown gesture {g!r} (known: "
                                             f"{', '.join(GESTURE_NAMES)})")
                v = frozenset(v)
            elif k == "sensitivity":
                if not isinstance(v, dict):
                    c.fail("options", k, "must be a table of gesture = number")
                for g, s in v.items():
                    if g not in GESTURE_NAMES:
                        c.fail("options.sensitivity", g, f"unknown gesture {g!r}")
                    if not _is_num(s) or not 0.1 <= s <= 10:
                        c.fail("options.sensitivity", g, "must be a number from 0.1 to 10")
            elif k in ("engage_mode", "pointer_hand"):
                if not isinstance(v, str):
                    c.fail("options", k, "must be a string")
            elif k == "pointer_suppresses_gestures":
                if not isinstance(v, bool):
                    c.fail("options", k, "must be true or false")
            elif not _is_num(v):
                c.fail("options", k, "must be a number")
            options[k] = v
        try:
            GestureOptions(**options)
        except ConfigError as exc:
            bad = next((k for k in options if k in exc.message), None)
            c.fail("options", bad, exc.message.replace("gesture options: ", ""))
        except TypeError as exc:  # pragma: no cover - guarded by _OPTION_FIELDS
            c.fail("options", None, str(exc))

    pointer: dict[str, Any] = {}
    if "pointer" in doc:
        pt = doc["pointer"]
        if not isinstance(pt, dict):
            c.fail(None, "pointer", "must be a table: [pointer]")
        for k, v in pt.items():
            if k not in _POINTER_KEYS:
                c.fail("pointer", k, f"unknown field (known: {', '.join(sorted(_POINTER_KEYS))})")
            if k == "hand" and v not in ("left", "right"):
                c.fail("pointer", k, "must be 'left' or 'right'")
            if k == "move_cursor" and not isinstance(v, bool):
                c.fail("pointer", k, "must be true or false")
            if k in ("min_cutoff", "beta", "d_cutoff", "dwell_s") and (
                    not _is_num(v) or v < 0 or (k != "beta" and v <= 0)):
                c.fail("pointer", k, "must be a positive number")
            pointer[k] = v
        try:
            OneEuroParams(**{k: pointer[k] for k in ("min_cutoff", "beta", "d_cutoff")
                             if k in pointer})
        except ConfigError as exc:  # pragma: no cover - guarded above
            c.fail("pointer", None, exc.message)

    bindings: list[Binding] = []
    raw = doc.get("bindings", [])
    if not isinstance(raw, list) or not all(isinstance(b, dict) for b in raw):
        c.fail(None, "bindings", "must be an array of tables: [[bindings]]")
    for i, b in enumerate(raw):
        bindings.append(_binding(c, i, b, allow_shell))
    seen: dict[tuple[str, str], int] = {}
    for i, b in enumerate(bindings):
        key = (b.gesture, b.hand)
        if key in seen:
            c.fail("bindings", "gesture", f"{b.gesture!r} (hand {b.hand}) is already bound by "
                                          f"binding {seen[key]}", i)
        seen[key] = i
    return Profile(path=path, name=doc["name"].strip(), bindings=tuple(bindings),
                   description=doc.get("description", ""), allow_shell=allow_shell,
                   default=bool(doc.get("default", False)), wm_class=wm_class, title=title,
                   options=options, pointer=pointer, stamp=stamp)


def _binding(c: _Checker, i: int, b: dict, allow_shell: bool) -> Binding:
    T = "bindings"
    line = _line_of(c.text, T, None, i)
    for req in ("gesture", "action"):
        if req not in b:
            c.fail(T, None, f"binding {i} has no '{req}' field", i)
    g = b["gesture"]
    if g not in GESTURE_NAMES:
        c.fail(T, "gesture", f"unknown gesture {g!r} (known: {', '.join(GESTURE_NAMES)})", i)
    hand = b.get("hand", "any")
    hands = ("both", "any") if g in TWO_HAND_GESTURES else ("any", "left", "right")
    if hand not in hands:
        c.fail(T, "hand", f"must be one of {', '.join(hands)} for {g}", i)
    kind = b["action"]
    if kind not in ACTION_KINDS:
        c.fail(T, "action", f"unknown action {kind!r} (known: {', '.join(ACTION_KINDS)})", i)
    allowed = _ACTION_FIELDS[kind] | _BINDING_KEYS
    for k in b:
        if k not in allowed and not (k == "key" and kind == "key"):
            c.fail(T, k, f"not a field of a {kind!r} action (its fields: "
                         f"{', '.join(sorted(_ACTION_FIELDS[kind]))})", i)
    a: dict[str, Any] = {"kind": kind}
    if kind == "key":
        combo = b.get("keys", b.get("key"))
        if combo is None:
            c.fail(T, None, "a 'key' action needs keys = \"ctrl+t\"", i)
        try:
            a["keys"] = parse_combo(combo)
        except ValueError as exc:
            c.fail(T, "keys" if "keys" in b else "key", str(exc), i)
    elif kind == "text":
        if not isinstance(b.get("text"), str) or not b["text"]:
            c.fail(T, "text" if "text" in b else None, "a 'text' action needs text = \"...\"", i)
        a["text"] = b["text"]
    elif kind == "move":
        absolute = "x" in b or "y" in b
        if absolute and ("dx" in b or "dy" in b):
            c.fail(T, "dx", "use either x, y (screen fractions) or dx, dy (pixels)", i)
        names = ("x", "y") if absolute else ("dx", "dy")
        for n in names:
            if n not in b:
                c.fail(T, None, f"a 'move' action needs {names[0]} and {names[1]}", i)
            if not _is_num(b[n]) or (absolute and not 0.0 <= b[n] <= 1.0):
                c.fail(T, n, "must be a number" + (" from 0 to 1" if absolute else ""), i)
            a[n] = float(b[n])
    elif kind == "click":
        if b.get("button", "left") not in ("left", "right", "middle"):
            c.fail(T, "button", "must be left, right or middle", i)
        cnt = b.get("count", 1)
        if not isinstance(cnt, int) or isinstance(cnt, bool) or not 1 <= cnt <= 3:
            c.fail(T, "count", "must be 1, 2 or 3", i)
        a.update(button=b.get("button", "left"), count=cnt)
    elif kind == "scroll":
        for n in ("dx", "dy"):
            if n in b and (not isinstance(b[n], int) or isinstance(b[n], bool)):
                c.fail(T, n, "must be a whole number of scroll steps", i)
        if not b.get("dx") and not b.get("dy"):
            c.fail(T, None, "a 'scroll' action needs dx or dy (steps, non-zero)", i)
        a.update(dx=float(b.get("dx", 0)), dy=float(b.get("dy", 0)))
    elif kind in ("pointer", "lock"):
        if "mode" not in b:
            c.fail(T, None, f"a '{kind}' action needs mode = \"on\", \"off\" or \"toggle\"", i)
        if b["mode"] not in ("on", "off", "toggle"):
            c.fail(T, "mode", "must be on, off or toggle", i)
        a["mode"] = b["mode"]
    elif kind == "shell":
        if not allow_shell:
            c.fail(T, "action", "shell commands are off in this profile; add "
                                "'allow_shell = true' at the top to allow them", i)
        argv = b.get("argv")
        if not isinstance(argv, list) or not argv or not all(isinstance(x, str) and x
                                                             for x in argv):
            c.fail(T, "argv" if "argv" in b else None, "a 'shell' action needs argv = "
                   "[\"program\", \"arg\", ...] (a list, never one shell string)", i)
        a["argv"] = tuple(argv)
    return Binding(gesture=g, hand=hand, action=Action(**a), line=line)


def make_binding(gesture: str, action: str, fields: Mapping[str, Any], hand: str = "any",
                 allow_shell: bool = False, source: str = "mapping editor") -> Binding:
    """One validated binding from loose fields (the GUI's editor); ConfigError naming the field."""
    b = {"gesture": gesture, "hand": hand, "action": action, **dict(fields)}
    return _binding(_Checker(Path(source), ""), 0, b, allow_shell)


def with_binding(profile: Profile, binding: Binding) -> Profile:
    """``profile`` with ``binding`` replacing any binding of the same gesture and hand."""
    keep = tuple(b for b in profile.bindings
                 if not (b.gesture == binding.gesture and b.hand == binding.hand))
    return replace(profile, bindings=keep + (binding,))


def action_fields(a: Action) -> dict[str, Any]:
    """The TOML fields of an action (inverse of the parser)."""
    if a.kind == "key":
        return {"keys": "+".join(a.keys)}
    if a.kind == "text":
        return {"text": a.text}
    if a.kind == "move":
        return {"x": a.x, "y": a.y} if a.x is not None else {"dx": a.dx, "dy": a.dy}
    if a.kind == "click":
        return {"button": a.button, "count": a.count}
    if a.kind == "scroll":
        return {k: int(v) for k, v in (("dx", a.dx), ("dy", a.dy)) if v}
    if a.kind in ("pointer", "lock"):
        return {"mode": a.mode}
    return {"argv": list(a.argv)}


def profile_to_toml(profile: Profile) -> str:
    """Schema-1 TOML text of a profile (what the GUI saves); loads back to the same profile."""
    import tomli_w

    doc: dict[str, Any] = {"schema": SCHEMA_VERSION, "name": profile.name}
    if profile.description:
        doc["description"] = profile.description
    if profile.allow_shell:
        doc["allow_shell"] = True
    if profile.default:
        doc["default"] = True
    if profile.per_application:
        doc["match"] = {k: list(v) for k, v in (("wm_class", profile.wm_class),
                                                 ("title", profile.title)) if v}
    if profile.options:
        opts = dict(profile.options)
        if "disabled" in opts:
            opts["disabled"] = sorted(opts["disabled"])
        if "sensitivity" in opts:
            opts["sensitivity"] = dict(opts["sensitivity"])
        doc["options"] = opts
    if profile.pointer:
        doc["pointer"] = dict(profile.pointer)
    doc["bindings"] = [{"gesture": b.gesture, **({"hand": b.hand} if b.hand != "any" else {}),
                        "action": b.action.kind, **action_fields(b.action)}
                       for b in profile.bindings]
    return tomli_w.dumps(doc)


# ----------------------------------------------------------------------------- switching
def profile_paths(specs: Iterable[str | os.PathLike]) -> list[Path]:
    """Expand each spec: a file, or a folder (its ``*.toml`` files, sorted)."""
    out: list[Path] = []
    for s in specs:
        p = Path(s)
        if p.is_dir():
            out += sorted(p.glob("*.toml"))
        elif p.exists():
            out.append(p)
        else:
            raise ConfigError(f"{p}: profile not found (give a .toml file or a folder of them)")
    if not out:
        raise ConfigError(f"no profiles found in {', '.join(map(str, specs))}")
    return out


class ProfileManager:
    """The default profile plus per-application ones, switched by the foreground window.

    The first profile marked ``default = true`` (else the first without ``[match]``, else the
    first given) is the default. :meth:`poll` (call it every frame; it does work at most every
    ``poll_s``) reloads changed files and follows the foreground window.
    """

    def __init__(self, paths: Iterable[str | os.PathLike], foreground: ForegroundProvider | None
                 = None, poll_s: float = 0.5, on_error: Callable[[str], None] | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.paths = profile_paths(paths)
        self.profiles: list[Profile] = [load_profile(p) for p in self.paths]
        self.foreground = foreground
        self.poll_s = poll_s
        self.on_error = on_error
        self.clock = clock
        self.errors: list[str] = []
        self._last_poll = -math.inf
        self.window: ForegroundWindow | None = None
        self.active, self.reason = self._choose()

    @property
    def default(self) -> Profile:
        for p in self.profiles:
            if p.default:
                return p
        for p in self.profiles:
            if not p.per_application:
                return p
        return self.profiles[0]

    def _choose(self) -> tuple[Profile, str]:
        for p in self.profiles:
            if p.per_application:
                why = p.matches(self.window)
                if why:
                    return p, f"{p.name}: {why}"
        d = self.default
        if len(self.profiles) == 1:
            return d, f"{d.name}: the only profile given"
        if self.window is None:
            return d, f"{d.name}: the default profile (the foreground window is unknown)"
        app = self.window.wm_class[-1] if self.window.wm_class else self.window.title
        return d, f"{d.name}: the default profile (no profile matches {app!r})"

    def reload_changed(self) -> list[Path]:
        """Reload files whose mtime or size changed; keep the old version on errors."""
        changed = []
        for i, (path, prof) in enumerate(zip(self.paths, self.profiles)):
            try:
                st = path.stat()
            except OSError:
                continue  # a file being replaced; try again next poll
            if (st.st_mtime_ns, st.st_size) == prof.stamp:
                continue
            try:
                new = load_profile(path)
            except ConfigError as exc:
                msg = f"{exc.message} (still using the previous version)"
                self.profiles[i] = replace(prof, stamp=(st.st_mtime_ns, st.st_size))
                self.errors.append(msg)
                if self.on_error:
                    self.on_error(msg)
                continue
            self.profiles[i] = new
            changed.append(path)
        return changed

    def poll(self, force: bool = False) -> bool:
        """Reload and follow the foreground window; True when the active profile changed."""
        now = self.clock()
        if not force and now - self._last_poll < self.poll_s:
            return False
        self._last_poll = now
        changed = self.reload_changed()
        if self.foreground is not None:
            self.window = self.foreground.current()
        before = self.active
        self.active, self.reason = self._choose()
        return self.active is not before and (self.active.path != before.path or bool(changed))
