"""`bodydesk calibrate --source SPEC` refuses a source it cannot open before any window opens."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("spec, named", [
    ("nosuchkind:3", "nosuchkind"),
    ("/nonexistent/rig-images", "/nonexistent/rig-images"),
])
def test_bad_wizard_source_is_a_message_and_an_exit_code(tmp_path, spec, named):
    env = dict(os.environ, BODYDESK_CONFIG_DIR=str(tmp_path), QT_QPA_PLATFORM="offscreen")
    res = subprocess.run([sys.executable, "-m", "app", "calibrate", "--source", spec], cwd=ROOT,
                         env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode != 0
    assert "Traceback" not in res.stderr
    assert named in res.stderr and res.stderr.startswith("bodydesk: ")


def test_empty_folder_is_named(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    env = dict(os.environ, BODYDESK_CONFIG_DIR=str(tmp_path), QT_QPA_PLATFORM="offscreen")
    res = subprocess.run([sys.executable, "-m", "app", "calibrate", "--source", str(empty)],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode != 0 and "Traceback" not in res.stderr
    assert str(empty) in res.stderr
