"""The gestures panel of the main window: engagement, the active profile, the mapping editor.

- a banner that shows the engagement state clearly (ENGAGED / NOT ENGAGED / LOCKED), why, and
  the progress towards engaging; a Lock toggle;
- the active profile and why it is active (foreground window, default), a Reload button, and
  any error of a profile file (the previous version stays in force);
- a table of every gesture: enable, sensitivity, the bound action; an editor to pick a gesture,
  pick an action and try it; Save writes the profile to the user's profiles folder;
- the pointer: on/off, the One Euro filter's parameters (applied live) and its measured lag.

The panel talks to the engine thread only through :mod:`tracker.gestures.live` (immutable
snapshots in, a command queue out); it polls at 5 Hz. With "Perform actions" on, the gestures
the engine recognises are carried out here through the chosen input backend.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from pathlib import Path
from typing import Callable

from PySide6 import QtCore, QtWidgets

from tracker.config import config_dir
from tracker.errors import BodydeskError, ConfigError
from tracker.gestures import live
from tracker.gestures.actions import ActionDispatcher
from tracker.gestures.foreground import ForegroundProvider, default_provider
from tracker.gestures.inject import LogBackend, open_backend
from tracker.gestures.inject.base import InputBackend
from tracker.gestures.options import GESTURE_NAMES, TWO_HAND_GESTURES, GestureOptions
from tracker.gestures.profiles import (ACTION_KINDS, ProfileManager, make_binding,
                                       profile_to_toml, with_binding)
from tracker.resources import resources_dir

log = logging.getLogger(__name__)

#: what the value field means for each action kind (placeholder text)
VALUE_HINTS = {
    "key": "keys, e.g. ctrl+shift+t", "text": "text to type", "move": "x, y (0..1) or dx dy px",
    "click": "left, right or middle", "scroll": "dy steps (negative: up)",
    "pointer": "on, off or toggle", "lock": "on, off or toggle",
    "shell": "program arg ... (needs allow_shell = true)",
}
_STYLES = {
    "engaged": "background:#2e7d32;color:white;font-weight:bold;font-size:16px;padding:6px;",
    "idle": "background:#616161;color:white;font-weight:bold;font-size:16px;padding:6px;",
    "locked": "background:#c62828;color:white;font-weight:bold;font-size:16px;padding:6px;",
}


#: shown after the profile line when the profile shown has ``allow_shell = true``
SHELL_NOTE = " Shell commands ON: this profile may run programs (allow_shell = true)."


def user_profiles_dir() -> Path:
    return config_dir() / "profiles"


def parse_value(kind: str, text: str) -> dict:
    """The editor's one value field -> the action's fields (validated by make_binding)."""
    text = text.strip()
    if kind == "key":
        return {"keys": text}
    if kind == "text":
        return {"text": text}
    if kind == "move":
        parts = text.replace(",", " ").split()
        nums = [float(p) for p in parts] if parts else []
        if len(nums) != 2:
            raise ConfigError("mapping editor: field 'value': a move needs two numbers")
        if all(0.0 <= v <= 1.0 for v in nums) and ("." in text or text in ("0 0", "1 1")):
            return {"x": nums[0], "y": nums[1]}
        return {"dx": nums[0], "dy": nums[1]}
    if kind == "click":
        return {"button": text or "left"}
    if kind == "scroll":
        try:
            return {"dy": int(text)}
        except ValueError:
            raise ConfigError("mapping editor: field 'value': scroll needs a whole number") from None
    if kind in ("pointer", "lock"):
        return {"mode": text or "toggle"}
    return {"argv": text.split()}


class GesturesPanel(QtWidgets.QWidget):
    """See the module documentation. All arguments are optional (the window calls ``cls()``)."""

    def __init__(self, profile_specs: list[str] | None = None,
                 foreground: ForegroundProvider | None = None,
                 backend_factory: Callable[[str], InputBackend] | None = None,
                 poll_ms: int = 200, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("gestures_panel")
        self.channel = live.enable()
        self._backend_factory = backend_factory or (
            lambda name: LogBackend() if name == "log" else open_backend(name))
        self._backends: dict[str, InputBackend] = {}
        self._seq = 0
        if foreground is None and profile_specs is None:
            foreground, self.foreground_note = default_provider()
        else:
            self.foreground_note = "foreground window given by the caller"
        self.foreground = foreground
        specs = profile_specs or self._default_specs()
        self.errors: list[str] = []
        self.profiles = ProfileManager(specs, foreground, on_error=self._profile_error)
        self._options = self._profile_options()
        self._build()
        self._refresh_profile()
        self._timer = QtCore.QTimer(self)
        self._timer.setInterval(poll_ms)
        self._timer.timeout.connect(self._poll)
        self._timer.start()
        self._send_options()  # the active profile's options, for the engine's recogniser
        ch = self.channel
        self.destroyed.connect(lambda *_: live.channel() is ch and live.disable())

    # ------------------------------------------------------------------ set-up
    @staticmethod
    def _default_specs() -> list[str]:
        specs = [str(resources_dir() / "profiles")]
        user = user_profiles_dir()
        if user.is_dir() and any(user.glob("*.toml")):
            specs.insert(0, str(user))
        return specs

    def _build(self) -> None:
        lay = QtWidgets.QVBoxLayout(self)
        self.banner = QtWidgets.QLabel("NOT ENGAGED")
        self.banner.setObjectName("engagement_banner")
        self.banner.setAlignment(QtCore.Qt.AlignmentFlag.AlignCenter)
        self.banner.setStyleSheet(_STYLES["idle"])
        lay.addWidget(self.banner)
        self.reason = QtWidgets.QLabel("waiting for the tracker")
        self.reason.setWordWrap(True)
        lay.addWidget(self.reason)
        row = QtWidgets.QHBoxLayout()
        self.progress = QtWidgets.QProgressBar()
        self.progress.setRange(0, 100)
        self.progress.setFormat("engaging %p%")
        row.addWidget(self.progress, 1)
        self.lock_button = QtWidgets.QPushButton("Lock")
        self.lock_button.setCheckable(True)
        self.lock_button.setToolTip("While locked nothing fires, whatever you do")
        self.lock_button.toggled.connect(self._lock_toggled)
        row.addWidget(self.lock_button)
        lay.addLayout(row)

        prof = QtWidgets.QGroupBox("Profile")
        pl = QtWidgets.QVBoxLayout(prof)
        self.profile_label = QtWidgets.QLabel()
        self.profile_label.setWordWrap(True)
        pl.addWidget(self.profile_label)
        prow = QtWidgets.QHBoxLayout()
        self.profile_box = QtWidgets.QComboBox()
        self.profile_box.setToolTip("The profile being edited")
        # picking another profile shows its bindings (and whether it may run programs)
        self.profile_box.currentIndexChanged.connect(lambda _i: self._fill_table())
        prow.addWidget(self.profile_box, 1)
        self.reload_button = QtWidgets.QPushButton("Reload")
        self.reload_button.clicked.connect(self._reload)
        prow.addWidget(self.reload_button)
        self.save_button = QtWidgets.QPushButton("Save")
        self.save_button.setToolTip(f"Save the edited profile into {user_profiles_dir()}")
        self.save_button.clicked.connect(self.save)
        prow.addWidget(self.save_button)
        pl.addLayout(prow)
        self.error_label = QtWidgets.QLabel()
        self.error_label.setWordWrap(True)
        self.error_label.setStyleSheet("color:#c62828;")
        pl.addWidget(self.error_label)
        lay.addWidget(prof)

        self.table = QtWidgets.QTableWidget(len(GESTURE_NAMES), 4)
        self.table.setHorizontalHeaderLabels(["On", "Gesture", "Sensitivity", "Action"])
        self.table.verticalHeader().setVisible(False)
        self.table.horizontalHeader().setStretchLastSection(True)
        self._spins: dict[str, QtWidgets.QDoubleSpinBox] = {}
        for r, g in enumerate(GESTURE_NAMES):
            on = QtWidgets.QTableWidgetItem()
            on.setFlags(QtCore.Qt.ItemFlag.ItemIsUserCheckable | QtCore.Qt.ItemFlag.ItemIsEnabled)
            on.setCheckState(QtCore.Qt.CheckState.Checked)
            self.table.setItem(r, 0, on)
            name = QtWidgets.QTableWidgetItem(g)
            name.setFlags(QtCore.Qt.ItemFlag.ItemIsEnabled | QtCore.Qt.ItemFlag.ItemIsSelectable)
            self.table.setItem(r, 1, name)
            spin = QtWidgets.QDoubleSpinBox()
            spin.setRange(0.5, 3.0)
            spin.setSingleStep(0.1)
            spin.setValue(1.0)
            spin.setToolTip("2.0 = half the distance needed")
            spin.valueChanged.connect(self._options_edited)
            self._spins[g] = spin
            self.table.setCellWidget(r, 2, spin)
            act = QtWidgets.QTableWidgetItem("")
            act.setFlags(QtCore.Qt.ItemFlag.ItemIsEnabled | QtCore.Qt.ItemFlag.ItemIsSelectable)
            self.table.setItem(r, 3, act)
        hh = self.table.horizontalHeader()
        for c in (0, 1, 2):
            hh.setSectionResizeMode(c, QtWidgets.QHeaderView.ResizeMode.ResizeToContents)
        self.table.itemChanged.connect(self._table_item_changed)
        self.table.cellClicked.connect(lambda r, _c: self.gesture_box.setCurrentIndex(r))
        lay.addWidget(self.table, 1)

        ed = QtWidgets.QGroupBox("Map a gesture")
        el = QtWidgets.QGridLayout(ed)
        self.gesture_box = QtWidgets.QComboBox()
        self.gesture_box.addItems(list(GESTURE_NAMES))
        self.gesture_box.currentTextChanged.connect(self._gesture_picked)
        self.hand_box = QtWidgets.QComboBox()
        self.action_box = QtWidgets.QComboBox()
        self.action_box.addItems(list(ACTION_KINDS))
        self.action_box.currentTextChanged.connect(
            lambda k: self.value_edit.setPlaceholderText(VALUE_HINTS.get(k, "")))
        self.value_edit = QtWidgets.QLineEdit()
        self.value_edit.setPlaceholderText(VALUE_HINTS["key"])
        self.set_button = QtWidgets.QPushButton("Set")
        self.set_button.clicked.connect(self.apply_editor)
        self.try_button = QtWidgets.QPushButton("Try it")
        self.try_button.setToolTip("Perform the action now through the chosen backend")
        self.try_button.clicked.connect(self.try_editor)
        el.addWidget(QtWidgets.QLabel("gesture"), 0, 0)
        el.addWidget(self.gesture_box, 0, 1)
        el.addWidget(QtWidgets.QLabel("hand"), 0, 2)
        el.addWidget(self.hand_box, 0, 3)
        el.addWidget(QtWidgets.QLabel("action"), 1, 0)
        el.addWidget(self.action_box, 1, 1)
        el.addWidget(self.value_edit, 1, 2, 1, 2)
        el.addWidget(self.set_button, 2, 2)
        el.addWidget(self.try_button, 2, 3)
        self.editor_status = QtWidgets.QLabel()
        self.editor_status.setWordWrap(True)
        el.addWidget(self.editor_status, 3, 0, 1, 4)
        lay.addWidget(ed)

        pg = QtWidgets.QGroupBox("Pointer and actions")
        gl = QtWidgets.QGridLayout(pg)
        self.pointer_check = QtWidgets.QCheckBox("Pointer mode")
        self.pointer_check.toggled.connect(lambda on: self.channel.send("pointer", on))
        self.min_cutoff = QtWidgets.QDoubleSpinBox()
        self.min_cutoff.setRange(0.05, 10.0)
        self.min_cutoff.setSingleStep(0.1)
        self.min_cutoff.setPrefix("min cutoff ")
        self.min_cutoff.setSuffix(" Hz")
        self.beta = QtWidgets.QDoubleSpinBox()
        self.beta.setRange(0.0, 20.0)
        self.beta.setSingleStep(0.1)
        self.beta.setPrefix("beta ")
        self.min_cutoff.setValue(self._options.pointer_filter.min_cutoff)
        self.beta.setValue(self._options.pointer_filter.beta)
        self.min_cutoff.valueChanged.connect(self._options_edited)
        self.beta.valueChanged.connect(self._options_edited)
        self.pointer_label = QtWidgets.QLabel("pointer off")
        self.perform_check = QtWidgets.QCheckBox("Perform actions")
        self.perform_check.setToolTip("Carry out the recognised gestures' actions on this desktop")
        self.backend_box = QtWidgets.QComboBox()
        self.backend_box.addItems(["log", "pynput", "uinput"])
        self.backend_box.setToolTip("log: only list what would be done")
        gl.addWidget(self.pointer_check, 0, 0)
        gl.addWidget(self.min_cutoff, 0, 1)
        gl.addWidget(self.beta, 0, 2)
        gl.addWidget(self.pointer_label, 1, 0, 1, 3)
        gl.addWidget(self.perform_check, 2, 0)
        gl.addWidget(self.backend_box, 2, 1)
        self.action_log = QtWidgets.QListWidget()
        self.action_log.setMaximumHeight(90)
        gl.addWidget(self.action_log, 3, 0, 1, 3)
        lay.addWidget(pg)
        self._gesture_picked(self.gesture_box.currentText())

    # ------------------------------------------------------------------ profiles
    def _profile_error(self, msg: str) -> None:
        self.errors.append(msg)
        if hasattr(self, "error_label"):
            self.error_label.setText(msg)

    def _profile_options(self) -> GestureOptions:
        return self.profiles.active.gesture_options(GestureOptions())

    @property
    def edited(self):
        """The profile being edited (the one picked in the box)."""
        i = max(0, self.profile_box.currentIndex()) if hasattr(self, "profile_box") else 0
        return self.profiles.profiles[min(i, len(self.profiles.profiles) - 1)]

    def _refresh_profile(self) -> None:
        pm = self.profiles
        self.profile_label.setText(f"Active: {pm.reason}. ({self.foreground_note})")
        cur = self.profile_box.currentIndex()
        self.profile_box.blockSignals(True)
        self.profile_box.clear()
        for p in pm.profiles:
            self.profile_box.addItem(f"{p.name} ({p.path.name})")
        active = pm.profiles.index(pm.active) if pm.active in pm.profiles else 0
        self.profile_box.setCurrentIndex(cur if cur >= 0 else active)
        self.profile_box.blockSignals(False)
        self._fill_table()

    def _fill_table(self) -> None:
        prof = self.edited
        opts = self._options
        self.table.blockSignals(True)
        for r, g in enumerate(GESTURE_NAMES):
            binds = [b for b in prof.bindings if b.gesture == g]
            text = "; ".join((f"{b.hand}: " if b.hand != "any" else "") + b.action.describe()
                             for b in binds) or "-"
            self.table.item(r, 3).setText(text)
            self.table.item(r, 0).setCheckState(QtCore.Qt.CheckState.Unchecked if g in
                                                opts.disabled else QtCore.Qt.CheckState.Checked)
            spin = self._spins[g]
            spin.blockSignals(True)
            spin.setValue(opts.gain(g))
            spin.blockSignals(False)
        self.table.blockSignals(False)
        # shell actions run programs: say so next to the profile whenever the shown one may
        base = self.profile_label.text().split(SHELL_NOTE)[0]
        self.profile_label.setText(base + (SHELL_NOTE if prof.allow_shell else ""))

    def _reload(self) -> None:
        self.profiles.poll(force=True)
        self.error_label.setText(self.profiles.errors[-1] if self.profiles.errors else "")
        self._options = self._profile_options()
        self._send_options()
        self._refresh_profile()

    def save(self) -> Path:
        """Write the edited profile (with the table's enable/sensitivity) to the user's folder."""
        prof = self.edited
        opts = dict(prof.options)
        disabled = sorted(self._options.disabled)
        sens = {g: v for g, v in self._options.sensitivity.items() if abs(v - 1.0) > 1e-9}
        opts.pop("disabled", None)
        opts.pop("sensitivity", None)
        if disabled:
            opts["disabled"] = disabled
        if sens:
            opts["sensitivity"] = sens
        pointer = dict(prof.pointer, min_cutoff=self.min_cutoff.value(), beta=self.beta.value())
        prof = replace(prof, options=opts, pointer=pointer)
        out = user_profiles_dir() / prof.path.name
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(".toml.tmp")
        tmp.write_text(profile_to_toml(prof), encoding="utf-8")
        tmp.replace(out)
        self.editor_status.setText(f"saved {out}")
        return out

    # ------------------------------------------------------------------ editor
    def _gesture_picked(self, g: str) -> None:
        self.hand_box.clear()
        self.hand_box.addItems(["both", "any"] if g in TWO_HAND_GESTURES
                               else ["any", "left", "right"])
        b = self.edited.lookup(g, "right" if g not in TWO_HAND_GESTURES else "both")
        if b is not None:
            self.action_box.setCurrentText(b.action.kind)

    def _editor_binding(self):
        g, kind = self.gesture_box.currentText(), self.action_box.currentText()
        fields = parse_value(kind, self.value_edit.text())
        return make_binding(g, kind, fields, self.hand_box.currentText(),
                            allow_shell=self.edited.allow_shell)

    def apply_editor(self) -> bool:
        """Bind the editor's gesture to its action in the edited profile (in memory)."""
        try:
            b = self._editor_binding()
        except (ConfigError, ValueError) as exc:
            self.editor_status.setText(getattr(exc, "message", str(exc)))
            self.editor_status.setStyleSheet("color:#c62828;")
            return False
        i = self.profiles.profiles.index(self.edited)
        new = with_binding(self.edited, b)
        was_active = self.profiles.active is self.profiles.profiles[i]
        self.profiles.profiles[i] = new
        if was_active:
            self.profiles.active = new
        self.editor_status.setStyleSheet("")
        self.editor_status.setText(f"{b.gesture} ({b.hand}) -> {b.action.describe()}")
        self._fill_table()
        return True

    def backend(self) -> InputBackend:
        name = self.backend_box.currentText()
        if name not in self._backends:
            self._backends[name] = self._backend_factory(name)
        return self._backends[name]

    def try_editor(self) -> str:
        """Perform the editor's action once, now ("try it")."""
        try:
            b = self._editor_binding()
            desc = ActionDispatcher(self.backend(), self.edited).perform(b.action)
        except (BodydeskError, ValueError, PermissionError) as exc:
            msg = getattr(exc, "message", str(exc))
            self.editor_status.setStyleSheet("color:#c62828;")
            self.editor_status.setText(msg)
            return msg
        self.editor_status.setStyleSheet("")
        self.editor_status.setText(f"tried: {desc} (backend {self.backend_box.currentText()})")
        return desc

    # ------------------------------------------------------------------ options
    def _table_item_changed(self, item: QtWidgets.QTableWidgetItem) -> None:
        if item.column() == 0:
            self._options_edited()

    def _options_edited(self, *_args) -> None:
        disabled = frozenset(g for r, g in enumerate(GESTURE_NAMES)
                             if self.table.item(r, 0).checkState() != QtCore.Qt.CheckState.Checked)
        sens = {g: round(s.value(), 3) for g, s in self._spins.items() if abs(s.value() - 1) > 1e-9}
        pf = replace(self._options.pointer_filter, min_cutoff=self.min_cutoff.value(),
                     beta=self.beta.value())
        self._options = replace(self._options, disabled=disabled, sensitivity=sens,
                                pointer_filter=pf)
        self._send_options()

    def _send_options(self) -> None:
        self.channel.send("options", self._options)

    def _lock_toggled(self, on: bool) -> None:
        self.lock_button.setText("Unlock" if on else "Lock")
        self.channel.send("lock", on)

    # ------------------------------------------------------------------ live
    def _poll(self) -> None:
        if self.profiles.poll():
            self._options = self._profile_options()
            self._send_options()
            self._refresh_profile()
        if self.profiles.errors and self.error_label.text() != self.profiles.errors[-1]:
            self.error_label.setText(self.profiles.errors[-1])
        st = self.channel.latest()
        if st is not None:
            self.show_engagement(st.engagement)
            p = st.pointer
            if p.active and p.x is not None:
                self.pointer_label.setText(
                    f"pointer ({p.hand} hand) at {p.x:.2f}, {p.y:.2f}"
                    f"{'' if p.in_box else ' (hand outside the box)'}; filter lag "
                    f"{p.latency_ms:.0f} ms; dwell {int(100 * p.dwell_progress)}%")
            elif p.active:
                self.pointer_label.setText("pointer on: no hand in view")
            else:
                self.pointer_label.setText("pointer off")
        self._seq, events = self.channel.events_since(self._seq)
        if events and self.perform_check.isChecked():
            try:
                done = ActionDispatcher(self.backend(), self.profiles).handle(events)
            except BodydeskError as exc:
                self.action_log.addItem(exc.message)
                self.perform_check.setChecked(False)
                return
            for d in done:
                self.action_log.addItem(f"{d.event.name} ({d.event.hand}) -> {d.description}"
                                        + (f" FAILED: {d.error}" if d.error else ""))
            while self.action_log.count() > 50:
                self.action_log.takeItem(0)
            self.action_log.scrollToBottom()

    def show_engagement(self, e) -> None:
        if e.locked:
            self.banner.setText("LOCKED")
            self.banner.setStyleSheet(_STYLES["locked"])
        elif e.engaged:
            self.banner.setText("ENGAGED")
            self.banner.setStyleSheet(_STYLES["engaged"])
        else:
            self.banner.setText("NOT ENGAGED")
            self.banner.setStyleSheet(_STYLES["idle"])
        self.reason.setText(e.reason)
        self.progress.setValue(int(round(100 * e.progress)))

    def closeEvent(self, ev) -> None:  # noqa: N802 - Qt
        self._timer.stop()
        for b in self._backends.values():
            try:
                b.close()
            except Exception:  # noqa: BLE001
                log.exception("closing the input backend")
        if self.foreground is not None:
            self.foreground.close()
        super().closeEvent(ev)
