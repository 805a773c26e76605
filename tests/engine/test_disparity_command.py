"""``bodydesk disparity``: a rectified pair in, a float32 .npy out; bad inputs give one message."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from app.cli import main


@pytest.fixture(scope="module")
def aloe_half(shared_data, tmp_path_factory):
    folder = shared_data / "stereo_pair_aloe_opencv"
    out = tmp_path_factory.mktemp("aloe")
    for name in ("aloeL.jpg", "aloeR.jpg"):
        cv2.imwrite(str(out / name.replace(".jpg", ".png")),
                    cv2.pyrDown(cv2.imread(str(folder / name))))
    return out / "aloeL.png", out / "aloeR.png"


def test_writes_the_left_view_disparity_of_the_aloe_pair(aloe_half, tmp_path, capsys):
    left, right = aloe_half
    out = tmp_path / "d.npy"
    rc = main(["disparity", str(left), str(right), "--output", str(out),
               "--min-disparity", "16", "--num-disparities", "96"])
    assert rc == 0
    d = np.load(out)
    h, w = cv2.imread(str(left)).shape[:2]
    assert d.dtype == np.float32 and d.shape == (h, w)
    valid = np.isfinite(d)
    assert valid.mean() > 0.7
    assert np.nanmin(d) >= 16 - 1 and np.nanmax(d) <= 112
    assert "valid" in capsys.readouterr().err


def test_known_shift_through_the_command(tmp_path):
    rng = np.random.default_rng(0)
    tex = cv2.GaussianBlur(rng.uniform(0, 255, (200, 400)).astype(np.float32), (0, 0), 1.2)
    tex = cv2.normalize(tex, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    left, right = tex[:, 40:360], tex[:, 40 + 11:360 + 11]  # right(x) = left(x + 11)
    cv2.imwrite(str(tmp_path / "l.png"), left)
    cv2.imwrite(str(tmp_path / "r.png"), right)
    assert main(["disparity", str(tmp_path / "l.png"), str(tmp_path / "r.png"),
                 "-o", str(tmp_path / "d.npy"), "--num-disparities", "32"]) == 0
    d = np.load(tmp_path / "d.npy")
    v = np.isfinite(d)
    assert v.mean() > 0.8
    assert (np.abs(d[v] - 11) < 0.5).mean() > 0.97


def _fails(argv, capsys, *needles):
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc != 0
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("bodydesk: "), err
    assert "Traceback" not in err
    for n in needles:
        assert n in err
    return err


def test_missing_file(tmp_path, capsys):
    img = tmp_path / "l.png"
    cv2.imwrite(str(img), np.zeros((20, 40), np.uint8))
    _fails(["disparity", str(img), str(tmp_path / "nope.png"), "-o", str(tmp_path / "d.npy")],
           capsys, "nope.png", "not found")
    assert not (tmp_path / "d.npy").exists()


def test_size_mismatch(tmp_path, capsys):
    cv2.imwrite(str(tmp_path / "l.png"), np.zeros((20, 40), np.uint8))
    cv2.imwrite(str(tmp_path / "r.png"), np.zeros((20, 41), np.uint8))
    _fails(["disparity", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "-o",
            str(tmp_path / "d.npy")], capsys, "41x20", "40x20")


def test_not_an_image(tmp_path, capsys):
    cv2.imwrite(str(tmp_path / "l.png"), np.zeros((20, 40), np.uint8))
    (tmp_path / "r.png").write_text("this is not a PNG")
    _fails(["disparity", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "-o",
            str(tmp_path / "d.npy")], capsys, "r.png", "cannot read")


def test_bad_options(tmp_path, capsys):
    cv2.imwrite(str(tmp_path / "l.png"), np.zeros((20, 40), np.uint8))
    cv2.imwrite(str(tmp_path / "r.png"), np.zeros((20, 40), np.uint8))
    _fails(["disparity", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "-o",
            str(tmp_path / "d.npy"), "--num-disparities", "20"], capsys, "multiple of 16")
    _fails(["disparity", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "-o",
            str(tmp_path / "d.npy"), "--num-disparities", "64"], capsys, "width 40")
    _fails(["disparity", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "-o",
            str(tmp_path / "missing" / "d.npy")], capsys, "does not exist")
