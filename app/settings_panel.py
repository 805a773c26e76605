"""A settings panel generated from the engine's frozen options dataclass.

Every number and switch in ``TrackerOptions`` (and its nested stage options) gets a spin box or a
check box, grouped by stage. An edit builds a new options object with ``dataclasses.replace``
(which runs the dataclass's own validation) and, when it is valid, emits ``changed(options)``
after a short debounce; the window sends it to the engine through the worker's command queue, so
it takes effect on the next frame. Invalid values are shown in red with the validation message
and never reach the engine.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import Any

from PySide6 import QtCore, QtWidgets

#: Words that put a field in the panel's "main" group at the top (particle counts, noise, thresholds).
PROMINENT = ("particle", "noise", "threshold", "margin", "sigma", "bins")
#: Width of a number editor (pixels).
EDITOR_WIDTH = 84
#: How long after the last edit the new options are sent (ms).
DEBOUNCE_MS = 250


def options_to_dict(options: Any) -> Any:
    """A JSON-able dict of a (nested) options dataclass."""
    if dataclasses.is_dataclass(options) and not isinstance(options, type):
        return {f.name: options_to_dict(getattr(options, f.name))
                for f in dataclasses.fields(options)}
    if isinstance(options, enum.Enum):
        return options.value
    if isinstance(options, tuple):
        return [options_to_dict(v) for v in options]
    return options


def options_from_dict(default: Any, data: Any) -> Any:
    """Apply saved values onto ``default``; keys or types that no longer fit are ignored."""
    if not (dataclasses.is_dataclass(default) and isinstance(data, dict)):
        return default
    changes = {}
    for f in dataclasses.fields(default):
        if f.name not in data:
            continue
        cur, new = getattr(default, f.name), data[f.name]
        if dataclasses.is_dataclass(cur):
            changes[f.name] = options_from_dict(cur, new)
        elif isinstance(cur, bool):
            if isinstance(new, bool):
                changes[f.name] = new
        elif isinstance(cur, int) and not isinstance(cur, enum.Enum):
            if isinstance(new, int) and not isinstance(new, bool):
                changes[f.name] = new
        elif isinstance(cur, float):
            if isinstance(new, (int, float)) and not isinstance(new, bool) and math.isfinite(new):
                changes[f.name] = float(new)
        elif isinstance(cur, str) and not isinstance(cur, enum.Enum):
            if isinstance(new, str):
                changes[f.name] = new
    try:
        return dataclasses.replace(default, **changes)
    except Exception:  # noqa: BLE001 - saved values that no longer validate
        return default


def replace_path(options: Any, path: tuple[str, ...], value: Any) -> Any:
    """``options`` with the field at ``path`` (names through nested dataclasses) set to ``value``."""
    if len(path) == 1:
        return dataclasses.replace(options, **{path[0]: value})
    child = getattr(options, path[0])
    return dataclasses.replace(options, **{path[0]: replace_path(child, path[1:], value)})


def get_path(options: Any, path: tuple[str, ...]) -> Any:
    for p in path:
        options = getattr(options, p)
    return options


def _label(name: str) -> str:
    return name.replace("_", " ")


class SettingsPanel(QtWidgets.QWidget):
    """Editors for every numeric / boolean field of an options dataclass."""

    changed = QtCore.Signal(object)

    def __init__(self, options: Any, default: Any | None = None,
                 parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self._options = options
        self._default = default if default is not None else options
        self.editors: dict[tuple[str, ...], QtWidgets.QWidget] = {}
        self._twins: dict[tuple[str, ...], list[QtWidgets.QWidget]] = {}
        outer = QtWidgets.QVBoxLayout(self)
        outer.setContentsMargins(2, 2, 2, 2)
        self.error = QtWidgets.QLabel()
        self.error.setStyleSheet("color: #e04040;")
        self.error.setWordWrap(True)
        self.error.hide()
        outer.addWidget(self.error)
        scroll = QtWidgets.QScrollArea()
        scroll.setWidgetResizable(True)
        scroll.setHorizontalScrollBarPolicy(QtCore.Qt.ScrollBarPolicy.ScrollBarAsNeeded)
        scroll.setMinimumWidth(160)
        outer.addWidget(scroll, 1)
        inner = QtWidgets.QWidget()
        self._form_layout = QtWidgets.QVBoxLayout(inner)
        scroll.setWidget(inner)
        buttons = QtWidgets.QHBoxLayout()
        self.reset_button = QtWidgets.QPushButton("Defaults")
        self.reset_button.setToolTip("Restore the engine's default settings")
        self.reset_button.clicked.connect(self.restore_defaults)
        buttons.addStretch(1)
        buttons.addWidget(self.reset_button)
        outer.addLayout(buttons)
        self._timer = QtCore.QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.setInterval(DEBOUNCE_MS)
        self._timer.timeout.connect(self._emit_changed)
        self._pending: Any = None
        self._build(options)

    @property
    def options(self) -> Any:
        return self._options

    # ------------------------------------------------------------------ building
    def _build(self, options: Any) -> None:
        main = QtWidgets.QGroupBox("main")
        main_form = self._new_form(main)
        self._form_layout.addWidget(main)
        self._add_fields(options, (), main_form, main_form)
        if main_form.rowCount() == 0:
            main.hide()
        self._form_layout.addStretch(1)

    @staticmethod
    def _new_form(box: QtWidgets.QWidget) -> QtWidgets.QFormLayout:
        form = QtWidgets.QFormLayout(box)
        form.setRowWrapPolicy(QtWidgets.QFormLayout.RowWrapPolicy.DontWrapRows)
        form.setFieldGrowthPolicy(QtWidgets.QFormLayout.FieldGrowthPolicy.FieldsStayAtSizeHint)
        form.setLabelAlignment(QtCore.Qt.AlignmentFlag.AlignLeft)
        return form

    def _add_fields(self, obj: Any, prefix: tuple[str, ...], form: QtWidgets.QFormLayout,
                    main_form: QtWidgets.QFormLayout) -> None:
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            path = prefix + (f.name,)
            if dataclasses.is_dataclass(value):
                box = QtWidgets.QGroupBox(_label(f.name))
                sub = self._new_form(box)
                self._add_fields(value, path, sub, main_form)
                if sub.rowCount():
                    self._form_layout.addWidget(box)
                continue
            editor = self._editor_for(value, path)
            if editor is None:
                continue
            self.editors[path] = editor
            doc = f.metadata.get("doc") if f.metadata else None
            if doc:
                editor.setToolTip(str(doc))
            label = _label(f.name)
            if any(w in f.name for w in PROMINENT) and form is not main_form:
                # the prominent ones appear in "main" as well, named with their stage
                twin = self._editor_for(value, path)
                if twin is not None:
                    self._twins.setdefault(path, []).append(twin)
                    main_form.addRow(f"{_label(prefix[-1])}: {label}", twin)
            form.addRow(label, editor)

    def _editor_for(self, value: Any, path: tuple[str, ...]) -> QtWidgets.QWidget | None:
        if isinstance(value, enum.Enum):
            return None
        if isinstance(value, bool):
            w = QtWidgets.QCheckBox()
            w.setChecked(value)
            w.toggled.connect(lambda v, p=path: self._edited(p, bool(v)))
            return w
        if isinstance(value, int):
            w = QtWidgets.QSpinBox()
            w.setRange(-1_000_000, 1_000_000)
            w.setValue(value)
            w.setKeyboardTracking(False)
            w.setMaximumWidth(EDITOR_WIDTH)
            w.valueChanged.connect(lambda v, p=path: self._edited(p, int(v)))
            return w
        if isinstance(value, float) and math.isfinite(value):
            w = QtWidgets.QDoubleSpinBox()
            mag = abs(value) if value else 1.0
            decimals = max(2, min(6, 2 - int(math.floor(math.log10(mag))) + 1))
            w.setDecimals(decimals)
            w.setRange(-1e6, 1e6)
            w.setSingleStep(10 ** math.floor(math.log10(mag)) / 2 if value else 0.1)
            w.setValue(value)
            w.setKeyboardTracking(False)
            w.setMaximumWidth(EDITOR_WIDTH)
            w.valueChanged.connect(lambda v, p=path: self._edited(p, float(v)))
            return w
        return None

    # ------------------------------------------------------------------ editing
    def set_value(self, path: tuple[str, ...], value: Any) -> None:
        """Set one field as if the user had edited it (the change is debounced)."""
        self._edited(path, value)

    def _edited(self, path: tuple[str, ...], value: Any) -> None:
        base = self._pending if self._pending is not None else self._options
        try:
            new = replace_path(base, path, value)
        except Exception as exc:  # noqa: BLE001 - the options' own validation
            msg = getattr(exc, "message", None) or str(exc)
            self.error.setText(f"{'.'.join(path)}: {msg}")
            self.error.show()
            return
        self.error.hide()
        self._pending = new
        self._sync_editors(new)
        self._timer.start()

    def _sync_editors(self, options: Any) -> None:
        for path in list(self.editors):
            widgets = [self.editors[path], *self._twins.get(path, [])]
            v = get_path(options, path)
            for w in widgets:
                w.blockSignals(True)
                if isinstance(w, QtWidgets.QCheckBox):
                    w.setChecked(bool(v))
                elif isinstance(w, (QtWidgets.QSpinBox, QtWidgets.QDoubleSpinBox)):
                    if w.value() != v:
                        w.setValue(v)
                w.blockSignals(False)

    def _emit_changed(self) -> None:
        if self._pending is None:
            return
        self._options, self._pending = self._pending, None
        self.changed.emit(self._options)

    def flush(self) -> None:
        """Send a pending edit now (instead of after the debounce)."""
        if self._timer.isActive():
            self._timer.stop()
        self._emit_changed()

    def restore_defaults(self) -> None:
        self._pending = self._default
        self._sync_editors(self._default)
        self._timer.start()
