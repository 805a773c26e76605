"""The key names a profile may use, one canonical spelling each plus aliases.

A key combination is written ``"ctrl+shift+tab"``: modifiers first, ``+`` between names, case
does not matter. Single printable characters (``"a"``, ``"5"``, ``"/"``) are keys too. Each
injection backend maps the canonical names to its own codes.
"""

from __future__ import annotations

import string

MODIFIERS: tuple[str, ...] = ("ctrl", "shift", "alt", "super")

NAMED_KEYS: tuple[str, ...] = MODIFIERS + (
    "enter", "tab", "space", "escape", "backspace", "delete", "insert", "home", "end",
    "page_up", "page_down", "left", "right", "up", "down", "caps_lock", "menu", "print_screen",
    "pause", "media_play_pause", "media_next", "media_previous", "volume_up", "volume_down",
    "volume_mute",
) + tuple(f"f{i}" for i in range(1, 21))

ALIASES: dict[str, str] = {
    "control": "ctrl", "ctl": "ctrl", "cmd": "super", "win": "super", "meta": "super",
    "option": "alt", "return": "enter", "esc": "escape", "del": "delete", "ins": "insert",
    "pgup": "page_up", "pageup": "page_up", "prior": "page_up", "pgdn": "page_down",
    "pagedown": "page_down", "next": "page_down", "play_pause": "media_play_pause",
    "play": "media_play_pause", "next_track": "media_next", "previous_track": "media_previous",
    "prev_track": "media_previous", "mute": "volume_mute", "arrow_left": "left",
    "minus": "-", "equal": "=", "equals": "=", "comma": ",", "period": ".", "dot": ".",
    "slash": "/", "backslash": "\\", "semicolon": ";", "apostrophe": "'", "grave": "`",
    "arrow_right": "right", "arrow_up": "up", "arrow_down": "down", "plus": "+",
}

PRINTABLE = frozenset(string.ascii_lowercase + string.digits + string.punctuation)


def canonical_key(name: str) -> str | None:
    """The canonical spelling of one key name, or ``None`` when it is not a key."""
    if len(name) == 1 and name.lower() in PRINTABLE:
        return name.lower()
    n = name.strip().lower().replace("-", "_")
    n = ALIASES.get(n, n)
    if n in NAMED_KEYS or (len(n) == 1 and n in PRINTABLE):
        return n
    return None


def parse_combo(text: str) -> tuple[str, ...]:
    """``"ctrl+shift+t"`` -> ``("ctrl", "shift", "t")``; raises ValueError naming the bad key."""
    if not isinstance(text, str) or not text.strip():
        raise ValueError("a key combination must be a non-empty string such as 'ctrl+t'")
    parts = [p.strip() for p in text.replace("++", "+plus").split("+")]
    out = []
    for p in parts:
        if not p:
            raise ValueError(f"empty key name in {text!r}")
        k = canonical_key(p)
        if k is None:
            raise ValueError(f"unknown key name {p!r} (known: letters, digits, punctuation, "
                             f"{', '.join(NAMED_KEYS[:20])}, ...)")
        out.append(k)
    if all(k in MODIFIERS for k in out) and len(out) > 1:
        raise ValueError(f"{text!r} has only modifiers; add the key they modify")
    return tuple(out)
