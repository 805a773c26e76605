import json

import numpy as np
import pytest

from app.cli import main
from tracker.calib import Calibration
from tracker.errors import DeviceError
from tracker.sources.base import Source, SourceInfo
from tracker.types import JOINTS, Frame

VIDEO = "face_video_and_photos_face_recognition/short_hamilton_clip.mp4"


def _lines(path):
    return [json.loads(x) for x in path.read_text().splitlines()]


def test_track_a_real_video_writes_the_output_contract(shared_data, tmp_path, capsys):
    out = tmp_path / "t.jsonl"
    rc = main(["track", f"video:{shared_data / VIDEO}", "--output", str(out), "--frames", "40"])
    assert rc == 0
    lines = _lines(out)
    assert len(lines) == 40
    assert [d["frame"] for d in lines] == list(range(40))
    for d in lines:
        assert d["type"] == "frame"
        assert d["status"] in ("no_person", "initialising", "tracking", "recovering")
        assert set(d["joints"]) == set(JOINTS)
    heads = [d["joints"]["head"] for d in lines if d["joints"]["head"] is not None]
    assert len(heads) > 10
    assert len(heads[0]["uv"]) == 2 and len(heads[0]["xyz"]) == 3
    err = capsys.readouterr().err
    assert "tracked 40 frames" in err and "fps" in err


def test_track_refuses_a_missing_input(tmp_path, capsys):
    rc = main(["track", str(tmp_path / "nothing.mp4"), "--output", str(tmp_path / "o.jsonl")])
    assert rc == 2
    assert "nothing.mp4" in capsys.readouterr().err


class _Failing(Source):
    """Five frames, then the camera goes away."""

    def __init__(self):
        self.calibration = Calibration.from_fov("mono", 64 * 5, 48 * 5, 60.0)
        self.info = SourceInfo(spec="fake", kind="mono", description="fake", live=True)
        self.i = 0

    def read(self):
        if self.i == 5:
            raise DeviceError("fake camera: unplugged; plug it back in")
        self.i += 1
        return Frame(self.i - 1, self.i / 30, np.full((240, 320, 3), 100, np.uint8))


def test_partial_output_is_valid_when_the_source_fails(tmp_path, monkeypatch, capsys):
    import tracker.sources as sources

    monkeypatch.setattr(sources, "open_source", lambda spec, **kw: _Failing())
    out = tmp_path / "p.jsonl"
    rc = main(["track", "fake", "--output", str(out)])
    assert rc == DeviceError.exit_code
    assert len(_lines(out)) == 5
    assert "unplugged" in capsys.readouterr().err
