"""The disk during a run, as the user meets it (subprocesses): the disk filling up while
``bodydesk record`` or ``bodydesk track`` writes, and a recording folder deleted while it is
read. Each: one message naming the file or folder and what to do, a non-zero exit, no
traceback, and every frame before the fault kept, valid.

A full disk is provoked with a file-size limit on the child (``RLIMIT_FSIZE``: a write past it
fails with EFBIG, "File too large", exactly where a full disk fails with ENOSPC), so no mount
rights are needed; ``/dev/full`` (ENOSPC at the first write) is in test_reliability.py.
"""

from __future__ import annotations

import resource
import shutil
from pathlib import Path

import pytest

from tracker.recording import RecordingReader
from tracker.sources.devices import frame_counter

from ._cli import (assert_one_clear_error, bodydesk, finish, recorded_frames, start,
                   tracked_frames, wait_until)

CAM = "0:size=64x48,fps=0"  # a fake camera as fast as the writer (a 64x48 PNG is ~1.8 kB)


def _file_size_limit(n_bytes: int):
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (n_bytes, n_bytes))
    return limit


def test_record_keeps_every_frame_when_the_disk_fills_up(tmp_path):
    out = tmp_path / "rec"
    # timestamps.csv reaches 2000 bytes after ~120 frames; each PNG stays below it
    res = bodydesk("record", "camera:0", str(out), "--frames", "400", cwd=tmp_path, fakes=CAM,
                   preexec_fn=_file_size_limit(2000))
    msg = assert_one_clear_error(res, str(out), code=2)
    assert "File too large" in msg and "frames before it are saved" in msg, msg
    saved = int(msg.split("(the ")[1].split()[0])
    assert 50 < saved < 400, msg
    assert f"saved {saved} frames to {out}" in res.stdout
    r = RecordingReader(out)
    assert len(r) == saved and r.problems == []
    assert [frame_counter(f.color) for f in r] == list(range(saved))  # none lost, in order


def test_track_output_ends_with_whole_lines_when_the_disk_fills_up(tmp_path):
    rec = tmp_path / "rec"
    assert bodydesk("record", "camera:0", str(rec), "--frames", "30", cwd=tmp_path,
                    fakes=CAM).returncode == 0
    out = tmp_path / "t.jsonl"
    res = bodydesk("track", str(rec), "-o", str(out), "--quiet", cwd=tmp_path,
                   preexec_fn=_file_size_limit(1500))
    msg = assert_one_clear_error(res, str(out), code=2)
    assert "File too large" in msg and "free some space" in msg, msg
    held = int(msg.split("output holds the ")[1].split()[0])
    frames = tracked_frames(out)
    assert 0 < held < 30 and len(frames) == held
    assert [f["frame"] for f in frames] == list(range(held))


#: a fake camera at 30 frames a second: the recording's timestamps say 30 fps, so a
#: ``--realtime`` replay of it takes seconds (of one made at CAM's speed, ~2000 fps, it ended
#: before the test could delete the folder: the copy test failed 4 runs in 5 on this machine)
CAM30 = "0:size=64x48,fps=30"


def _recording(tmp_path: Path, frames: int = 90) -> Path:
    rec = tmp_path / "rec"
    res = bodydesk("record", "camera:0", str(rec), "--frames", str(frames), cwd=tmp_path,
                   fakes=CAM30)
    assert res.returncode == 0, res.stderr
    return rec


def test_track_stops_when_the_recording_folder_is_deleted_while_it_is_read(tmp_path):
    rec = _recording(tmp_path)
    out = tmp_path / "t.jsonl"
    p = start("track", str(rec), "-o", str(out), "--realtime", "--quiet", cwd=tmp_path)
    wait_until(p, lambda: len(out.read_text().splitlines()) >= 5, "5 frames were tracked")
    shutil.rmtree(rec)
    _, err = finish(p)
    assert p.returncode == 2 and "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"bodydesk: {rec}: the recording folder disappeared") and \
        "put it back" in last, err
    assert "skipped frame" not in err  # one message, not one per missing frame
    held = int(last.split("output holds the ")[1].split()[0])
    frames = tracked_frames(out)
    assert 5 <= held < 90 and [f["frame"] for f in frames] == list(range(held))


def test_record_keeps_what_it_copied_when_the_source_recording_is_deleted(tmp_path):
    rec = _recording(tmp_path)
    out = tmp_path / "copy"
    p = start("record", str(rec), str(out), "--realtime", cwd=tmp_path)
    wait_until(p, lambda: recorded_frames(out) >= 5,
               "5 frames were copied")
    shutil.rmtree(rec)
    stdout, err = finish(p)
    assert p.returncode == 2 and "Traceback" not in err, err
    assert "the recording folder disappeared" in err and "frames before it are saved" in err, err
    r = RecordingReader(out)
    assert len(r) >= 5 and f"saved {len(r)} frames" in stdout and r.problems == []
    assert [frame_counter(f.color) for f in r] == list(range(len(r)))


def test_record_refuses_a_calibration_the_full_disk_cut_off(tmp_path):
    """OpenCV's YAML writer does not report a full disk: the writer reads calib.yaml back."""
    out = tmp_path / "rec"
    res = bodydesk("record", "stereo:0,1", str(out), "--frames", "3", cwd=tmp_path,
                   fakes="0:size=64x48,fps=0;1:size=64x48,fps=0",
                   preexec_fn=_file_size_limit(200))  # a stereo calib.yaml is ~1 kB
    msg = assert_one_clear_error(res, f"{out}: cannot write the recording's calib.yaml", code=2)
    assert "disk full" in msg, msg


@pytest.mark.slow
def test_calibrate_on_a_full_disk_keeps_the_previous_calibration(tmp_path, shared_data):
    """A calib.yaml cut off by a full disk never replaces the one that was there."""
    rig = shared_data / "stereo_calib_ximea_rig_9x6"
    out = tmp_path / "calib.yaml"
    out.write_text("the previous calibration\n")
    res = bodydesk("calibrate", "--left", str(rig / "left*.jpg"), "--right",
                   str(rig / "right*.jpg"), "--board", "9x6", "--square", "0.025", "--output",
                   str(out), cwd=tmp_path, timeout=300, preexec_fn=_file_size_limit(1500))
    msg = assert_one_clear_error(res, f"{out}: cannot write the calibration completely", code=2)
    assert f"the previous {out} is kept" in msg, msg
    assert out.read_text() == "the previous calibration\n"
    assert not list(tmp_path.glob(".calib.yaml*")), list(tmp_path.iterdir())  # no leftovers


_SAVE_ON_A_FULL_DISK = """
import resource, signal, sys
from tracker.calib import Calibration, CalibrationWriteError
cal = Calibration.load(sys.argv[1])
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG
resource.setrlimit(resource.RLIMIT_FSIZE, (200, 200))
try:
    cal.save(sys.argv[2])
except CalibrationWriteError as exc:
    print(exc.full, exc.message)
    sys.exit(7)
"""


def test_calibration_save_reports_a_full_disk_and_keeps_the_previous_file(tmp_path):
    """Calibration.save (used by the calibration wizard and the recorder) writes through
    Python, so a disk that fills up is an error naming the file, not a cut-off calib.yaml."""
    import subprocess
    import sys

    from tracker.calib import Calibration

    good = tmp_path / "good.yaml"
    Calibration.from_fov("rgbd", 640, 480, depth_scale=0.001).save(good)
    assert good.stat().st_size > 200  # the calibration does not fit under the limit
    out = tmp_path / "calib.yaml"
    out.write_text("the previous calibration\n")
    res = subprocess.run([sys.executable, "-c", _SAVE_ON_A_FULL_DISK, str(good), str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 7, res.stderr
    assert res.stdout.startswith("True ") and f"{out}: cannot write the calibration" in res.stdout
    assert "File too large" in res.stdout and "free some space" in res.stdout, res.stdout
    assert out.read_text() == "the previous calibration\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["calib.yaml", "good.yaml"]  # no tmp
