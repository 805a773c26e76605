"""``bodydesk gestures list|check|run|bench``: gestures, profiles and desktop actions.

- ``list``: the gestures, action kinds, key names and shipped profiles;
- ``check PROFILE...``: validate profiles (file:line: field: problem) and show their bindings;
- ``run SOURCE --profile P``: track SOURCE (any source spec, or a tracker-output ``.jsonl``),
  recognise gestures and perform the profile's actions through an input backend (``--backend
  log`` for a dry run). JSON lines on stdout: ``profile``, ``engagement``, ``gesture``, ``action``
  (and ``input`` with the log backend);
- ``bench``: the same as ``bodydesk bench gestures``.
"""

from __future__ import annotations

import sys

from ..errors import ConfigError
from ._common import (add_frames, add_kind, add_realtime, add_source_or_tracks, check_positive,
                      server_token, tracked_results_of)

HELP = "gesture profiles and desktop actions: list, check a profile, run, bench"
DESCRIPTION = __doc__.split("\n\n", 1)[1] if __doc__ else HELP


def add_arguments(p) -> None:
    sub = p.add_subparsers(dest="gestures_command", metavar="ACTION", required=True)
    sub.add_parser("list", help="list gestures, actions, key names and the shipped profiles")
    c = sub.add_parser("check", help="validate profiles and show their bindings")
    c.add_argument("profiles", nargs="+", metavar="PROFILE", help=".toml file or folder")
    r = sub.add_parser("run", help="track a source, recognise gestures and perform actions")
    add_source_or_tracks(r)
    r.add_argument("--profile", action="append", metavar="P",
                   help="profile .toml or folder (repeatable; default: the shipped profiles)")
    r.add_argument("--backend", choices=("pynput", "uinput", "log"),
                   help="how keys and clicks are sent (default: automatic; env "
                        "BODYDESK_INPUT_BACKEND)")
    add_kind(r)
    add_realtime(r, "pace recordings and track files at their frame rate")
    add_frames(r)
    r.add_argument("--engage", choices=("focus_wave", "pose", "raise_hand", "wave", "always"),
                   help="override the profile's engage mode")
    r.add_argument("--serve", action="store_true",
                   help="also stream the events on the local WebSocket (see bodydesk serve)")
    r.add_argument("--port", type=int, default=None, help="event stream port (default 8765)")
    r.add_argument("--max-clients", type=int, default=None, metavar="N",
                   help="event stream: simultaneous connections allowed (default 8)")
    r.add_argument("--pose", action="store_true", help="stream the body pose too")
    r.add_argument("--no-foreground", action="store_true",
                   help="do not follow the foreground window (always the default profile)")
    b = sub.add_parser("bench", help="precision, recall, latency, false events, pointer jitter")
    from ..gestures.bench import add_bench_arguments

    add_bench_arguments(b)


def run(args) -> int:
    cmd = args.gestures_command
    if cmd == "list":
        return _list()
    if cmd == "check":
        return _check(args.profiles)
    if cmd == "bench":
        from ..gestures.bench import run_bench

        return run_bench(args)
    return _run(args)


def _list() -> int:
    from ..gestures.keys import ALIASES, NAMED_KEYS
    from ..gestures.options import GESTURE_NAMES, TWO_HAND_GESTURES
    from ..gestures.profiles import ACTION_KINDS, load_profile
    from ..resources import resources_dir

    print("gestures:")
    for g in GESTURE_NAMES:
        print(f"  {g:12s} hand: {'both' if g in TWO_HAND_GESTURES else 'left, right'}")
    print("actions: " + ", ".join(ACTION_KINDS))
    print("keys: letters, digits, punctuation, " + ", ".join(NAMED_KEYS))
    print("key aliases: " + ", ".join(f"{a}={c}" for a, c in sorted(ALIASES.items())))
    print("shipped profiles:")
    for f in sorted((resources_dir() / "profiles").glob("*.toml")):
        p = load_profile(f)
        scope = ("for " + ", ".join(p.wm_class or p.title)) if p.per_application else "default"
        print(f"  {f}  {p.name} ({scope}): {p.description}")
    return 0


def _check(specs) -> int:
    from ..gestures.profiles import load_profile, profile_paths

    bad = 0
    for path in profile_paths(specs):
        try:
            p = load_profile(path)
        except ConfigError as exc:
            print(f"bodydesk: {exc.message}", file=sys.stderr)
            bad += 1
            continue
        scope = ("per-application: " + ", ".join(p.wm_class + p.title)) if p.per_application \
            else "default"
        print(f"{path}: OK, {p.name!r} ({scope}), {len(p.bindings)} bindings"
              + (", shell commands allowed" if p.allow_shell else ""))
        for b in p.bindings:
            print(f"  line {b.line:3d}  {b.gesture:12s} {b.hand:5s} -> {b.action.describe()}")
    return 2 if bad else 0


def _run(args) -> int:
    from ..gestures.actions import ActionDispatcher
    from ..gestures.foreground import default_provider
    from ..gestures.inject import choose_backend_name, open_backend
    from ..gestures.options import GestureOptions
    from ..gestures.profiles import ProfileManager
    from ..gestures.runner import GestureSession
    from ..resources import resources_dir

    check_positive(args.frames, "--frames")
    specs = args.profile or [str(resources_dir() / "profiles")]
    provider, why_fg = (None, "foreground window not followed (--no-foreground)") \
        if args.no_foreground else default_provider()

    def warn(msg: str) -> None:
        print(f"bodydesk: {msg}", file=sys.stderr)

    profiles = ProfileManager(specs, provider, on_error=warn)
    name, why = choose_backend_name(args.backend)
    backend = open_backend(name)
    print(f"bodydesk: input backend {name} ({why}); {why_fg}", file=sys.stderr)
    server = None
    if args.serve:
        from ..gestures.server import DEFAULT_MAX_CLIENTS, DEFAULT_PORT, EventServer, token_path

        server = EventServer(server_token(),
                             port=DEFAULT_PORT if args.port is None else args.port,
                             max_clients=(DEFAULT_MAX_CLIENTS if args.max_clients is None
                                          else args.max_clients)).start()
        print(f"bodydesk: event stream on {server.url} (token in {token_path()} or "
              "$BODYDESK_SERVER_TOKEN)", file=sys.stderr)
    try:
        session = GestureSession(profiles, ActionDispatcher(backend, profiles),
                                 GestureOptions(), out=sys.stdout,
                                 publish=server.broadcast if server else None,
                                 publish_pose=bool(args.pose),
                                 overrides={"engage_mode": args.engage} if args.engage else {})
        n = 0
        for res in tracked_results_of(args):
            session.step(res)
            n += 1
    finally:
        backend.close()
        if provider is not None:
            provider.close()
        if server is not None:
            server.stop()
    print(f"bodydesk: {n} frames, {session.events} gestures", file=sys.stderr)
    return 0
