"""The calibration wizard's engine thread.

One plain Python thread owns the feed (camera pair, side-by-side camera or image folder) and the
:class:`~tracker.calibration.session.CalibrationSession`. Per frame it detects the board, lets
the session decide whether to capture, and puts an immutable :class:`LiveUpdate` into a
newest-wins slot that the wizard repaints from at display rate. Commands (calibrate, drop a view,
reset, change the board, back to capture) reach the thread through a queue. The solve runs in
the same thread, reporting progress through queued signals, so the window stays responsive.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
import traceback
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np
from PySide6 import QtCore

from tracker.calibration import BoardSpec, CalibrationSession, SessionOptions
from tracker.calibration.coverage import Coverage, outer_corners
from tracker.calibration.detect import to_gray
from tracker.calibration.feed import StereoFrame, open_feed
from tracker.calibration.session import Captured, Verdict
from tracker.calibration.solve import (DepthCheck, StereoSolution, StereoView, check_solution,
                                       depth_check, rectify_maps)
from tracker.errors import BodydeskError

log = logging.getLogger("bodydesk.calibration")

FeedFactory = Callable[[str], Any]


@dataclass(frozen=True)
class LiveUpdate:
    """What the wizard draws for one frame (immutable; arrays read-only)."""

    seq: int
    left: np.ndarray
    right: np.ndarray
    name: str
    verdict: Verdict | None  # capture mode
    coverage_left: Coverage
    coverage_right: Coverage
    n_views: int
    ready: bool
    problems: tuple[str, ...]
    hint: str
    rectified: np.ndarray | None = None  # results mode: the rectified pair side by side
    depth: DepthCheck | None = None  # results mode: board distance from its size vs stereo
    depth_note: str = ""
    outlines: tuple[np.ndarray, ...] = ()  # (4, 2) left-image outline of each captured view
    board: BoardSpec | None = None  # the board the detections are of


@dataclass(frozen=True)
class SolveOutcome:
    solution: StereoSolution
    problems: tuple[str, ...]
    captured: tuple[Captured, ...]


class _Bridge(QtCore.QObject):
    progress = QtCore.Signal(float, str)
    solved = QtCore.Signal(object)
    faulted = QtCore.Signal(str)
    opened = QtCore.Signal(str)
    updated = QtCore.Signal()


class CalibrationWorker(QtCore.QObject):
    """Runs the session in a thread; the GUI talks to it only through methods that enqueue."""

    progress = QtCore.Signal(float, str)
    solved = QtCore.Signal(object)  # SolveOutcome
    faulted = QtCore.Signal(str)
    opened = QtCore.Signal(str)  # feed description
    updated = QtCore.Signal()  # a new LiveUpdate is in latest() (coalesced by the GUI timer)

    def __init__(self, spec: str, board: BoardSpec, options: SessionOptions = SessionOptions(),
                 feed_factory: FeedFactory | None = None, min_frame_interval_s: float = 0.0,
                 parent: QtCore.QObject | None = None) -> None:
        super().__init__(parent)
        self.spec = spec
        self._board = board
        self._options = options
        self._feed_factory = feed_factory or (lambda s: open_feed(s, hold=options.still_frames + 1))
        self._interval = min_frame_interval_s
        self._commands: queue.Queue = queue.Queue()
        self._lock = threading.Lock()
        self._latest: LiveUpdate | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._bridge = _Bridge()
        self._bridge.progress.connect(self.progress)
        self._bridge.solved.connect(self.solved)
        self._bridge.faulted.connect(self.faulted)
        self._bridge.opened.connect(self.opened)
        self._bridge.updated.connect(self.updated)

    # ------------------------------------------------------------------ GUI side
    def start(self) -> None:
        if self._thread is not None:
            return
        self._thread = threading.Thread(target=self._run, name="bodydesk-calibration", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        self._commands.put(("wake",))
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def latest(self) -> LiveUpdate | None:
        with self._lock:
            return self._latest

    def calibrate(self) -> None:
        self._commands.put(("calibrate",))

    def drop(self, name: str) -> None:
        """Drop the captured view ``name`` and calibrate again."""
        self._commands.put(("drop", name))

    def back_to_capture(self) -> None:
        self._commands.put(("capture",))

    def reset(self) -> None:
        self._commands.put(("reset",))

    def set_board(self, board: BoardSpec) -> None:
        self._commands.put(("board", board))

    # ------------------------------------------------------------------ thread side
    def _run(self) -> None:
        feed = None
        try:
            feed = self._feed_factory(self.spec)
            self._bridge.opened.emit(getattr(feed, "description", self.spec))
            self._loop(feed)
        except BodydeskError as exc:
            self._bridge.faulted.emit(exc.message)
        except Exception as exc:  # noqa: BLE001 - reported, never raised into the GUI
            log.error("calibration worker failed:\n%s", traceback.format_exc())
            self._bridge.faulted.emit(f"{type(exc).__name__}: {exc}")
        finally:
            if feed is not None:
                try:
                    feed.close()
                except Exception:  # noqa: BLE001
                    pass

    def _loop(self, feed) -> None:
        if getattr(feed, "live", False) and not self._options.detect.fast_check:
            # a live camera repeats every pose many times: reject board-less frames quickly
            # (findChessboardCorners' fast check) to keep the preview fluid
            self._options = replace(self._options,
                                    detect=replace(self._options.detect, fast_check=True))
        session = CalibrationSession(self._board, self._options)
        mode = "capture"
        maps = None
        seq = 0
        last_frame: StereoFrame | None = None
        last_det = None
        outlines: tuple[np.ndarray, ...] = ()
        while not self._stop.is_set():
            # commands first
            while True:
                try:
                    cmd = self._commands.get_nowait()
                except queue.Empty:
                    break
                kind = cmd[0]
                if kind in ("calibrate", "drop"):
                    if kind == "drop":
                        try:
                            session.drop(session.index_of(cmd[1]))
                        except KeyError:
                            pass
                    if self._solve(session):
                        mode, maps = "results", rectify_maps(session.solution.calibration)
                elif kind == "capture":
                    mode, maps = "capture", None
                elif kind == "reset":
                    session.reset()
                    mode, maps = "capture", None
                elif kind == "board":
                    session = CalibrationSession(cmd[1], self._options)
                    mode, maps, last_frame, outlines = "capture", None, None, ()
            if self._stop.is_set():
                break
            t0 = time.monotonic()
            frame = feed.read()
            if frame is None:
                time.sleep(0.05)
                continue
            gl, gr = to_gray(frame.left), to_gray(frame.right)
            if frame is last_frame and last_det is not None:
                dl, dr = last_det  # a held image: same pixels, same corners
            else:
                dl, dr = session.detect_pair(gl, gr)
            last_frame, last_det = frame, (dl, dr)
            cl, cr = session.coverage()
            if mode == "capture":
                v = session.judge(gl, gr, dl, dr, frame.name)
                cl, cr = session.coverage()
                if v.accepted or len(outlines) != session.n_views:
                    outlines = tuple(outer_corners(c.view.left.corners, c.view.left.ids,
                                                   session.board) for c in session.captured)
                upd = LiveUpdate(seq, frame.left, frame.right, frame.name, v, cl, cr,
                                 session.n_views, v.ready, tuple(session.problems()), v.hint,
                                 outlines=outlines, board=session.board)
            else:
                cal = session.solution.calibration
                rect, depth, note = self._results_view(cal, frame, dl, dr, maps, session.board)
                upd = LiveUpdate(seq, frame.left, frame.right, frame.name, None, cl, cr,
                                 session.n_views, True, (), "", rect, depth, note,
                                 board=session.board)
            seq += 1
            with self._lock:
                self._latest = upd
            self._bridge.updated.emit()
            dt = time.monotonic() - t0
            if self._interval > dt:
                self._stop.wait(self._interval - dt)

    def _solve(self, session: CalibrationSession) -> bool:
        try:
            sol = session.calibrate(progress=lambda f, m: self._bridge.progress.emit(float(f), m))
        except BodydeskError as exc:
            self._bridge.faulted.emit(exc.message)
            return False
        problems = tuple(check_solution(sol, session.options.accept))
        self._bridge.solved.emit(SolveOutcome(sol, problems, tuple(session.captured)))
        return True

    def _results_view(self, cal, frame: StereoFrame, dl, dr, maps, board):
        import cv2

        m1x, m1y, m2x, m2y = maps
        rl = cv2.remap(np.asarray(frame.left), m1x, m1y, cv2.INTER_LINEAR)
        rr = cv2.remap(np.asarray(frame.right), m2x, m2y, cv2.INTER_LINEAR)
        pair = np.hstack([rl, rr])
        pair.flags.writeable = False
        depth, note = None, ""
        if dl.found and dr.found:
            try:
                depth = depth_check(cal, StereoView(frame.name, dl, dr), board)
            except (ValueError, cv2.error) as exc:
                note = f"depth check failed: {exc}"
        else:
            note = "show the board to both cameras to check the depth"
        return pair, depth, note
