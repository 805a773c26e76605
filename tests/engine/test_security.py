"""Security sweep (docs/security.md): no code execution from files a user might receive,
recordings that cannot make the reader touch files outside their folder (through the CLI),
shell actions only with a per-profile opt-in and never through a shell, and the event server
as `bodydesk serve` runs it: loopback only, token required, oversized and malformed messages
refused. Every wait is bounded; everything is on loopback."""

from __future__ import annotations

import ast
import json
import os
import re
import shutil
import socket
import subprocess
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from . import _cli
from ._cli import PY, ROOT, cli_env, start

# ---------------------------------------------------------------------------------------------
# 1. the code: no pickle/eval/exec/yaml.load/shell=True/os.system/allow_pickle
# ---------------------------------------------------------------------------------------------

#: modules whose import alone is a red flag for files from elsewhere
FORBIDDEN_IMPORTS = {"pickle", "cPickle", "dill", "shelve", "marshal", "yaml", "joblib"}
#: known, reviewed exceptions: (file, function) -> why (see docs/security.md, "known weak spots")
ALLOWED_IMPORTS: dict[tuple[str, str], str] = {}
#: calls that may run a program; each allowed use is listed with why
ALLOWED_SUBPROCESS = {
    ("tracker/gestures/actions.py", "_spawn"),  # a profile's shell action: an argv list, no shell
    ("app/scene.py", "open_in_open3d_viewer"),  # open3d's viewer: sys.executable, fixed code
    # the studio's developer bench (--against REV): git ls-tree / git show with an argv list, the
    # revision from its own command line, never from a file
    ("tracker/synth/bench.py", "load_revision"),
    # bench accuracy|speed --against REV: git with an argv list (the revision from the command
    # line), and this Python on a fixed boot snippet of the module with the exported tree
    ("tracker/commands/ab.py", "_git"),
    ("tracker/commands/ab.py", "run_child"),
}


def _py_files():
    for top in ("tracker", "app", "packaging"):
        for p in sorted((ROOT / top).rglob("*.py")):
            yield p


def _calls(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            yield node


def _name(f) -> str:
    if isinstance(f, ast.Name):
        return f.id
    if isinstance(f, ast.Attribute):
        return _name(f.value) + "." + f.attr
    return ""


def _enclosing_functions(tree):
    """node -> name of the function it is in."""
    out = {}
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for n in ast.walk(fn):
                out.setdefault(id(n), fn.name)
    return out


def test_no_code_execution_from_data_anywhere_in_the_code():
    problems = []
    for p in _py_files():
        rel = p.relative_to(ROOT).as_posix()
        tree = ast.parse(p.read_text(encoding="utf-8"), rel)
        where = _enclosing_functions(tree)
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                mods = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                    [node.module or ""]
                for m in mods:
                    if ALLOWED_IMPORTS.get((rel, where.get(id(node)))) == m:
                        continue
                    if m.split(".")[0] in FORBIDDEN_IMPORTS:
                        problems.append(f"{rel}:{node.lineno}: imports {m}")
        for c in _calls(tree):
            name = _name(c.func)
            kw = {k.arg: k.value for k in c.keywords}
            line = f"{rel}:{c.lineno}: {name}"
            if name in ("eval", "exec", "compile", "__import__", "os.system", "os.popen",
                        "os.execv", "os.execvp", "os.spawnv", "pty.spawn"):
                problems.append(line)
            if name.endswith("np.load") or name.endswith("numpy.load"):
                ap = kw.get("allow_pickle")
                if not (isinstance(ap, ast.Constant) and ap.value is False):
                    problems.append(line + " without allow_pickle=False")
            if "shell" in kw and not (isinstance(kw["shell"], ast.Constant)
                                      and kw["shell"].value is False):
                problems.append(line + " with shell= not False")
            if name.startswith("subprocess.") and (rel, where.get(id(c))) not in \
                    ALLOWED_SUBPROCESS:
                problems.append(line + f" in {where.get(id(c))} (not in the allowed list)")
    assert problems == []


def test_the_check_finds_what_it_looks_for(tmp_path):
    """The AST walk above sees the patterns (so an empty result means something)."""
    bad = ("import pickle\nimport subprocess\nx = eval('1')\n"
           "def f(): subprocess.run('ls', shell=True)\n")
    tree = ast.parse(bad)
    names = [_name(c.func) for c in _calls(tree)]
    assert "eval" in names and "subprocess.run" in names
    assert any(isinstance(n, ast.Import) and n.names[0].name == "pickle" for n in ast.walk(tree))


def test_the_one_spawn_uses_no_shell():
    src = (ROOT / "tracker/gestures/actions.py").read_text(encoding="utf-8")
    assert re.search(r"subprocess\.Popen\(list\(argv\), shell=False", src)


# ---------------------------------------------------------------------------------------------
# 2. recordings cannot make the reader touch files outside their folder (through the CLI)
# ---------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def rec(tmp_path_factory) -> Path:
    from tracker.synth import render_recording

    d = tmp_path_factory.mktemp("sec")
    render_recording("calm", d / "good", kind="rgbd", frames=3, seed=0, present=True)
    return d


def _bodydesk(cwd: Path, *args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return _cli.bodydesk(*args, cwd=cwd, timeout=timeout)


def _track_naming(rec: Path, folder: Path, out: str, needle: str) -> tuple[str, Path]:
    """Track ``folder``: no traceback, and the first stderr line naming ``needle``."""
    res = _bodydesk(rec, "track", str(folder), "-o", str(rec / out), "--quiet")
    assert "Traceback" not in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if needle in ln]
    assert lines, res.stderr
    return lines[0], rec / out


def _copy(rec: Path, name: str) -> Path:
    p = rec / name
    shutil.copytree(rec / "good", p, symlinks=True)
    return p


def test_a_frame_symlinked_outside_the_folder_is_refused(rec):
    outside = rec / "outside"
    outside.mkdir()
    # a valid frame outside: without the check, the reader would happily read it
    shutil.copy(rec / "good" / "color" / "000001.png", outside / "secret.png")
    p = _copy(rec, "escape_frame")
    (p / "color" / "000001.png").unlink()
    (p / "color" / "000001.png").symlink_to(outside / "secret.png")
    skipped, out = _track_naming(rec, p, "o1.jsonl", "000001.png")
    assert "outside" in skipped, skipped
    assert [d["frame"] for d in _cli.tracked_frames(out)] == [0, 2]


@pytest.mark.parametrize("what", ["color", "calib.yaml", "meta.json"])
def test_a_folder_or_file_symlinked_outside_is_refused(rec, what):
    p = _copy(rec, f"escape_{what.replace('.', '_')}")
    outside = rec / f"outside_{what.replace('.', '_')}"
    target = p / what
    shutil.move(str(target), str(outside))
    target.symlink_to(outside)
    res = _bodydesk(rec, "track", str(p), "-o", str(rec / "o2.jsonl"), "--quiet")
    assert res.returncode != 0 and "Traceback" not in res.stderr, res.stderr
    assert "outside" in res.stderr or what in res.stderr, res.stderr


def test_absolute_and_dotdot_paths_cannot_be_smuggled_in_through_meta(rec):
    p = _copy(rec, "meta_paths")
    m = json.loads((p / "meta.json").read_text())
    m.update({"color_dir": "/etc", "depth_dir": "../../..", "calibration": "/etc/passwd",
              "frames_dir": "../outside"})
    (p / "meta.json").write_text(json.dumps(m))
    res = _bodydesk(rec, "track", str(p), "-o", str(rec / "o3.jsonl"), "--quiet")
    assert res.returncode == 0, res.stderr  # unknown keys are ignored, never followed
    assert "/etc" not in res.stderr
    assert len((rec / "o3.jsonl").read_text().splitlines()) == 3


def test_a_fifo_posing_as_a_frame_does_not_hang_the_reader(rec):
    p = _copy(rec, "fifo")
    f = p / "color" / "000000.png"
    f.unlink()
    os.mkfifo(f)
    t0 = time.monotonic()
    res = _bodydesk(rec, "track", str(p), "-o", str(rec / "o4.jsonl"), "--quiet", timeout=60)
    assert time.monotonic() - t0 < 50 and "Traceback" not in res.stderr
    assert any("000000.png" in ln for ln in res.stderr.splitlines()), res.stderr


def test_a_decompression_bomb_header_is_refused_before_decoding(rec):
    """A PNG whose header claims 60000x60000 (would be 10 GB decoded) is refused from its
    header, in well under a second of work."""
    p = _copy(rec, "bomb")
    small = cv2.imencode(".png", np.zeros((8, 8, 3), np.uint8))[1].tobytes()
    import struct
    import zlib

    ihdr = struct.pack(">IIBBBBB", 60000, 60000, 8, 2, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    bomb = small[:8] + struct.pack(">I", 13) + chunk + struct.pack(">I", zlib.crc32(chunk)) \
        + small[33:]
    (p / "color" / "000000.png").write_bytes(bomb)
    line, _ = _track_naming(rec, p, "o5.jsonl", "000000.png")
    assert "60000x60000" in line, line


def test_overwriting_a_recording_removes_its_links_never_what_they_point_to(rec):
    """--overwrite deletes the old recording; a symlink in it (to a folder or a file outside) is
    removed as a link, and what it points to is neither deleted nor asked about."""
    p = _copy(rec, "overwrite_links")
    keep = rec / "keep_outside"
    keep.mkdir()
    (keep / "precious.txt").write_text("mine")
    (p / "outside_dir").symlink_to(keep)
    (p / "outside_file").symlink_to(keep / "precious.txt")
    res = _bodydesk(rec, "synth", "calm", str(p), "--frames", "1", "--overwrite")
    assert res.returncode == 0, res.stderr
    assert (keep / "precious.txt").read_text() == "mine"
    assert not (p / "outside_dir").exists() and not (p / "outside_dir").is_symlink()


# ---------------------------------------------------------------------------------------------
# 3. shell actions: an explicit per-profile opt-in, argv lists, never a shell
# ---------------------------------------------------------------------------------------------

SHELL_BINDING = '[[bindings]]\ngesture = "swipe_up"\naction = "shell"\nargv = {argv}\n'


def test_shell_actions_need_allow_shell_in_the_profile(tmp_path):
    from tracker.errors import ConfigError
    from tracker.gestures.profiles import load_profile, make_binding

    p = tmp_path / "p.toml"
    p.write_text('schema = 1\nname = "x"\n' + SHELL_BINDING.format(argv='["true"]'))
    with pytest.raises(ConfigError, match="allow_shell"):
        load_profile(p)
    # the opt-in is the profile's, not a binding's
    p.write_text('schema = 1\nname = "x"\n' + SHELL_BINDING.format(argv='["true"]')
                 + "allow_shell = true\n")
    with pytest.raises(ConfigError):
        load_profile(p)
    # one shell string is refused even with the opt-in: argv lists only
    p.write_text('schema = 1\nname = "x"\nallow_shell = true\n'
                 + SHELL_BINDING.format(argv='"rm -rf ~"'))
    with pytest.raises(ConfigError, match="argv"):
        load_profile(p)
    # the GUI's mapping editor follows the same rule
    with pytest.raises(ConfigError, match="allow_shell"):
        make_binding("swipe_up", "shell", {"argv": ["true"]})


def test_shell_action_runs_argv_without_a_shell_and_only_while_allowed(tmp_path):
    from tracker.gestures.actions import ActionDispatcher
    from tracker.gestures.inject import LogBackend
    from tracker.gestures.profiles import load_profile
    from tracker.types import GestureEvent

    out = tmp_path / "out.txt"
    argv = [PY, "-c", "import sys; open(sys.argv[1], 'w').write(sys.argv[2])", str(out),
            "$(touch pwned); `id` && echo ; | x"]
    p = tmp_path / "p.toml"
    p.write_text('schema = 1\nname = "x"\nallow_shell = true\n'
                 + SHELL_BINDING.format(argv=json.dumps(argv)))
    prof = load_profile(p)
    d = ActionDispatcher(LogBackend(), prof)
    done = d.handle([GestureEvent(1, 0.1, "swipe_up", "right")])
    assert done[0].error is None or done[0].error == "", done
    t0 = time.monotonic()
    while not out.exists() and time.monotonic() - t0 < 20:
        time.sleep(0.05)
    time.sleep(0.2)
    # the metacharacters arrived as one literal argument: no shell interpreted them
    assert out.read_text() == argv[-1]
    assert not (tmp_path / "pwned").exists() and not Path("pwned").exists()
    # the same action in a profile without the opt-in is refused at run time too
    spawned = []
    d2 = ActionDispatcher(LogBackend(), replace(prof, allow_shell=False), spawn=spawned.append)
    r = d2.handle([GestureEvent(2, 0.2, "swipe_up", "right")])
    assert spawned == [] and r[0].error and "not allowed" in r[0].error


def test_shipped_profiles_run_no_programs():
    from tracker.gestures.profiles import load_profile

    for p in sorted((ROOT / "resources" / "profiles").glob("*.toml")):
        prof = load_profile(p)
        assert not prof.allow_shell, p
        assert all(b.action.kind != "shell" for b in prof.bindings), p


# ---------------------------------------------------------------------------------------------
# 4. the event server, as `bodydesk serve` runs it
# ---------------------------------------------------------------------------------------------

TOKEN = "sec-test-token-0123456789"


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """`bodydesk serve` replaying a 60 s track file in real time; yields its port."""
    d = tmp_path_factory.mktemp("serve")
    track = d / "track.jsonl"
    with open(track, "w") as fh:
        for i in range(1800):
            fh.write(json.dumps({"type": "frame", "frame": i, "t": i / 30.0,
                                 "status": "no_person", "joints": {}}) + "\n")
    p = start("serve", str(track), "--port", "0", "--realtime", cwd=d,
              env=cli_env(d, BODYDESK_SERVER_TOKEN=TOKEN))
    port = None
    t0 = time.monotonic()
    while port is None and time.monotonic() - t0 < 30:
        line = p.stderr.readline()
        if not line:
            if p.poll() is not None:
                break
            continue
        m = re.search(r"ws://127\.0\.0\.1:(\d+)/", line)
        if m:
            port = int(m.group(1))
    try:
        assert port, f"bodydesk serve did not start (exit {p.poll()})"
        yield port
    finally:
        p.terminate()
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


def test_serve_listens_on_loopback_only(served):
    # /proc/net/tcp: the listening socket's local address is 127.0.0.1 (0100007F), not 0.0.0.0
    listen = [ln.split() for ln in Path("/proc/net/tcp").read_text().splitlines()[1:]]
    mine = [f for f in listen if f[3] == "0A" and int(f[1].split(":")[1], 16) == served]
    assert mine and all(f[1].split(":")[0] == "0100007F" for f in mine), mine
    assert not any(int(f[1].split(":")[1], 16) == served for f in
                   (ln.split() for ln in Path("/proc/net/tcp6").read_text().splitlines()[1:])
                   if f[3] == "0A")
    # and a connection to this machine's other address is refused
    others = [a for a in socket.gethostbyname_ex(socket.gethostname())[2]
              if not a.startswith("127.")]
    for addr in others:
        with socket.socket() as s:
            s.settimeout(2)
            with pytest.raises(OSError):
                s.connect((addr, served))


def _connect(port, **kw):
    from websockets.sync.client import connect

    return connect(f"ws://127.0.0.1:{port}/events", open_timeout=5, close_timeout=2, **kw)


def _closed_code(ws, timeout=6.0) -> int:
    from websockets.exceptions import ConnectionClosed

    end = time.monotonic() + timeout
    try:
        while time.monotonic() < end:
            ws.recv(timeout=max(end - time.monotonic(), 0.1))
    except ConnectionClosed as exc:
        return exc.rcvd.code if exc.rcvd else -1
    except TimeoutError:
        return 0
    return 0


def test_serve_needs_its_token(served):
    from websockets.exceptions import InvalidStatus

    # no token at all: closed after the auth timeout, no event ever sent
    with _connect(served) as ws:
        t0 = time.monotonic()
        assert _closed_code(ws) == 4001 and time.monotonic() - t0 < 6
    # wrong token in the header: HTTP 401 before the WebSocket opens
    with pytest.raises(InvalidStatus) as ei:
        _connect(served, additional_headers={"Authorization": "Bearer wrong-token-0000000000"})
    assert ei.value.response.status_code == 401
    # wrong token in the hello message, and a token prefix
    for tok in ("wrong-token-0000000000", TOKEN[:-1], "", None, 12345):
        with _connect(served) as ws:
            ws.send(json.dumps({"type": "hello", "token": tok}))
            assert _closed_code(ws) == 4001, tok
    # the right one: welcome
    with _connect(served, additional_headers={"Authorization": f"Bearer {TOKEN}"}) as ws:
        assert json.loads(ws.recv(timeout=5))["type"] == "welcome"
    with _connect(served) as ws:
        ws.send(json.dumps({"type": "hello", "token": TOKEN}))
        assert json.loads(ws.recv(timeout=5))["type"] == "welcome"


@pytest.mark.parametrize("payload, code", [
    ("x" * 10_000, 1009),  # over max_message (4096 bytes): too big
    (b"\xff\xfe\x00garbage", 4002),  # binary, not UTF-8
    ("{not json", 4002),
    ("[1, 2, 3]", 4002),  # JSON, but not an object
    ('{"type": "exec", "cmd": "id"}', 4002),  # unknown message type
    ('{"type": "subscribe", "pose": "yes"}', 4002),  # wrong field type
])
def test_serve_rejects_oversized_and_malformed_messages(served, payload, code):
    with _connect(served, additional_headers={"Authorization": f"Bearer {TOKEN}"}) as ws:
        assert json.loads(ws.recv(timeout=5))["type"] == "welcome"
        ws.send(payload)
        assert _closed_code(ws) == code
    # the server is still there for the next, well-behaved client
    with _connect(served, additional_headers={"Authorization": f"Bearer {TOKEN}"}) as ws:
        assert json.loads(ws.recv(timeout=5))["type"] == "welcome"
        ws.send('{"type": "ping"}')
        for _ in range(20):  # gesture/engagement messages may come first
            if json.loads(ws.recv(timeout=5))["type"] == "pong":
                break
        else:
            raise AssertionError("no pong")


def test_oversized_hello_before_authenticating_is_refused(served):
    with _connect(served) as ws:
        ws.send(json.dumps({"type": "hello", "token": TOKEN, "pad": "x" * 8000}))
        assert _closed_code(ws) == 1009


def test_token_file_is_private(tmp_path, monkeypatch):
    from tracker.gestures.server import load_or_create_token

    monkeypatch.delenv("BODYDESK_SERVER_TOKEN", raising=False)
    p = tmp_path / "cfg" / "server-token"
    tok = load_or_create_token(p)
    assert len(tok) >= 24 and (p.stat().st_mode & 0o077) == 0
