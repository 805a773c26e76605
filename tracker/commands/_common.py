"""Arguments and checks that several subcommands share.

One home for each of them: the same option is spelled, explained and validated the same way in
``record``, ``track``, ``synth``, ``eval``, ``disparity``, ``calibrate``, ``gestures run`` and
``serve``, and a bad value or an output that cannot be written is one :class:`InputError` naming
the option or the file and what to do.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import Callable

from ..errors import BodydeskError, InputError

#: the camera kinds a synthetic scene can be rendered for
KINDS = ("rgbd", "stereo", "mono")
SOURCE_OR_TRACKS_HELP = ("source spec (recording folder, camera:0, synthetic:gestures, ...) or a "
                         "tracker-output .jsonl file")


def add_frames(p: argparse.ArgumentParser, help: str = "stop after N frames") -> None:
    p.add_argument("--frames", type=int, metavar="N", help=help)


def add_set(p: argparse.ArgumentParser) -> None:
    """``--set OPTION=VALUE`` (repeatable): tracker options by dotted path (tracker.overrides)."""
    p.add_argument("--set", dest="overrides", action="append", metavar="OPTION=VALUE",
                   default=[],
                   help="change one tracker option of every configuration run, by its dotted "
                        "path in TrackerOptions (repeatable; e.g. --set "
                        "hand_finder.tip_front_m=0 --set n_particles=80): a sweep or an "
                        "option's effect measured by this command")


def add_kind(p: argparse.ArgumentParser, default: str | None = None,
             help: str = "for synthetic:SCENARIO, which camera renders it (default rgbd)") -> None:
    p.add_argument("--kind", choices=KINDS, default=default, help=help)


def add_realtime(p: argparse.ArgumentParser,
                 help: str = "pace recordings and videos at their frame rate (default: as fast "
                             "as possible)") -> None:
    p.add_argument("--realtime", action="store_true", help=help)


def add_output_file(p: argparse.ArgumentParser, metavar: str, help: str) -> None:
    p.add_argument("--output", "-o", required=True, metavar=metavar, help=help)


def add_recording_out(p: argparse.ArgumentParser) -> None:
    """``OUT`` (a new or empty recording folder) and ``--overwrite``."""
    p.add_argument("out", metavar="OUT", help="the recording folder to write (new or empty)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace OUT if it is an existing recording")


def add_recording_in(p: argparse.ArgumentParser, help: str) -> None:
    """``RECORDING``: an existing recording folder."""
    p.add_argument("recording", metavar="RECORDING", help=help)


def add_json(p: argparse.ArgumentParser,
             help: str = "print one JSON object instead of a table") -> None:
    p.add_argument("--json", action="store_true", help=help)


def add_source_or_tracks(p: argparse.ArgumentParser) -> None:
    """``SOURCE``: any source spec or the output of ``bodydesk track``."""
    p.add_argument("source", metavar="SOURCE", help=SOURCE_OR_TRACKS_HELP)


def check_positive(value: float | int | None, option: str, what: str = "") -> None:
    """InputError unless ``value`` (when given) is a finite number above 0."""
    if value is not None and not (math.isfinite(value) and value > 0):
        raise InputError(f"{option} must be {what or 'positive'}, got {value}")


def check_output_file(path: str | os.PathLike, suffix: str | None = None,
                      example: str = "out.jsonl", create_folders: bool = False) -> Path:
    """The output file ``path``, refused (InputError) when it cannot be written: a folder, the
    wrong ``suffix``, a folder that does not exist (unless ``create_folders``: then the nearest
    existing one counts) or is a file, or a folder the user may not write in."""
    out = Path(path)
    if out.is_dir():
        raise InputError(f"{out}: is a folder; give a file name such as {example}")
    if suffix is not None and out.suffix != suffix:
        raise InputError(f"{out}: the output must be a {suffix} file")
    parent = out.parent
    while create_folders and not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.exists():
        raise InputError(f"{out}: the folder {parent} does not exist")
    if not parent.is_dir():
        raise InputError(f"{out}: {parent} is a file, not a folder; choose another output path")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"{out}: cannot write in the folder {parent} (it is read-only or not "
                         f"yours); choose a folder you may write in")
    return out


def cannot_write(path: str | os.PathLike, exc: OSError) -> InputError:
    """The InputError for an OSError while writing ``path`` (read-only, disk full, ...)."""
    # numpy's short write has no errno ("307200 requested and 2468 written"): a full disk
    why = exc.strerror or f"a short write, the disk may be full: {exc}"
    hint = {"No space left on device": "free some space",
            "File too large": "free some space or write to another disk",
            "Read-only file system": "choose a place you may write in",
            "Permission denied": "choose a place you may write in",
            "Operation not permitted": "choose a place you may write in"}.get(
                why, "" if exc.strerror else "free some space")
    tail = f"; {hint}" if hint else ""
    return InputError(f"{path}: cannot write ({why}){tail}")


def tracked_results_of(args: argparse.Namespace):
    """TrackResults of ``args.source`` (a source spec or a tracker-output ``.jsonl``) for
    ``gestures run`` and ``serve``; a track file is paced by its timestamps with --realtime."""
    from ..gestures.runner import pace, tracked_results

    results = tracked_results(args.source, args.kind, args.realtime, args.frames)
    return pace(results) if args.realtime and args.source.endswith(".jsonl") else results


def server_token() -> str:
    """The event server's token (``$BODYDESK_SERVER_TOKEN`` or the token file, made when
    missing); a settings folder where it cannot be made is one ConfigError saying what to do."""
    from ..errors import ConfigError
    from ..gestures.server import TOKEN_ENV, load_or_create_token, token_path

    try:
        return load_or_create_token()
    except OSError as exc:
        raise ConfigError(f"{token_path()}: cannot create the event server's token "
                          f"({exc.strerror or exc}); make {token_path().parent} a folder you may "
                          f"write in, or set ${TOKEN_ENV}") from None


def report_errors(command: Callable[[], int | None]) -> int:
    """Run ``command`` as the ``bodydesk`` program does: its exit code; a user error
    (:class:`BodydeskError`) is one ``bodydesk: ...`` line on stderr, without a traceback, and
    its exit code; Ctrl-C is "interrupted" and 130; a closed pipe (``| head``) is 1."""
    try:
        return int(command() or 0)
    except BodydeskError as exc:
        print(f"bodydesk: {exc.message}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("bodydesk: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 1
