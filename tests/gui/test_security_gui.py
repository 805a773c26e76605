"""Shell actions are shown in the GUI: the gestures panel lists a shell binding as the program
it runs and says, beside the profile, that the profile may run programs."""

from __future__ import annotations

import pytest

from tracker.gestures import live
from tracker.gestures.foreground import StaticForeground
from tracker.gestures.inject import LogBackend

PLAIN = 'schema = 1\nname = "Plain"\ndefault = true\n[[bindings]]\ngesture = "swipe_left"\n' \
        'action = "key"\nkeys = "alt+tab"\n'
SHELL = 'schema = 1\nname = "Launcher"\nallow_shell = true\n[[bindings]]\n' \
        'gesture = "swipe_up"\naction = "shell"\nargv = ["xdg-open", "/tmp/notes.txt"]\n'


@pytest.fixture
def panel(qtbot, tmp_path):
    from app.gestures_panel import GesturesPanel

    d = tmp_path / "profiles"
    d.mkdir()
    (d / "a_plain.toml").write_text(PLAIN)
    (d / "b_launcher.toml").write_text(SHELL)
    p = GesturesPanel([str(d)], StaticForeground(None), backend_factory=lambda n: LogBackend(),
                      poll_ms=50)
    qtbot.addWidget(p)
    p.show()
    yield p
    p.close()
    live.disable()


def _row(panel, gesture):
    from tracker.gestures.options import GESTURE_NAMES

    return panel.table.item(list(GESTURE_NAMES).index(gesture), 3).text()


def test_a_profile_that_runs_programs_says_so(panel):
    from app.gestures_panel import SHELL_NOTE

    names = [panel.profile_box.itemText(i) for i in range(panel.profile_box.count())]
    plain = next(i for i, n in enumerate(names) if n.startswith("Plain"))
    launcher = next(i for i, n in enumerate(names) if n.startswith("Launcher"))
    # picking a profile in the box shows its bindings and whether it may run programs
    panel.profile_box.setCurrentIndex(plain)
    assert SHELL_NOTE not in panel.profile_label.text()
    assert _row(panel, "swipe_up") == "-"
    panel.profile_box.setCurrentIndex(launcher)
    assert panel.profile_label.text().endswith(SHELL_NOTE)
    assert _row(panel, "swipe_up") == "run xdg-open /tmp/notes.txt"
    panel.profile_box.setCurrentIndex(plain)
    assert SHELL_NOTE not in panel.profile_label.text()
    assert _row(panel, "swipe_left") == "key alt+tab"
