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
    ],
    excludes=["torch", "tensorflow", "matplotlib", "IPython", "jupyter", "dash", "plotly",
              "open3d.ml", "sklearn", "pandas", "tkinter"],
    noarchive=False,
)
pyz = PYZ(a.pure)
exe = EXE(pyz, a.scripts, [], exclude_binaries=True, name="bodydesk", console=True,
          icon=str(root / "resources" / "icons" / "bodydesk.png"))
coll = COLLECT(exe, a.binaries, a.datas, strip=False, upx=False, name="bodydesk")
