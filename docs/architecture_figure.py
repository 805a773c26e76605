"""Draws docs/architecture.svg, the picture in docs/architecture.md: python docs/architecture_figure.py"""
from pathlib import Path

W, H = 1240, 760
out = []
def box(x, y, w, h, title, lines=(), fill="#eef3fb", stroke="#3d5a80", mod=None):
    out.append(f'<rect x="{x}" y="{y}" width="{w}" height="{h}" rx="8" fill="{fill}" stroke="{stroke}" stroke-width="1.5"/>')
    out.append(f'<text x="{x + w/2}" y="{y + 19}" class="t">{title}</text>')
    for i, ln in enumerate(lines):
        out.append(f'<text x="{x + w/2}" y="{y + 37 + 15*i}" class="s">{ln}</text>')
    if mod:
        out.append(f'<text x="{x + w/2}" y="{y + h - 7}" class="m">{mod}</text>')
def arrow(x1, y1, x2, y2, label=None, dx=0, dy=-6, dash=False):
    d = ' stroke-dasharray="5,4"' if dash else ""
    out.append(f'<line x1="{x1}" y1="{y1}" x2="{x2}" y2="{y2}" class="a"{d} marker-end="url(#h)"/>')
    if label:
        out.append(f'<text x="{(x1+x2)/2 + dx}" y="{(y1+y2)/2 + dy}" class="l">{label}</text>')
def path(pts, label=None, at=None, dash=False):
    d = ' stroke-dasharray="5,4"' if dash else ""
    pts_s = " ".join(f"{x},{y}" for x, y in pts)
    out.append(f'<polyline points="{pts_s}" class="a"{d} marker-end="url(#h)"/>')
    if label:
        out.append(f'<text x="{at[0]}" y="{at[1]}" class="l">{label}</text>')
def band(y, h, label, fill):
    out.append(f'<rect x="10" y="{y}" width="{W-20}" height="{h}" rx="10" fill="{fill}" stroke="none"/>')
    out.append(f'<text x="22" y="{y + 18}" class="b">{label}</text>')

band(10, 142, "1  capture  (tracker/sources, tracker/synth, tracker/recording.py)", "#f4f6f8")
band(170, 250, "2  engine: tracker.pipeline.Tracker.process(frame) -> TrackResult  (no Qt; one thread)", "#f3f8f2")
band(430, 170, "3  gestures and actions  (tracker/gestures)", "#fbf5ee")
band(610, 140, "4  where it goes", "#f6f2f9")

# row 1
box(30, 36, 230, 95, "Cameras", ["camera:N (USB webcam, V4L2)", "stereo:L,R (two webcams)", "sbs:N, realsense (RGB-D)"], mod="sources/camera.py, realsense.py")
box(280, 36, 220, 95, "Files", ["recording folder (PNG + JSON)", "video:PATH", "path-checked, size-checked"], mod="sources/files.py, recording.py")
box(520, 36, 200, 95, "Synthetic studio", ["synthetic:SCENARIO", "exact ground truth", "rgbd / stereo / mono"], mod="tracker/synth")
box(800, 36, 400, 95, "Source.read() -> Frame", ["frozen: index, t, colour, depth | right", "arrays read-only; Calibration (K, D, R, T, Q)", "errors: DeviceError / InputError naming the device or file"], fill="#ffffff", mod="sources/base.py, types.py, calib.py")
for cx in (145, 390, 620):
    path([(cx, 131), (cx, 143), (770, 143), (770, 84), (800, 84)])

# row 2: pipeline
y = 205
box(30, y, 165, 110, "Depth", ["stereo: rectify, SGBM,", "disparity -> depth via Q", "RGB-D: registered", "mono: none"], mod="tracker/depth")
box(215, y, 165, 110, "Foreground", ["colour + depth", "background model,", "illumination gain"], mod="foreground.py")
box(400, y, 165, 110, "Bin image", ["HSI colour histogram", "bins at the working", "resolution (shared)"], mod="histogram.py, color.py")
box(585, y, 185, 110, "Find (only when lost)", ["face: Haar cascades", "hands: skin K-means", "on the foreground"], mod="face.py, skin.py, hands.py")
box(790, y, 185, 110, "Particle filters", ["head + two hands,", "HSI histograms,", "Bhattacharyya, depth"], mod="head.py, hands.py, particles.py")
box(995, y, 205, 110, "Body model (3D)", ["elbows, shoulders, torso", "bone-length constraints", "state: no_person ... tracking"], mod="body.py, target.py")
for x1, x2 in ((195, 215), (380, 400), (565, 585), (770, 790), (975, 995)):
    arrow(x1, y + 55, x2, y + 55)
path([(1000, 131), (1000, 160), (18, 160), (18, y + 55), (30, y + 55)], "Frame", (560, 156))
box(330, 345, 580, 60, "TrackResult (frozen)", ["frame_index, t, status, eight joints: uv (px), xyz (m, camera frame), confidence"], fill="#ffffff", mod=None)
arrow(1097, y + 110, 910, 375)

# row 3
box(30, 465, 270, 115, "GestureRecognizer", ["engagement (pose), strokes, raise,", "wave, spread/pinch/clap, pointer", "(One Euro filter); 3D xyz only"], mod="gestures/recognizer.py")
box(330, 465, 260, 115, "Profiles (TOML)", ["gesture -> key / text / move / click /", "scroll / pointer / lock / shell (argv,", "only with allow_shell = true)"], mod="gestures/profiles.py")
box(620, 465, 270, 115, "ActionDispatcher", ["picks the profile of the", "foreground window (X11 / EWMH)", "and performs the bound action"], mod="gestures/actions.py, foreground.py")
box(920, 465, 280, 115, "Input backends", ["pynput (X11), uinput (Wayland,", "console), log (dry run, tests)", "one interface, chosen by setting"], mod="gestures/inject/")
arrow(400, 405, 165, 465, "TrackResult", dx=-40, dy=0)
arrow(300, 522, 330, 522)
arrow(590, 522, 620, 522)
arrow(890, 522, 920, 522)

# row 4
box(30, 640, 270, 95, "bodydesk track -o out.jsonl", ["frame lines + gesture lines,", "flushed each frame", "(docs/output-contract.md)"], fill="#ffffff")
box(330, 640, 260, 95, "Event server", ["ws://127.0.0.1 only, token,", "4 kB messages; gestures, pose", "(docs/event-stream.md)"], fill="#ffffff", mod="gestures/server.py")
box(620, 640, 270, 95, "The window (app/)", ["worker.py: capture + engine threads,", "newest-frame slot, queued signals;", "panes repaint on a QTimer"], fill="#ffffff", mod="app/window.py, worker.py")
box(920, 640, 280, 95, "The desktop", ["keys, pointer, scroll, clicks", "in the focused application"], fill="#ffffff")
path([(330, 395), (20, 395), (20, 687), (30, 687)], dash=True)
arrow(165, 580, 460, 640, "GestureEvent", dx=30, dy=-4)
arrow(1060, 580, 1060, 640)
path([(860, 405), (860, 445), (905, 445), (905, 622), (755, 622), (755, 640)], "Update (GUI)", (840, 616), dash=True)

style = """<style>
 .t{font:bold 14px DejaVu Sans,Arial,sans-serif;text-anchor:middle;fill:#1d2d44}
 .s{font:12px DejaVu Sans,Arial,sans-serif;text-anchor:middle;fill:#24323f}
 .m{font:italic 10.5px DejaVu Sans Mono,monospace;text-anchor:middle;fill:#5c6b7a}
 .b{font:bold 13px DejaVu Sans,Arial,sans-serif;fill:#55606b}
 .l{font:italic 12px DejaVu Sans,Arial,sans-serif;text-anchor:middle;fill:#7a3e00}
 .a{stroke:#33414e;stroke-width:1.6;fill:none}
</style>"""
svg = (f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}">\n'
       '<defs><marker id="h" markerWidth="10" markerHeight="8" refX="9" refY="4" orient="auto">'
       '<path d="M0,0 L10,4 L0,8 z" fill="#33414e"/></marker></defs>\n' + style +
       f'\n<rect width="{W}" height="{H}" fill="#ffffff"/>\n' + "\n".join(out) + "\n</svg>\n")
(Path(__file__).resolve().parent / "architecture.svg").write_text(svg, encoding="utf-8")
