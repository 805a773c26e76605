"""The interactive stereo calibration wizard (opened by ``bodydesk calibrate`` without image
arguments, or from the main window's menu)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from tracker.calibration import BoardSpec

from .wizard import CalibrationWizard


def open_wizard(parent=None, source_spec: str | None = None) -> CalibrationWizard:
    """Show the wizard as its own window (over ``parent``) and return it."""
    from PySide6 import QtCore

    w = CalibrationWizard(source_spec=source_spec, parent=parent)
    w.setWindowFlag(QtCore.Qt.WindowType.Window, True)
    w.setAttribute(QtCore.Qt.WidgetAttribute.WA_DeleteOnClose, True)
    w.show()
    return w


def run_wizard_app(source_spec: str | None = None, board: "BoardSpec | None" = None) -> int:
    """Run the wizard as a stand-alone application (``bodydesk calibrate``)."""
    from PySide6 import QtWidgets

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(["bodydesk calibrate"])
    w = CalibrationWizard(source_spec=source_spec, board=board)
    w.show()
    return int(app.exec())


__all__ = ["CalibrationWizard", "open_wizard", "run_wizard_app"]
