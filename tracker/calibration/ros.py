"""Export a stereo calibration as two ROS ``camera_info`` YAML files (left.yaml, right.yaml).

The format is the one camera_calibration_parsers reads: image size, camera_name, K
(``camera_matrix``), the plumb_bob distortion, the rectification rotation and the 3x4
projection matrix (the right camera's carries ``Tx = -fx' * baseline`` in ``P[0, 3]``).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..calib import Calibration


def _matrix(name: str, m: np.ndarray) -> str:
    m = np.asarray(m, dtype=np.float64)
    rows, cols = (1, m.size) if m.ndim == 1 else m.shape
    data = ", ".join(f"{v:.10g}" for v in m.ravel())
    return f"{name}:\n  rows: {rows}\n  cols: {cols}\n  data: [{data}]\n"


def camera_info_yaml(cal: Calibration, side: str, camera_name: str | None = None) -> str:
    """The camera_info YAML text of the ``"left"`` or ``"right"`` camera of ``cal``."""
    if cal.kind != "stereo":
        raise ValueError("camera_info export needs a stereo calibration")
    if cal.R1 is None or cal.P1 is None or cal.R2 is None or cal.P2 is None:
        raise ValueError("the calibration has no rectification (R1, R2, P1, P2)")
    if side == "left":
        K, D, R, P = cal.K, cal.D, cal.R1, cal.P1
    elif side == "right":
        K, D, R, P = cal.K2, cal.D2, cal.R2, cal.P2
    else:
        raise ValueError("side must be 'left' or 'right'")
    name = camera_name or side
    return (f"image_width: {int(cal.width)}\nimage_height: {int(cal.height)}\n"
            f"camera_name: {name}\n" + _matrix("camera_matrix", K)
            + "distortion_model: plumb_bob\n" + _matrix("distortion_coefficients", np.ravel(D))
            + _matrix("rectification_matrix", R) + _matrix("projection_matrix", P))


def write_camera_info(cal: Calibration, directory: str | os.PathLike,
                      prefix: str = "") -> tuple[Path, Path]:
    """Write ``left.yaml`` and ``right.yaml`` (optionally prefixed) into ``directory``."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    out = []
    for side in ("left", "right"):
        p = d / f"{prefix}{side}.yaml"
        tmp = p.with_name(p.name + ".tmp")
        tmp.write_text(camera_info_yaml(cal, side, f"{prefix}{side}"), encoding="utf-8")
        os.replace(tmp, p)
        out.append(p)
    return out[0], out[1]
