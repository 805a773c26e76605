from __future__ import annotations

import numpy as np
import pytest

from tracker.calib import Calibration
from tracker.errors import InputError
from tracker.types import JOINTS, Frame, GroundTruthFrame, GroundTruthJoint, JointEstimate, Status, TrackResult


def test_frame_arrays_are_read_only():
    f = Frame(index=0, t=0.0, color=np.zeros((4, 5, 3), np.uint8))
    with pytest.raises(ValueError):
        f.color[0, 0, 0] = 1
    assert f.kind == "mono" and f.size == (5, 4)


def test_track_result_json_lists_all_joints():
    r = TrackResult(3, 0.1, Status.TRACKING, {"head": JointEstimate((1, 2), (0.1, 0.2, 1.5), 0.9)})
    d = r.frame_json()
    assert d["status"] == "tracking" and list(d["joints"]) == list(JOINTS)
    assert d["joints"]["head"]["xyz"] == [0.1, 0.2, 1.5] and d["joints"]["torso"] is None


def test_ground_truth_round_trip():
    g = GroundTruthFrame(5, True, {"head": GroundTruthJoint((0, 0, 2), (320, 200), True, (300, 180, 40, 40))})
    assert GroundTruthFrame.from_json(g.to_json()) == g


@pytest.mark.parametrize("kind", ["rgbd", "mono"])
def test_calibration_round_trip(tmp_path, kind):
    c = Calibration.from_fov(kind, 640, 480, 60.0, depth_scale=0.001 if kind == "rgbd" else None)
    c.save(tmp_path / "calib.yaml")
    d = Calibration.load(tmp_path / "calib.yaml")
    assert d.kind == kind and d.size == (640, 480)
    np.testing.assert_allclose(d.K, c.K)
    assert abs(d.fx - 554.256) < 0.01


def test_stereo_calibration_round_trip(tmp_path):
    c = Calibration.from_fov("stereo", 640, 480)
    from dataclasses import replace
    c = replace(c, K2=c.K, D2=c.D, R=np.eye(3), T=np.array([-0.08, 0, 0]))
    c.save(tmp_path / "calib.yaml")
    d = Calibration.load(tmp_path / "calib.yaml")
    assert d.kind == "stereo" and abs(d.baseline - 0.08) < 1e-9


def test_broken_calibrations_name_file_and_key(tmp_path):
    p = tmp_path / "calib.yaml"
    p.write_text("%YAML:1.0\nwidth: 640\nheight: 480\nK: !!opencv-matrix\n  rows: 3\n  cols: 3\n"
                 "  dt: d\n  data: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n")
    with pytest.raises(InputError, match=r"calib.yaml: missing key 'D'"):
        Calibration.load(p)
    p.write_text(p.read_text() + "D: !!opencv-matrix\n  rows: 1\n  cols: 5\n  dt: d\n"
                 "  data: [0, 0, .nan, 0, 0]\n")
    with pytest.raises(InputError, match=r"'D' contains a non-finite"):
        Calibration.load(p)
    p.write_text("this: is: not yaml: [")
    with pytest.raises(InputError, match="calib.yaml"):
        Calibration.load(p)
    with pytest.raises(InputError, match="not found"):
        Calibration.load(tmp_path / "nope.yaml")
