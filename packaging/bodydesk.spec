# PyInstaller spec for a one-folder Linux build: `make package` -> dist/bodydesk/bodydesk
# -*- mode: python -*-
from pathlib import Path

from PyInstaller.utils.hooks import collect_data_files, collect_dynamic_libs

root = Path(SPECPATH).resolve().parent
datas = [(str(root / "resources"), "resources")]
datas += collect_data_files("cv2", includes=["data/*.xml"])
datas += collect_data_files("open3d", includes=["resources/**"])
binaries = collect_dynamic_libs("open3d")

a = Analysis(
    [str(root / "packaging" / "launcher.py")],
    pathex=[str(root)],
    binaries=binaries,
    datas=datas,
    hiddenimports=[
        "tracker.commands.sources", "tracker.commands.record", "tracker.commands.synth",
        "tracker.commands.track", "tracker.commands.eval", "tracker.commands.bench",
        "tracker.commands.disparity", "tracker.commands.gestures", "tracker.commands.serve",
        "app.commands.calibrate", "app.main", "pyqtgraph.opengl", "OpenGL.platform.egl",
        "OpenGL.platform.glx",
        # pynput picks its backend at import time from the display; the build may run without
        # one, so its X11 backends are named here
        "pynput.keyboard._xorg", "pynput.mouse._xorg", "pynput._util.xorg",
        "pynput.keyboard._uinput", "pynput.mouse._dummy", "pynput.keyboard._dummy",
    ],
    # open3d 0.20 imports open3d.ml, plotly and dash (open3d.visualization.draw_plotly) at
    # import-time, so those stay in; the heavy optional stacks and test-only packages (scipy and
    # scikit-image come in through the test extras) are left out
    excludes=["torch", "tensorflow", "IPython", "jupyter", "sklearn", "pandas", "tkinter",
              "skimage", "scipy", "matplotlib", "pytest"],
    noarchive=False,
)
pyz = PYZ(a.pure)
exe = EXE(pyz, a.scripts, [], exclude_binaries=True, name="bodydesk", console=True,
          icon=str(root / "resources" / "icons" / "bodydesk.png"))
coll = COLLECT(exe, a.binaries, a.datas, strip=False, upx=False, name="bodydesk")
