"""``bodydesk calibrate`` on the real rigs in ../shared/data, plus bad inputs.

XIMEA rig (25 pairs, 9x6): stereo RMS <= 0.3 px, fx within 2 % of 518 px, and close to the
rig author's own calibration (reference_*.yml). Webcam rig (14 near-identical views): refused,
naming the missing coverage.
"""

from __future__ import annotations

import math
import shutil

import cv2
import numpy as np
import pytest

from app.commands import calibrate as command
from tracker.calib import Calibration
from tracker.errors import BodydeskError

XIMEA = "stereo_calib_ximea_rig_9x6"
WEBCAM = "stereo_calib_webcam_rig_person_7x5"


def main(argv):
    """``bodydesk calibrate ...`` as app.cli runs it (user errors: one line on stderr, exit code),
    without building the other subcommands' parsers."""
    import argparse
    import sys

    assert argv[0] == "calibrate"
    p = argparse.ArgumentParser(prog="bodydesk calibrate")
    command.add_arguments(p)
    args = p.parse_args(argv[1:])
    try:
        return int(command.run(args) or 0)
    except BodydeskError as exc:
        print(f"bodydesk: {exc.message}", file=sys.stderr)
        return exc.exit_code


def _args(d, board, out, *extra, left="left*.jpg", right="right*.jpg"):
    return ["calibrate", "--left", str(d / left), "--right", str(d / right), "--board", board,
            "--square", "0.025", "--output", str(out), *extra]


@pytest.fixture(scope="module")
def ximea_run(shared_data, tmp_path_factory):
    """One offline calibration of the XIMEA rig (with ROS export), shared by the tests below."""
    import io
    from contextlib import redirect_stdout

    tmp = tmp_path_factory.mktemp("ximea")
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = main(_args(shared_data / XIMEA, "9x6", tmp / "calib.yaml", "--ros-dir", str(tmp / "ros")))
    return rc, buf.getvalue(), tmp


def _reference(shared_data):
    d = shared_data / XIMEA
    fi = cv2.FileStorage(str(d / "reference_intrinsics.yml"), cv2.FILE_STORAGE_READ)
    fe = cv2.FileStorage(str(d / "reference_extrinsics.yml"), cv2.FILE_STORAGE_READ)
    ref = {"M1": fi.getNode("M1").mat(), "M2": fi.getNode("M2").mat(),
           "R": fe.getNode("R").mat(), "T": fe.getNode("T").mat().ravel()}
    fi.release()
    fe.release()
    return ref


def test_ximea_rig_meets_the_bars(ximea_run, shared_data):
    rc, out, tmp = ximea_run
    assert rc == 0, out
    cal = Calibration.load(tmp / "calib.yaml")
    assert cal.kind == "stereo" and cal.size == (640, 512)
    assert cal.meta["rms"] <= 0.3
    assert cal.K[0, 0] == pytest.approx(518.0, rel=0.02)
    assert cal.K2[0, 0] == pytest.approx(518.0, rel=0.02)
    ref = _reference(shared_data)
    assert cal.K[0, 0] == pytest.approx(ref["M1"][0, 0], rel=0.02)
    assert abs(cal.K[0, 2] - ref["M1"][0, 2]) < 5 and abs(cal.K[1, 2] - ref["M1"][1, 2]) < 5
    # same relative rotation (within 1 degree) and baseline direction (within 5 degrees)
    dR = cv2.Rodrigues(ref["R"].T @ cal.R)[0]
    assert math.degrees(np.linalg.norm(dR)) < 1.0
    cosang = float(ref["T"] @ cal.T / (np.linalg.norm(ref["T"]) * np.linalg.norm(cal.T)))
    assert math.degrees(math.acos(min(1.0, cosang))) < 5.0
    # the rectification is in the file and is good
    assert cal.P1 is not None and cal.Q is not None
    assert cal.meta["epipolar_rms"] < 0.5
    assert "stereo: RMS 0.2" in out and "epipolar error after rectification" in out
    assert "coverage" in out and "per-view RMS error" in out
    assert "edge width (px), tilt (deg)" in out and "blurred" not in out  # all 25 are sharp
    assert "board found in both images of 25 of 25 pairs" in out
    assert (tmp / "ros" / "left.yaml").is_file() and (tmp / "ros" / "right.yaml").is_file()


@pytest.mark.slow
def test_ximea_outliers_flagged_and_dropped(ximea_run, shared_data, tmp_path, capsys):
    rc, out, _ = ximea_run
    flagged = [ln.split()[0] for ln in out.splitlines() if ln.endswith("<- outlier")]
    assert flagged, out
    rc = main(_args(shared_data / XIMEA, "9x6", tmp_path / "c.yaml", "--drop-outliers"))
    again = capsys.readouterr().out
    assert rc == 0
    assert "dropped outlier views: " + ", ".join(sorted(flagged)) in again
    cal = Calibration.load(tmp_path / "c.yaml")
    first = Calibration.load(ximea_run[2] / "calib.yaml")
    assert cal.meta["views"] == 25 - len(flagged)
    assert cal.meta["rms"] < first.meta["rms"]


def test_webcam_rig_is_refused_naming_the_coverage(shared_data, tmp_path, capsys):
    out = tmp_path / "calib.yaml"
    rc = main(_args(shared_data / WEBCAM, "7x5", out))
    err = capsys.readouterr().err
    assert rc != 0
    assert not out.exists()
    assert "refusing to write" in err and "too little coverage" in err
    assert "X 1%" in err or "X 0%" in err
    assert "skew" in err and "focal length" in err
    assert "Traceback" not in err


def test_webcam_rig_force_writes_and_says_so(shared_data, tmp_path, capsys):
    out = tmp_path / "calib.yaml"
    rc = main(_args(shared_data / WEBCAM, "7x5", out, "--force"))
    text = capsys.readouterr().out
    assert rc == 0 and out.is_file()
    assert "warning (written anyway because of --force)" in text
    assert "coverage" in Calibration.load(out).meta["forced"]


def test_too_few_views_refused(shared_data, tmp_path, capsys):
    rc = main(_args(shared_data / XIMEA, "9x6", tmp_path / "c.yaml",
                    left="left0[1-5].jpg", right="right0[1-5].jpg"))
    err = capsys.readouterr().err
    assert rc != 0 and "too few views: 5" in err and not (tmp_path / "c.yaml").exists()


def test_wrong_board_size_refused(shared_data, tmp_path, capsys):
    rc = main(_args(shared_data / WEBCAM, "11x8", tmp_path / "c.yaml"))
    captured = capsys.readouterr()
    assert rc != 0
    assert "board found in both images of 0 of 14 pairs" in captured.out
    assert "too few views (0 pairs" in captured.err and "INNER corners" in captured.err


def test_bad_inputs_give_one_line_errors(shared_data, tmp_path, capsys):
    d = shared_data / XIMEA
    assert main(_args(d, "9x6", tmp_path / "c.yaml", right="right0*.jpg")) != 0
    assert "--left matches 25 files but --right 9" in capsys.readouterr().err
    assert main(_args(d, "9x6", tmp_path / "c.yaml", left="nothing*.png")) != 0
    assert "matches no file" in capsys.readouterr().err
    assert main(["calibrate", "--left", str(d / "left*.jpg"), "--right", str(d / "right*.jpg"),
                 "--board", "9x6"]) != 0
    assert "--square" in capsys.readouterr().err
    # a corrupt (truncated) image
    for side in ("left", "right"):
        shutil.copy(d / f"{side}01.jpg", tmp_path / f"{side}01.jpg")
    (tmp_path / "left02.jpg").write_bytes(b"\xff\xd8 not really a jpeg")
    shutil.copy(d / "right02.jpg", tmp_path / "right02.jpg")
    assert main(_args(tmp_path, "9x6", tmp_path / "c.yaml")) != 0
    err = capsys.readouterr().err
    assert "left02.jpg: cannot read the image" in err and "Traceback" not in err


def test_charuco_board_offline(tmp_path, capsys):
    """--charuco: rendered ChArUco pairs written as PNG files, calibrated by the command."""
    from tracker.calibration import BoardSpec
    from tracker.calibration.synthetic import (SyntheticRig, TextureRenderer, charuco_texture,
                                               default_poses, render_charuco_stereo)

    board = BoardSpec(7, 5, 0.03, charuco="5X5_100")
    rig = SyntheticRig()
    K1, D1, K2, D2, _, T = rig.matrices()
    size = (rig.width, rig.height)
    ren = (TextureRenderer(K1, D1, size, 2), TextureRenderer(K2, D2, size, 2))
    tex, A = charuco_texture(board)
    rng = np.random.default_rng(8)
    for k, (rv, tv) in enumerate(default_poses(12, rng, board, rig)):
        li, ri, _, _ = render_charuco_stereo(board, rig, ren, tex, A, rv, tv, rng)
        cv2.imwrite(str(tmp_path / f"left{k:02d}.png"), li)
        cv2.imwrite(str(tmp_path / f"right{k:02d}.png"), ri)
    out = tmp_path / "calib.yaml"
    rc = main(["calibrate", "--left", str(tmp_path / "left*.png"), "--right",
               str(tmp_path / "right*.png"), "--board", "7x5", "--square", "0.03",
               "--charuco", "5X5_100", "--output", str(out)])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "ChArUco 5X5_100" in text and "board found in both images of 12 of 12 pairs" in text
    cal = Calibration.load(out)
    assert cal.meta["board"] == "7x5 charuco 5X5_100"
    assert cal.K[0, 0] == pytest.approx(K1[0, 0], rel=0.01)
    assert np.linalg.norm(cal.T - T) < 0.003
    assert "warning" not in text  # a well-posed set passes every check
