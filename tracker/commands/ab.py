"""``bodydesk bench accuracy|speed --against REV``: the same bench with the code of another git
revision, in the same command, so that a before/after is reproducible by anyone.

REV is exported with ``git archive`` into a temporary folder (the user's working tree is never
touched) and run in a subprocess of the same Python with ``PYTHONPATH`` pointing at the export;
the current code (the checkout's working tree) runs in a subprocess the same way. Both print
their machine-readable rows (``--json``) and this module parses and compares them:

- accuracy: one table per seed (and the mean over seeds with ``--seeds``): for each scenario and
  target the rate, mean pixel error and median 3D error of REV, of the current code and the
  difference, plus acquisition and phantom heads, and a summary line. Renders are shared through
  ``--cache`` when the studio's renderer (``tracker/synth``, ``resources/faces``) is the same in
  both trees; otherwise REV renders its own scenes and the output says so.
- speed: old and new runs alternate (old, new, old, new, ...), each in its own process, so
  imports and OpenCV's threads never mix; per-stage medians over the rounds, end-to-end frames
  per second with the ratio new/old, and the load average during every run.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Mapping, Sequence

import numpy as np

from ..errors import InputError

#: targets of the accuracy table (boxed joints have a rate; elbows only 3D)
TARGETS = ("head", "left_hand", "right_hand", "left_elbow", "right_elbow")
#: what renders the studio's scenes: when these differ, the two trees render separately
RENDERER_PATHS = ("tracker/synth", ":(exclude)tracker/synth/bench.py", "resources/faces")
#: marks the child's own refusal (it imported another tree than the one it was given)
_BOOT_TAG = "bodydesk-ab:"
#: run ``bodydesk ARGS`` from the tree given as the first argument, and refuse to run if Python
#: imported ``tracker`` from anywhere else (an editable install or the working folder winning)
_BOOT = (
    "import os, runpy, sys\n"
    "tree = os.path.realpath(sys.argv.pop(1))\n"
    "import tracker\n"
    "where = os.path.realpath(tracker.__file__)\n"
    "if not where.startswith(tree + os.sep):\n"
    f"    sys.exit('{_BOOT_TAG} tracker was imported from ' + where + ', not from ' + tree)\n"
    "sys.argv[0] = 'bodydesk'\n"
    "runpy.run_module('app', run_name='__main__', alter_sys=True)\n"
)


# ------------------------------------------------------------------------------ git
def project_root() -> Path:
    """The checkout this bodydesk runs from (the folder holding ``tracker/``)."""
    return Path(__file__).resolve().parents[2]


def _git(root: Path, *args: str, text: bool = True) -> subprocess.CompletedProcess:
    if shutil.which("git") is None:
        raise InputError("--against needs git, which is not installed here; install git "
                         "(e.g. apt-get install git)")
    return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=text)


def resolve(root: Path, rev: str) -> str:
    """The full commit id of ``rev`` in the checkout ``root`` (InputError when ``root`` is not a
    git checkout or ``rev`` names no commit there)."""
    top = _git(root, "rev-parse", "--show-toplevel")
    if top.returncode != 0:
        raise InputError(f"{root}: not a git checkout, so --against {rev} has nothing to "
                         f"compare with; run bodydesk from a git clone of the project (or "
                         f"give --repo DIR)")
    res = _git(root, "rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}")
    if res.returncode != 0 or not res.stdout.strip():
        raise InputError(f"--against {rev}: no such revision in {root}; give a commit, branch "
                         f"or tag that 'git log' shows, e.g. --against main")
    return res.stdout.strip()


@contextmanager
def exported(root: Path, sha: str) -> Iterator[Path]:
    """The tree of commit ``sha`` in a temporary folder (``git archive``), removed afterwards."""
    res = _git(root, "archive", "--format=tar", sha, text=False)
    if res.returncode != 0:
        raise InputError(f"--against {sha[:9]}: git archive failed in {root}: "
                         f"{res.stderr.decode(errors='replace').strip()}")
    with tempfile.TemporaryDirectory(prefix=f"bodydesk-{sha[:9]}-") as tmp:
        with tarfile.open(fileobj=io.BytesIO(res.stdout)) as tar:
            if hasattr(tarfile, "data_filter"):  # Python >= 3.11.4: refuse odd members
                tar.extractall(tmp, filter="data")
            else:  # pragma: no cover - older 3.11: git archive's own tree, trusted
                tar.extractall(tmp)
        if not all((Path(tmp) / f).is_file() for f in ("tracker/__init__.py", "app/__main__.py")):
            raise InputError(f"--against {sha[:9]}: that revision has no tracker/__init__.py and "
                             f"app/__main__.py, so it is not a bodydesk revision whose bench can "
                             f"run; choose another")
        yield Path(tmp)


def same_renderer(root: Path, sha: str) -> bool:
    """Whether the studio's renderer of commit ``sha`` is the working tree's (byte for byte)."""
    res = _git(root, "diff", "--quiet", sha, "--", *RENDERER_PATHS)
    return res.returncode == 0


# ------------------------------------------------------------------------------ children
@dataclass(frozen=True)
class Tree:
    """Code to run: a folder put first on PYTHONPATH, and how the output names it."""

    name: str  # "REV abc1234" / "current"
    path: Path


@dataclass(frozen=True)
class ChildRun:
    returncode: int
    stdout: str
    stderr: str
    seconds: float
    load: float  # mean 1-minute load average sampled during the run


def run_child(tree: Tree, argv: Sequence[str], progress: str = "") -> ChildRun:
    """``bodydesk ARGV`` with the code of ``tree`` in a subprocess of this Python (working folder
    = the tree, so that nothing else is importable first); the load average is sampled while it
    runs; lines starting with ``==`` are echoed to stderr as progress."""
    env = dict(os.environ, PYTHONPATH=str(tree.path))
    loads = []
    t0 = time.perf_counter()
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        p = subprocess.Popen([sys.executable, "-c", _BOOT, str(tree.path), *argv],
                             cwd=tree.path, env=env, stdout=out, stderr=err, text=True)
        pos = 0

        def echo() -> int:  # the child's new "== ..." lines, as progress on stderr
            out.seek(pos)
            chunk = out.read()
            done = chunk.rfind("\n") + 1
            for line in chunk[:done].splitlines():
                if line.startswith("== ") and not line.startswith("== summary"):
                    print(f"  [{progress}] {line[3:]}", file=sys.stderr, flush=True)
            out.seek(0, 2)
            return pos + len(chunk[:done].encode())

        try:
            while True:
                try:
                    p.wait(timeout=0.5)
                    break
                except subprocess.TimeoutExpired:
                    pass
                if hasattr(os, "getloadavg"):
                    loads.append(os.getloadavg()[0])
                if progress:
                    pos = echo()
            if progress:
                echo()
        finally:
            if p.poll() is None:  # interrupted: do not leave the child running
                p.kill()
                p.wait()
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read(), err.read()
    if not loads and hasattr(os, "getloadavg"):
        loads.append(os.getloadavg()[0])
    return ChildRun(p.returncode, stdout, stderr, time.perf_counter() - t0,
                    float(np.mean(loads)) if loads else float("nan"))


def _child_error(tree: Tree, what: str, run: ChildRun) -> InputError:
    """The InputError for a child that failed: an option its bench lacks, the wrong tree
    imported, or its own error line."""
    lines = [ln for ln in run.stderr.strip().splitlines() if ln.strip()]
    last = lines[-1] if lines else f"exit code {run.returncode}, nothing on stderr"
    if _BOOT_TAG in run.stderr:
        return InputError(f"{tree.name}: {last.split(_BOOT_TAG, 1)[1].strip()} (an installed "
                          f"copy wins over PYTHONPATH); run from a plain checkout")
    if "unrecognized arguments" in run.stderr or "invalid choice" in run.stderr:
        return InputError(f"{tree.name}: its '{what}' is incompatible with this comparison "
                          f"({last.split('error:', 1)[-1].strip()}); choose a later revision "
                          f"or drop the option")
    if "No module named" in run.stderr:
        return InputError(f"{tree.name}: '{what}' cannot run from that tree ({last}); it is "
                          f"not a bodydesk revision with a bench")
    return InputError(f"{tree.name}: '{what}' failed (exit code {run.returncode}): {last}")


def json_rows(stdout: str, keys: Sequence[str]) -> list[dict]:
    """The JSON objects (one a line) of a bench's output that carry every key in ``keys``."""
    rows = []
    for line in stdout.splitlines():
        if not line.startswith("{"):
            continue
        try:
            d = json.loads(line)
        except ValueError:
            continue
        if isinstance(d, dict) and all(k in d for k in keys):
            rows.append(d)
    return rows


# ------------------------------------------------------------------------------ accuracy
#: one run's figures: target -> (rate, mean px, median 3D m); "acq" worst acquisition in frames
#: (-1 never, None no entry); "phantoms" phantom heads
Metrics = Mapping[str, object]


def metrics(d: Mapping) -> dict:
    """The figures of one ``bench accuracy --json`` row (``EvalReport.to_dict()``)."""
    out: dict = {}
    joints = d.get("joints") or {}
    for t in TARGETS:
        j = joints.get(t) or {}
        out[t] = (j.get("accuracy"), j.get("mean_px"), j.get("median_3d_m"))
    acq = [e.get("acquired_after") for e in d.get("entries") or []]
    out["acq"] = None if not acq else -1 if any(a is None for a in acq) else max(acq)
    out["phantoms"] = d.get("phantom_heads")
    return out


def _mean(vals):
    vals = [v for v in vals if v is not None]
    return float(np.mean(vals)) if vals else None


def mean_metrics(runs: Sequence[Metrics]) -> dict:
    """The mean of several runs' figures (a target missing in one run counts where present;
    acquisition is 'never' if it was never in one run)."""
    out: dict = {}
    for t in TARGETS:
        out[t] = tuple(_mean([r[t][i] for r in runs]) for i in range(3))
    acq = [r["acq"] for r in runs]
    out["acq"] = -1 if any(a == -1 for a in acq) else _mean(acq)
    out["phantoms"] = _mean([r["phantoms"] for r in runs])
    return out


def _delta(a, b):
    return None if a is None or b is None else b - a


def _fmt(v, scale: float = 1.0, nd: int = 1, sign: bool = False) -> str:
    if v is None:
        return "-"
    return f"{v * scale:+.{nd}f}" if sign else f"{v * scale:.{nd}f}"


def _acq(v, sign: bool = False) -> str:
    """Frames of an acquisition (or its change): whole numbers without decimals."""
    if v is None:
        return "-"
    if v == -1 and not sign:
        return "never"
    return f"{v:{'+' if sign else ''}.{0 if v == int(v) else 1}f}"


def ab_table(old: Mapping[tuple, Metrics], new: Mapping[tuple, Metrics]) -> str:
    """The Markdown table of REV against the current code: per (scenario, config) and target the
    rate (%), mean px and median 3D (cm) of both and the difference (new - old), then the worst
    acquisition and the phantom heads."""
    from ..depth.bench import _markdown_table

    head = ("| scenario | config | target | rate REV % | rate now % | Δ points | px REV | px now "
            "| Δ px | 3D REV cm | 3D now cm | Δ cm |")
    lines = []
    for key in list(dict.fromkeys([*old, *new])):
        a, b = old.get(key), new.get(key)
        scen, config = key
        if a is None or b is None:
            side = "REV" if a is None else "the current code"
            lines.append(f"| {scen} | {config} | (not run by {side}) |" + " |" * 9)
            continue
        for t in TARGETS:
            cells = []
            # 3D in cm with two decimals: the JSON rows carry 0.1 mm, and one decimal of a
            # figure already rounded there could round the other way than the bench's own table
            for i, scale, nd in ((0, 100, 1), (1, 1, 2), (2, 100, 2)):
                x, y = a[t][i], b[t][i]
                cells += [_fmt(x, scale, nd), _fmt(y, scale, nd),
                          _fmt(_delta(x, y), scale, nd, sign=True)]
            lines.append(f"| {scen} | {config} | {t} | " + " | ".join(cells) + " |")
        dacq = (None if a["acq"] is None or b["acq"] is None or -1 in (a["acq"], b["acq"])
                else b["acq"] - a["acq"])
        lines.append(f"| {scen} | {config} | acquisition (frames) | {_acq(a['acq'])} | "
                     f"{_acq(b['acq'])} | {'-' if dacq is None else _acq(dacq, sign=True)} |"
                     + " |" * 6)
        lines.append(f"| {scen} | {config} | phantom heads | {_fmt(a['phantoms'], 1, 1)} | "
                     f"{_fmt(b['phantoms'], 1, 1)} | "
                     f"{_fmt(_delta(a['phantoms'], b['phantoms']), 1, 1, sign=True)} |"
                     + " |" * 6)
    return _markdown_table(head, lines)


def ab_summary(old: Mapping[tuple, Metrics], new: Mapping[tuple, Metrics]) -> dict:
    """Mean change (points) of the head and hand rates over the runs both sides made, the
    largest change of any figure, and whether every figure is identical."""
    keys = [k for k in old if k in new]
    dh, dl, dr, worst, same = [], [], [], (0.0, ""), True
    for k in keys:
        a, b = old[k], new[k]
        for t, acc in (("head", dh), ("left_hand", dl), ("right_hand", dr)):
            d = _delta(a[t][0], b[t][0])
            if d is not None:
                acc.append(100 * d)
        for t in TARGETS:
            for i in range(3):
                if a[t][i] != b[t][i]:
                    same = False
            d = _delta(a[t][0], b[t][0])
            if d is not None and abs(100 * d) > abs(worst[0]):
                worst = (100 * d, f"{k[0]} [{k[1]}] {t}")
        same = same and a["acq"] == b["acq"] and a["phantoms"] == b["phantoms"]
    hands = [x for pair in zip(dl, dr) for x in pair]
    return {"runs": len(keys), "head": _mean(dh), "hands": _mean(hands), "left": _mean(dl),
            "right": _mean(dr), "largest": worst,
            "identical": same and bool(keys) and set(old) == set(new)}


def summary_line(s: Mapping, label: str) -> str:
    def pts(v):
        return "-" if v is None else f"{v:+.2f}"

    line = (f"summary ({label}): over {s['runs']} runs, mean change of the head rate "
            f"{pts(s['head'])} points, of the hand rates {pts(s['hands'])} points (left "
            f"{pts(s['left'])}, right {pts(s['right'])})")
    if s["identical"]:
        return line + "; every figure identical"
    d, where = s["largest"]
    return line + (f"; largest rate change {d:+.1f} points ({where})" if where else
                   "; rates unchanged, other figures differ")


def metrics_table(runs: Mapping[tuple, Metrics]) -> str:
    """One side's figures as a Markdown table (the mean over seeds without --against)."""
    from ..depth.bench import _markdown_table

    head = ("| scenario | config | head % | lh % | rh % | head px | lh px | rh px | head cm | "
            "lh cm | rh cm | l elbow cm | r elbow cm | acq | phantoms |")
    lines = []
    for (scen, config), m in runs.items():
        rates = [_fmt(m[t][0], 100, 1) for t in TARGETS[:3]]
        px = [_fmt(m[t][1], 1, 2) for t in TARGETS[:3]]
        cm = [_fmt(m[t][2], 100, 2) for t in TARGETS]
        lines.append(f"| {scen} | {config} | " + " | ".join(rates + px + cm) +
                     f" | {_acq(m['acq'])} | {_fmt(m['phantoms'], 1, 1)} |")
    return _markdown_table(head, lines)


def seed_means(per_seed: Mapping[int, Mapping[tuple, Metrics]]) -> dict:
    """(scenario, config) -> the mean figures over the seeds that ran it."""
    keys = list(dict.fromkeys(k for runs in per_seed.values() for k in runs))
    return {k: mean_metrics([runs[k] for runs in per_seed.values() if k in runs]) for k in keys}


def caches_for(cache, seeds: Sequence[int]) -> list[str | None]:
    """One cache folder per seed: none, one for all, or one each in the order of --seeds."""
    if cache is None or isinstance(cache, (str, os.PathLike)):
        return [None if cache is None else str(cache)] * len(seeds)
    cache = [str(c) for c in cache]
    if len(cache) == 1:
        return cache * len(seeds)
    if len(cache) != len(seeds):
        raise InputError(f"--cache: give one folder for every seed, or {len(seeds)} folders "
                         f"in the order of --seeds {' '.join(map(str, seeds))}; got "
                         f"{len(cache)}")
    return cache


def _accuracy_argv(args, seed: int, cache: str | None) -> list[str]:
    argv = ["bench", "accuracy", "--kind", args.kind, "--frames", str(args.frames),
            "--configs", *args.configs, "--seed", str(seed), "--json"]
    if args.scenarios:
        argv += ["--scenarios", *args.scenarios]
    if cache:
        argv += ["--cache", str(Path(cache).resolve())]
    return argv


def _accuracy_rows(tree: Tree, argv: Sequence[str], progress: str) -> dict:
    run = run_child(tree, argv, progress)
    if run.returncode != 0:
        raise _child_error(tree, "bench accuracy", run)
    rows = json_rows(run.stdout, ("scenario", "config", "joints"))
    if not rows:
        raise InputError(f"{tree.name}: its 'bench accuracy --json' printed no JSON rows; that "
                         f"revision's bench is incompatible with --against")
    return {(d["scenario"], d["config"]): metrics(d) for d in rows}


def run_accuracy_ab(args) -> int:
    """``bench accuracy --against REV [--seeds ...]``."""
    root = Path(getattr(args, "repo", None) or project_root()).resolve()
    rev = args.against
    sha = resolve(root, rev)
    seeds = list(getattr(args, "seeds", None) or [args.seed])
    caches = caches_for(args.cache, seeds)
    shared = same_renderer(root, sha)
    label = f"REV {rev}" + (f" = {sha[:9]}" if not sha.startswith(rev) else "")
    print(f"bodydesk bench accuracy --against {rev} ({sha[:12]}): kind {args.kind}, "
          f"{args.frames} frames per scenario, seeds {', '.join(map(str, seeds))}, "
          f"configurations {', '.join(args.configs)}; the current code is the working tree of "
          f"{root}")
    if not shared:
        print(f"note: the studio's renderer ({', '.join(p for p in RENDERER_PATHS if ':' not in p)}"
              f") of {rev} differs from the current code's: {rev} renders its own scenes "
              f"(without --cache), so the two sides are not scored on the same frames")
    per_old: dict[int, dict] = {}
    per_new: dict[int, dict] = {}
    with exported(root, sha) as tmp:
        old, new = Tree(label, tmp), Tree("the current code", root)
        for seed, cache in zip(seeds, caches):
            t0 = time.perf_counter()
            # the current code first: it fills the cache that REV then reads
            per_new[seed] = _accuracy_rows(new, _accuracy_argv(args, seed, cache),
                                           f"now, seed {seed}")
            per_old[seed] = _accuracy_rows(old, _accuracy_argv(args, seed,
                                                               cache if shared else None),
                                           f"{rev}, seed {seed}")
            print(f"\n== seed {seed}: {rev} -> the current code ({args.kind}; "
                  f"{time.perf_counter() - t0:.0f} s)")
            print(ab_table(per_old[seed], per_new[seed]))
            print(summary_line(ab_summary(per_old[seed], per_new[seed]),
                               f"seed {seed}, {rev} -> now"))
            if getattr(args, "json", False):
                for key in per_new[seed]:
                    print(json.dumps({"seed": seed, "scenario": key[0], "config": key[1],
                                      "against": sha, "old": per_old[seed].get(key),
                                      "new": per_new[seed][key]}))
            sys.stdout.flush()
    if len(seeds) > 1:
        mo, mn = seed_means(per_old), seed_means(per_new)
        print(f"\n== mean over seeds {', '.join(map(str, seeds))}: {rev} -> the current code "
              f"({args.kind})")
        print(ab_table(mo, mn))
        print(summary_line(ab_summary(mo, mn), f"mean over seeds, {rev} -> now"))
    return 0


# ------------------------------------------------------------------------------ speed
def parse_speed_text(text: str) -> dict:
    """The figures of ``bench speed``'s text output (revisions whose bench has no --json):
    per configuration the per-stage medians, the end-to-end and pipelined frames per second."""
    configs: dict[str, dict] = {}
    names: list[str] = []
    block = None
    for line in text.splitlines():
        if line.startswith("stage (median ms)"):
            names = line[len("stage (median ms)"):].split()
            for c in names:
                configs.setdefault(c, {"stages_median_ms": {}, "fps": None,
                                       "pipelined_fps": None, "cpu_ms_per_frame": None})
            block = "median"
            continue
        if not line.strip() or line.startswith("stage ("):
            block = None
            continue
        if not names:
            continue
        toks = line.split()
        if block == "median" and len(toks) >= len(names) + 1:
            stage = " ".join(toks[: len(toks) - len(names)])
            for c, v in zip(names, toks[-len(names):]):
                configs[c]["stages_median_ms"][stage] = float(v)
        for label, key in (("end-to-end fps", "fps"), ("pipelined fps", "pipelined_fps"),
                           ("CPU ms/frame", "cpu_ms_per_frame")):
            if line.startswith(label):
                vals = line[len(label):].split()[: len(names)]
                for c, v in zip(names, vals):
                    configs[c][key] = float(v)
    return {"configs": configs}


def _speed_argv(args, json_flag: bool) -> list[str]:
    argv = ["bench", "speed", "--kind", args.kind, "--frames", str(args.frames), "--scenario",
            args.scenario, "--configs", *args.configs]
    if args.cache:
        argv += ["--cache", str(Path(args.cache).resolve())]
    if getattr(args, "runner", None) and args.runner != "both":
        argv += ["--runner", args.runner]
    if getattr(args, "opencv_threads", None) is not None:
        argv += ["--opencv-threads", str(args.opencv_threads)]
    return argv + (["--json"] if json_flag else [])


def _speed_figures(tree: Tree, args, json_ok: list[bool]) -> tuple[dict, ChildRun]:
    """One speed run of ``tree``: its figures (JSON when its bench has --json, else its text)."""
    run = run_child(tree, _speed_argv(args, json_ok[0]))
    if run.returncode != 0 and json_ok[0] and "unrecognized arguments: --json" in run.stderr:
        json_ok[0] = False  # an older bench: read its text table instead, from now on
        run = run_child(tree, _speed_argv(args, False))
    if run.returncode != 0:
        raise _child_error(tree, "bench speed", run)
    rows = json_rows(run.stdout, ("configs",)) if json_ok[0] else []
    fig = rows[-1] if rows else parse_speed_text(run.stdout)
    if not fig.get("configs") or not any(c.get("fps") for c in fig["configs"].values()):
        raise InputError(f"{tree.name}: its 'bench speed' output has no stage table or "
                         f"end-to-end fps that this comparison can read; choose another "
                         f"revision")
    return fig, run


def _median(vals):
    vals = [v for v in vals if v is not None]
    return float(np.median(vals)) if vals else None


def speed_tables(old_runs: Sequence[dict], new_runs: Sequence[dict]) -> tuple[str, dict]:
    """Per configuration both sides' per-stage medians (median over rounds), the end-to-end fps
    (median over rounds) and the ratio new/old; and {config: ratio}."""
    from ..depth.bench import _markdown_table

    out, ratios = [], {}
    configs = [c for c in old_runs[0]["configs"] if c in new_runs[0]["configs"]]
    for c in configs:
        o = [r["configs"][c] for r in old_runs]
        n = [r["configs"][c] for r in new_runs]
        stages = list(dict.fromkeys(s for r in o + n for s in r.get("stages_median_ms", {})))
        lines = []
        for s in stages:
            a = _median([r["stages_median_ms"].get(s) for r in o])
            b = _median([r["stages_median_ms"].get(s) for r in n])
            ratio = "-" if not a or b is None else f"{b / a:.2f}"
            lines.append(f"| {s} | {_fmt(a, 1, 2)} | {_fmt(b, 1, 2)} | {ratio} |")
        for label, key in (("end-to-end fps", "fps"), ("pipelined fps", "pipelined_fps")):
            a = _median([r.get(key) for r in o])
            b = _median([r.get(key) for r in n])
            if a is None and b is None:
                continue
            ratio = "-" if not a or b is None else f"**{b / a:.3f}**"
            if key == "fps" and a and b is not None:
                ratios[c] = b / a
            lines.append(f"| {label} | {_fmt(a, 1, 1)} | {_fmt(b, 1, 1)} | {ratio} |")
        a = _median([r.get("cpu_ms_per_frame") for r in o])
        b = _median([r.get("cpu_ms_per_frame") for r in n])
        if a and b is not None:  # process CPU time: less sensitive to other jobs than wall time
            lines.append(f"| CPU ms a frame | {a:.2f} | {b:.2f} | {b / a:.3f} |")
        out.append(f"\n== {c}: median over {len(o)} rounds (ms a frame per stage; fps)\n"
                   + _markdown_table("| stage | old | new | new/old |", lines))
    return "\n".join(out), ratios


def run_speed_ab(args) -> int:
    """``bench speed --against REV --rounds N``."""
    from .bench import cpu_model

    root = Path(getattr(args, "repo", None) or project_root()).resolve()
    rev = args.against
    rounds = int(args.rounds or 3)
    if rounds < 1:
        raise InputError(f"--rounds must be at least 1, got {rounds}")
    sha = resolve(root, rev)
    print(f"bodydesk bench speed --against {rev} ({sha[:12]}): kind {args.kind}, scenario "
          f"{args.scenario}, {args.frames} frames, configurations {', '.join(args.configs)}; "
          f"{rounds} rounds, old and new alternating, each run in its own process")
    print(f"machine: {cpu_model()}, {os.cpu_count()} cores; Python "
          f"{sys.version.split()[0]}; the current code is the working tree of {root}")
    old_runs, new_runs, log, loads = [], [], [], []
    with exported(root, sha) as tmp:
        old, new = Tree(f"REV {rev}", tmp), Tree("the current code", root)
        flags = {old: [True], new: [True]}
        for k in range(rounds):
            for side, tree, acc in (("old", old, old_runs), ("new", new, new_runs)):
                fig, run = _speed_figures(tree, args, flags[tree])
                acc.append(fig["configs"])
                fps = ", ".join(f"{c} {v['fps']:.1f}" for c, v in fig["configs"].items()
                                if v.get("fps") is not None)
                log.append(f"| {k + 1} | {side} | {fps} | {run.load:.2f} | {run.seconds:.0f} |")
                loads.append(run.load)
                print(f"  [round {k + 1}/{rounds}] {side}: {fps} fps (load {run.load:.2f})",
                      file=sys.stderr, flush=True)
    from ..depth.bench import _markdown_table

    print("\n== runs in order (fps end to end; mean 1-minute load average during the run)")
    print(_markdown_table("| round | code | fps | load | wall s |", log))
    tables, ratios = speed_tables([{"configs": r} for r in old_runs],
                                  [{"configs": r} for r in new_runs])
    print(tables)
    paired = {c: [n[c]["fps"] / o[c]["fps"] for o, n in zip(old_runs, new_runs)
                  if o.get(c, {}).get("fps") and n.get(c, {}).get("fps")] for c in ratios}
    # the same code's own spread (fastest / slowest old run): the noise a ratio must beat
    spread = {c: max(o[c]["fps"] for o in old_runs) / min(o[c]["fps"] for o in old_runs)
              for c in ratios}
    print("\nsummary: new/old end-to-end fps " + "; ".join(
        f"{c} {r:.3f} (per round {', '.join(f'{x:.2f}' for x in paired[c])}; the old runs' own "
        f"spread, fastest/slowest, {spread[c]:.2f})"
        for c, r in ratios.items())
          + f"; load average {min(loads):.2f}-{max(loads):.2f} on {os.cpu_count()} cores"
          + (" (above ~1.5 the wall times include other jobs: the fps are not this "
             "machine's, the ratio of interleaved runs is the figure, and its spread over the "
             "rounds is its noise; CPU ms a frame is less affected)"
             if max(loads) > 1.5 else ""))
    return 0
