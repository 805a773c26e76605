"""``bodydesk calibrate``: calibrate a stereo rig from image pairs, or open the wizard.

Offline (with ``--left``/``--right``): detect the board in every pair, calibrate each camera,
then the pair, then rectify; print the RMS, each view's error (outliers flagged), the coverage
and the epipolar error after rectification; refuse to write a calibration the views cannot
support unless ``--force``. Without image arguments the interactive wizard opens (Qt is
imported only then).
"""

from __future__ import annotations

import argparse
import glob
import sys
from pathlib import Path
from typing import TextIO

from tracker.commands._common import cannot_write, check_output_file
from tracker.errors import InputError

HELP = "calibrate a stereo rig from chessboard/ChArUco image pairs (or open the wizard)"
DESCRIPTION = (
    "With --left/--right: calibrate a stereo rig offline from image pairs and write calib.yaml "
    "(refusing data that cannot support a calibration unless --force). Without them: open the "
    "interactive calibration wizard on --source (a stereo camera pair stereo:L,R, a side-by-side "
    "camera sbs:N, or a folder of left*/right* images).")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--left", metavar="GLOB", help="left images, e.g. 'rig/left*.png' (quote it)")
    p.add_argument("--right", metavar="GLOB", help="right images, paired with --left in sorted order")
    p.add_argument("--board", metavar="COLSxROWS", default=None,
                   help="INNER corners of the board, e.g. 9x6 (a 10x7-square chessboard)")
    p.add_argument("--square", metavar="METRES", type=float, default=None,
                   help="side of one square in metres, e.g. 0.025")
    p.add_argument("--charuco", metavar="DICT", default=None,
                   help="the board is a ChArUco board with this ArUco dictionary, e.g. 4X4_50")
    p.add_argument("--marker", metavar="METRES", type=float, default=None,
                   help="ChArUco marker side in metres (default 0.75 of a square)")
    p.add_argument("--output", "-o", metavar="calib.yaml", default=None,
                   help="where to write the calibration (offline mode; default calib.yaml)")
    p.add_argument("--force", action="store_true",
                   help="write the calibration even when the checks refuse it")
    p.add_argument("--drop-outliers", action="store_true",
                   help="drop the views flagged as outliers and calibrate again")
    p.add_argument("--ros-dir", metavar="DIR", default=None,
                   help="also write ROS camera_info files left.yaml and right.yaml into DIR")
    p.add_argument("--min-views", metavar="N", type=int, default=None,
                   help="refuse with fewer stereo views than this (default 10)")
    p.add_argument("--source", dest="wizard_source", metavar="SPEC", default=None,
                   help="wizard: stereo:L,R, sbs:N, or a folder of left*/right* images")


def _board(args):
    from tracker.calibration import BoardSpec

    if args.board is None:
        raise InputError("give the board's inner corners with --board COLSxROWS (e.g. 9x6)")
    if args.square is None:
        raise InputError("give the side of one square in metres with --square (e.g. 0.025); "
                         "the baseline and depth are in those units")
    return BoardSpec.parse(args.board, args.square, args.charuco, args.marker)


def pair_files(left_glob: str, right_glob: str) -> list[tuple[Path, Path]]:
    """Sorted left and right files, paired one to one."""
    left = sorted(glob.glob(left_glob))
    right = sorted(glob.glob(right_glob))
    if not left:
        raise InputError(f"--left {left_glob!r} matches no file")
    if not right:
        raise InputError(f"--right {right_glob!r} matches no file")
    if len(left) != len(right):
        raise InputError(f"--left matches {len(left)} files but --right {len(right)}; "
                         "each left image needs its right partner")
    return [(Path(a), Path(b)) for a, b in zip(left, right)]


def read_gray(path: Path):
    import cv2
    import numpy as np

    data = np.fromfile(str(path), dtype=np.uint8) if path.is_file() else None
    img = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE) if data is not None and data.size else None
    if img is None:
        raise InputError(f"{path}: cannot read the image (missing, empty or not an image file)")
    return img


def detect_pairs(pairs, board, out: TextIO, edges: dict | None = None):
    """Detect the board in each pair; return (views, names of pairs without a board).
    ``edges`` collects each view's edge width in px (the sharpness measure of the wizard)."""
    from tracker.calibration import StereoView, detect
    from tracker.calibration.quality import edge_width

    views, missing, size = [], [], None
    for lp, rp in pairs:
        li, ri = read_gray(lp), read_gray(rp)
        if li.shape != ri.shape:
            raise InputError(f"{lp} is {li.shape[1]}x{li.shape[0]} but {rp} is "
                             f"{ri.shape[1]}x{ri.shape[0]}; both cameras must have the same size")
        if size is None:
            size = li.shape
        elif li.shape != size:
            raise InputError(f"{lp} is {li.shape[1]}x{li.shape[0]}, the first pair "
                             f"{size[1]}x{size[0]}; calibrate one resolution at a time")
        dl, dr = detect(li, board), detect(ri, board)
        if dl.found and dr.found:
            views.append(StereoView(lp.name, dl, dr))
            if edges is not None:
                edges[lp.name] = max(edge_width(li, dl.corners), edge_width(ri, dr.corners))
        else:
            which = ("both images" if not (dl.found or dr.found)
                     else "the left image" if not dl.found else "the right image")
            missing.append(f"{lp.name} (not in {which})")
    print(f"board found in both images of {len(views)} of {len(pairs)} pairs"
          + (f"; skipped: {', '.join(missing)}" if missing else ""), file=out)
    return views, missing


def format_report(sol, out: TextIO, outlier_factor: float, board=None, views=None,
                  edges: dict | None = None, quality=None) -> None:
    """Print what a user needs to judge a calibration. With ``board``, ``views``, ``edges`` and
    ``quality`` (SessionOptions), each view's sharpness and tilt are shown and flagged with the
    wizard's thresholds."""
    from tracker.calibration.quality import tilt_deg
    from tracker.calibration.solve import hfov_deg

    cal = sol.calibration
    for name, fit in (("left ", sol.left), ("right", sol.right)):
        K, s = fit.K, fit.std
        print(f"{name} camera: RMS {fit.rms:.3f} px  fx {K[0, 0]:.1f}±{s[0]:.1f}  "
              f"fy {K[1, 1]:.1f}±{s[1]:.1f}  cx {K[0, 2]:.1f}±{s[2]:.1f}  cy {K[1, 2]:.1f}±{s[3]:.1f} px"
              f"  (horizontal field of view {hfov_deg(K, cal.width):.1f} deg)", file=out)
    T = cal.T
    print(f"stereo: RMS {sol.rms:.3f} px over {len(sol.view_names)} views; baseline "
          f"{cal.baseline:.4f} m (T = {T[0]:+.4f}, {T[1]:+.4f}, {T[2]:+.4f} m)", file=out)
    if T[0] > 0 and abs(T[0]) >= abs(T[1]):
        print("note: the right camera sits to the LEFT of the left camera (T x > 0): the two "
              "image sets look swapped, and disparities will come out negative", file=out)
    e = sol.epipolar
    print(f"epipolar error after rectification: mean {e.mean:.3f} px, RMS {e.rms:.3f} px, "
          f"max {e.max:.3f} px", file=out)
    cl, cr = sol.coverage, sol.coverage_right
    cells = "  ".join(f"{n} {a:.0%}/{b:.0%}" for n, a, b in zip(("X", "Y", "size", "skew"),
                                                               cl.progress, cr.progress))
    print(f"coverage (left/right, 100% = ROS camera_calibration's full range): {cells}", file=out)
    extra = board is not None and views is not None and edges is not None and quality is not None
    print("per-view RMS error (px), left / right" + (", edge width (px), tilt (deg)" if extra else "")
          + ":", file=out)
    by_name = {v.name: v for v in (views or ())}
    for i, (name, (a, b)) in enumerate(zip(sol.view_names, sol.view_errors)):
        flags, cols = [], ""
        if extra and name in edges:
            ew = edges[name]
            d = by_name.get(name)
            tilt = (tilt_deg(d.left.corners, d.left.ids, board, cal.K, cal.D)
                    if d is not None else float("nan"))
            cols = f" {ew:6.2f} {tilt:6.1f}"
            if ew > quality.max_edge_width_px:
                flags.append("blurred")
            if tilt > quality.max_tilt_deg:
                flags.append("steep")
        if i in sol.outliers:
            flags.append("<- outlier")
        print(f"  {name:<24} {a:6.3f} {b:6.3f}{cols}" + ("  " + " ".join(flags) if flags else ""),
              file=out)
    if sol.outliers:
        print(f"{len(sol.outliers)} outlier view(s) (error > {outlier_factor:g}x the median); "
              "--drop-outliers calibrates again without them", file=out)
    if sol.dropped:
        print(f"dropped outlier views: {', '.join(sol.dropped)}", file=out)


def run_offline(args, out: TextIO | None = None) -> int:
    from dataclasses import replace

    from tracker.calibration import (AcceptOptions, SessionOptions, SolveOptions, check_solution,
                                     solve)
    from tracker.calibration import solve_dropping_outliers
    from tracker.calibration.ros import write_camera_info

    out = out or sys.stdout
    if not args.left or not args.right:
        raise InputError("give both --left GLOB and --right GLOB (or neither, for the wizard)")
    board = _board(args)
    accept = AcceptOptions()
    if args.min_views is not None:
        if args.min_views < 3:
            raise InputError("--min-views must be at least 3")
        accept = replace(accept, min_views=args.min_views)
    output = check_output_file(args.output or "calib.yaml", example="calib.yaml",
                               create_folders=True)  # before minutes of work, not after
    if args.ros_dir:
        if Path(args.ros_dir).is_file():
            raise InputError(f"--ros-dir {args.ros_dir}: is a file; give a folder for left.yaml "
                             f"and right.yaml")
        check_output_file(Path(args.ros_dir) / "left.yaml", create_folders=True)
    pairs = pair_files(args.left, args.right)
    print(f"calibrating from {len(pairs)} image pairs, board {board.label}", file=out)
    edges: dict[str, float] = {}
    views, _ = detect_pairs(pairs, board, out, edges)
    options = SolveOptions()
    if len(views) < options.min_views:
        raise InputError(f"refusing to calibrate: too few views ({len(views)} pairs with the board "
                         f"in both images, at least {accept.min_views} needed); check --board "
                         f"{board.cols}x{board.rows} counts INNER corners")
    sol = (solve_dropping_outliers if args.drop_outliers else solve)(views, board, options,
                                                                     accept.coverage)
    format_report(sol, out, options.outlier_factor, board, views, edges, SessionOptions())
    problems = check_solution(sol, accept)
    if problems:
        msg = "; ".join(problems)
        if not args.force:
            raise InputError(f"refusing to write {output}: {msg}. Capture more varied views "
                             "(or pass --force to write it anyway)")
        print(f"warning (written anyway because of --force): {msg}", file=out)
    cal = sol.calibration
    meta = dict(cal.meta)
    if problems:
        meta["forced"] = "; ".join(problems)
    cal = replace(cal, meta=meta)
    _save_calibration(cal, output)
    print(f"wrote {output}", file=out)
    if args.ros_dir:
        lp, rp = _save(Path(args.ros_dir), lambda d: write_camera_info(cal, d))
        print(f"wrote ROS camera_info {lp} and {rp}", file=out)
    return 0


def _save(path: Path, write):
    """``write(path)`` after creating the folders; a folder that cannot be written (read-only,
    full, a file in the way) is an InputError naming ``path``."""
    import cv2

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return write(path)
    except (OSError, cv2.error) as exc:
        err = exc if isinstance(exc, OSError) else OSError(None, "OpenCV cannot open it "
                                                                 "for writing")
        raise cannot_write(path, err) from None


def _save_calibration(cal, output: Path) -> None:
    """Write ``output`` only once the new calibration is on disk whole: it is written beside
    it first (:meth:`Calibration.save` reports a full disk) and read back, then renamed over
    it, so a cut-off file never replaces a good calibration."""
    import os

    import cv2

    from tracker.calib import Calibration, CalibrationWriteError

    new = output.with_name(f".{output.name}.new.yaml")
    kept = f"; the previous {output} is kept" if output.exists() else ""
    try:
        _save(new, cal.save)
        Calibration.load(new, kind=cal.kind)
    except CalibrationWriteError as exc:
        new.unlink(missing_ok=True)
        if not exc.full:
            raise InputError(f"{output}: cannot write the calibration ({exc.reason}){kept}; "
                             f"choose a place you may write in") from None
        raise InputError(f"{output}: cannot write the calibration completely ({exc.reason})"
                         f"{kept}; free some space or choose another disk") from None
    except (InputError, cv2.error):  # read back: a file that does not load again
        new.unlink(missing_ok=True)
        raise InputError(f"{output}: cannot write the calibration completely (is the disk "
                         f"full?){kept}; free some space or choose another disk") from None
    try:
        os.replace(new, output)
    except OSError as exc:
        raise cannot_write(output, exc) from None


def run_wizard(args) -> int:
    try:
        from PySide6 import QtWidgets  # noqa: F401  (lazy: only the wizard needs Qt)
    except ModuleNotFoundError as exc:
        raise InputError(f"the calibration wizard needs the Python package {exc.name}; run "
                         "'make setup' (or pip install bodydesk), or calibrate offline with "
                         "--left/--right") from None
    spec = args.wizard_source or getattr(args, "source", None)
    if spec:
        # a source that cannot be opened at all is a user error of the command: say so and exit
        # non-zero before a window opens (faults after the start show inside the wizard)
        from tracker.calibration.feed import open_feed

        open_feed(spec).close()
    from app.calibration import run_wizard_app

    board = None
    if args.board:  # the wizard lets the user change both later; 25 mm until then
        from tracker.calibration import BoardSpec

        board = BoardSpec.parse(args.board, args.square or 0.025, args.charuco, args.marker)
    return run_wizard_app(source_spec=spec, board=board)


def run(args) -> int:
    if args.left or args.right:
        return run_offline(args)
    return run_wizard(args)


