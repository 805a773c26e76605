"""``bodydesk bench accuracy|speed --against REV`` and ``--seeds``.

A temporary git repository holds two commits of a tiny fake ``bodydesk`` whose bench prints known
figures: the comparison table must carry both sides' numbers and their differences, the mean over
seeds, the speed ratio of alternating runs; a bad revision, a folder that is no git checkout and
a revision whose bench has no ``--json`` are one clear error each. The slow test runs the real
tree (HEAD against the working tree) on one short scene."""

from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

import pytest

from tests.engine._cli import assert_one_clear_error, bodydesk
from tracker.commands import ab
from tracker.commands.bench import SUBCOMMANDS, add_accuracy, add_speed, run_accuracy

ROOT = Path(__file__).resolve().parents[2]

#: the fake bench: figures from the constants at the top (each commit edits them); every run
#: appends "<tree> <what> <cache>" to $FAKE_LOG so that the order of the runs can be checked
FAKE_MAIN = '''\
import argparse, json, os, sys
from pathlib import Path

HEAD = {head}
HAND = {hand}
FPS = {fps}
WITH_JSON = {with_json}

p = argparse.ArgumentParser(prog="bodydesk")
sub = p.add_subparsers(dest="cmd", required=True)
bench = sub.add_parser("bench").add_subparsers(dest="what", required=True)
a = bench.add_parser("accuracy")
for o in ("--kind", "--scenarios", "--configs", "--cache"):
    a.add_argument(o, nargs="+" if o in ("--scenarios", "--configs") else None)
a.add_argument("--frames", type=int)
a.add_argument("--seed", type=int)
s = bench.add_parser("speed")
for o in ("--kind", "--scenario", "--cache", "--runner"):
    s.add_argument(o)
s.add_argument("--frames", type=int)
s.add_argument("--configs", nargs="+")
if WITH_JSON:
    a.add_argument("--json", action="store_true")
    s.add_argument("--json", action="store_true")
args = p.parse_args()
tree = Path(__file__).resolve().parents[1]
with open(os.environ["FAKE_LOG"], "a") as fh:
    fh.write(f"{{tree}} {{args.what}} {{args.cache}}\\n")
if args.what == "accuracy":
    for scen in args.scenarios or ["calm", "sign"]:
        for c in args.configs:
            k = 0.001 * args.seed  # another seed, other figures
            j = {{"head": {{"accuracy": HEAD + k, "mean_px": 2.0 + k, "median_3d_m": 0.02}},
                 "left_hand": {{"accuracy": HAND, "mean_px": 3.0, "median_3d_m": 0.03}},
                 "right_hand": {{"accuracy": HAND - 0.1, "mean_px": 4.0, "median_3d_m": 0.04}},
                 "left_elbow": {{"accuracy": None, "mean_px": 5.0, "median_3d_m": 0.05}},
                 "right_elbow": {{"accuracy": None, "mean_px": 6.0, "median_3d_m": 0.06}}}}
            print(f"== {{scen}} / {{c}}")
            print(json.dumps({{"scenario": scen, "config": c, "joints": j,
                              "entries": [{{"acquired_after": args.seed}}],
                              "phantom_heads": 0, "cache": args.cache}}))
elif getattr(args, "json", False):
    print(json.dumps({{"configs": {{"default": {{"fps": FPS, "stages_median_ms": {{
        "depth": 1000 / FPS / 2, "total": 1000 / FPS}}, "pipelined_fps": None,
        "cpu_ms_per_frame": 2000 / FPS}}}}}}))
else:  # the text table of the real bench speed
    print("stage (median ms)        default")
    print(f"depth                  {{1000 / FPS / 2:10.2f}}")
    print(f"total                  {{1000 / FPS:10.2f}}")
    print("")
    print(f"CPU ms/frame           {{2000 / FPS:10.2f}}")
    print(f"end-to-end fps         {{FPS:10.1f}}   (sequential: the table above)")
'''


def _git(repo: Path, *args: str) -> str:
    res = subprocess.run(["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t",
                          *args], capture_output=True, text=True, check=True)
    return res.stdout.strip()


def _write(repo: Path, head=0.9, hand=0.8, fps=100.0, with_json=True, renderer=None) -> None:
    (repo / "tracker").mkdir(parents=True, exist_ok=True)
    (repo / "app").mkdir(exist_ok=True)
    (repo / "tracker" / "__init__.py").write_text("")
    (repo / "app" / "__init__.py").write_text("")
    (repo / "app" / "__main__.py").write_text(FAKE_MAIN.format(
        head=head, hand=hand, fps=fps, with_json=with_json))
    if renderer is not None:
        (repo / "tracker" / "synth").mkdir(exist_ok=True)
        (repo / "tracker" / "synth" / "render.py").write_text(renderer)


def _commit(repo: Path, msg: str) -> str:
    _git(repo, "add", ".")
    _git(repo, "commit", "-q", "-m", msg)
    return _git(repo, "rev-parse", "HEAD")


@pytest.fixture
def repo(tmp_path, monkeypatch):
    """A git repo: commit 1 (head 0.90, hands 0.80/0.70, 100 fps, with a renderer), commit 2
    (head 0.95, 120 fps), and the working tree = commit 2."""
    r = tmp_path / "repo"
    r.mkdir()
    _git(r, "init", "-q")
    _write(r, head=0.90, fps=100.0, renderer="# v1\n")
    first = _commit(r, "one")
    _write(r, head=0.95, fps=120.0, renderer="# v1\n")
    _commit(r, "two")
    log = tmp_path / "runs.log"
    monkeypatch.setenv("FAKE_LOG", str(log))
    return r, first, log


def _parse(sub: str, argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    SUBCOMMANDS[sub][0](p)
    return p.parse_args(argv)


def _table_rows(text: str, block: int = 0) -> dict:
    """(scenario, config, target) -> the cells of the ``block``-th comparison table."""
    tables, cur = [], None
    for line in text.splitlines():
        if line.startswith("| scenario |"):
            cur = {}
            tables.append(cur)
        elif line.startswith("|---"):
            continue
        elif line.startswith("| ") and cur is not None:
            cells = [c.strip() for c in line.strip("|").split("|")]
            cur[tuple(cells[:3])] = cells[3:]
        else:
            cur = None
    return tables[block]


def test_accuracy_against_an_older_commit_shows_both_sides_and_the_difference(repo, capsys):
    r, first, log = repo
    args = _parse("accuracy", ["--against", first[:8], "--repo", str(r), "--configs", "default",
                               "--scenarios", "calm", "--cache", str(r.parent / "cache")])
    assert run_accuracy(args) == 0
    out = capsys.readouterr().out
    rows = _table_rows(out)
    head = rows[("calm", "default", "head")]
    assert head[:3] == ["90.7", "95.7", "+5.0"], out  # 0.90/0.95 + seed 7's 0.007
    assert head[3:6] == ["2.01", "2.01", "+0.00"]
    assert head[6:9] == ["2.00", "2.00", "+0.00"]
    assert rows[("calm", "default", "right_hand")][:3] == ["70.0", "70.0", "+0.0"]
    assert rows[("calm", "default", "left_elbow")][:3] == ["-", "-", "-"]
    assert rows[("calm", "default", "left_elbow")][6:9] == ["5.00", "5.00", "+0.00"]
    assert rows[("calm", "default", "acquisition (frames)")][:3] == ["7", "7", "+0"]
    assert rows[("calm", "default", "phantom heads")][:3] == ["0.0", "0.0", "+0.0"]
    assert ("summary (seed 7, " in out and "head rate +5.00 points" in out
            and "hand rates +0.00 points" in out), out
    assert "largest rate change +5.0 points (calm [default] head)" in out
    assert "renderer" not in out  # the same renderer: one set of renders for both
    trees = [ln.split()[0] for ln in log.read_text().splitlines()]
    assert trees[0] == str(r.resolve()) and trees[1] != trees[0]  # now first, then REV's export
    assert not Path(trees[1]).exists()  # the export is gone, the working tree untouched
    assert _git(r, "status", "--porcelain") == ""


def test_the_current_code_is_the_working_tree_and_seeds_are_averaged(repo, capsys):
    r, first, log = repo
    _write(r, head=0.60, hand=0.9, fps=120.0, renderer="# v1\n")  # uncommitted edit
    args = _parse("accuracy", ["--against", "HEAD", "--repo", str(r), "--configs", "default",
                               "paper", "--seeds", "7", "11"])
    assert run_accuracy(args) == 0
    out = capsys.readouterr().out
    s7, s11, mean = (_table_rows(out, k) for k in range(3))
    assert s7[("sign", "paper", "head")][:3] == ["95.7", "60.7", "-35.0"]
    assert s11[("sign", "paper", "head")][:3] == ["96.1", "61.1", "-35.0"]
    assert mean[("sign", "paper", "head")][:3] == ["95.9", "60.9", "-35.0"]
    assert mean[("calm", "default", "left_hand")][:3] == ["80.0", "90.0", "+10.0"]
    assert mean[("calm", "default", "acquisition (frames)")][:3] == ["9", "9", "+0"]  # (7+11)/2
    # 4 runs: head -35 each; hands +10 each (left 0.8 -> 0.9, right 0.7 -> 0.8)
    assert "mean over seeds, HEAD -> now): over 4 runs, mean change of the head rate -35.00 " \
           "points, of the hand rates +10.00 points" in out, out
    assert len(log.read_text().splitlines()) == 4  # two seeds x two trees, one process each


def test_a_different_renderer_renders_separately_and_says_so(repo, capsys):
    r, first, log = repo
    _write(r, head=0.95, renderer="# v2: another studio\n")
    args = _parse("accuracy", ["--against", first, "--repo", str(r), "--configs", "default",
                               "--scenarios", "calm", "--cache", str(r.parent / "c"), "--json"])
    assert run_accuracy(args) == 0
    out = capsys.readouterr().out
    assert "renderer" in out and "renders its own scenes" in out, out
    rows = [json.loads(ln) for ln in out.splitlines() if ln.startswith('{"seed"')]
    assert len(rows) == 1 and rows[0]["against"] == first
    assert rows[0]["old"]["head"][0] == pytest.approx(0.907)
    assert rows[0]["new"]["head"][0] == pytest.approx(0.957)
    caches = [ln.split()[2] for ln in log.read_text().splitlines()]
    assert caches == [str((r.parent / "c").resolve()), "None"]  # REV rendered on its own


def test_bad_revision_and_not_a_git_checkout_are_clear_errors(repo, tmp_path, capsys):
    from app.cli import main

    r, first, log = repo
    assert main(["bench", "accuracy", "--against", "nosuchrev", "--repo", str(r)]) != 0
    err = capsys.readouterr().err
    assert "--against nosuchrev: no such revision in" in err and "Traceback" not in err
    plain = tmp_path / "plain"
    plain.mkdir()
    assert main(["bench", "speed", "--against", "main", "--repo", str(plain)]) != 0
    err = capsys.readouterr().err
    assert f"{plain}: not a git checkout" in err and "Traceback" not in err
    assert main(["bench", "speed", "--rounds", "2"]) != 0
    assert "--rounds goes with --against REV" in capsys.readouterr().err
    assert not log.exists()  # nothing ran


def test_a_revision_whose_bench_has_no_json_is_refused_for_accuracy(repo, capsys):
    from app.cli import main

    r, first, log = repo
    _write(r, head=0.5, with_json=False)
    old = _commit(r, "three: no --json")
    _write(r, head=0.95)
    assert main(["bench", "accuracy", "--against", old, "--repo", str(r),
                 "--configs", "default"]) != 0
    err = capsys.readouterr().err
    assert "its 'bench accuracy' is incompatible with this comparison" in err, err
    assert "--json" in err and "Traceback" not in err


def test_a_revision_without_the_command_is_refused(repo, capsys):
    from app.cli import main

    r, first, log = repo
    _git(r, "rm", "-q", "-r", "app")
    bare = _commit(r, "no app")
    _write(r)
    assert main(["bench", "accuracy", "--against", bare, "--repo", str(r)]) != 0
    err = capsys.readouterr().err
    assert "has no tracker/__init__.py and app/__main__.py" in err and "Traceback" not in err
    assert not log.exists()  # refused before running either side


def test_the_cli_prints_one_line_without_a_traceback(tmp_path):
    res = bodydesk("bench", "accuracy", "--against", "no-such-rev-xyz", "--configs", "default",
                   cwd=ROOT, tmp=tmp_path)
    assert_one_clear_error(res, "--against no-such-rev-xyz: no such revision")


def test_speed_alternates_old_and_new_and_reads_an_old_text_table(repo, capsys):
    r, first, log = repo
    _write(r, fps=75.0, with_json=False)
    old = _commit(r, "three: text only, 75 fps")
    _write(r, fps=150.0, with_json=True)
    args = _parse("speed", ["--against", old, "--repo", str(r), "--rounds", "2",
                            "--configs", "default"])
    assert SUBCOMMANDS["speed"][1](args) == 0
    out = capsys.readouterr().out
    runs = [ln.split()[0] for ln in log.read_text().splitlines()]
    now = str(r.resolve())
    # old, new, old, new (old's first try with --json stops in its argparse, before the log)
    assert [t == now for t in runs] == [False, True, False, True], runs
    assert "| end-to-end fps | 75.0 | 150.0 | **2.000** |" in out, out
    assert "| total | 13.33 | 6.67 | 0.50 |" in out
    assert "| CPU ms a frame | 26.67 | 13.33 | 0.500 |" in out
    assert ("new/old end-to-end fps default 2.000 (per round 2.00, 2.00; the old runs' own "
            "spread, fastest/slowest, 1.00)") in out
    order = [ln.split("|")[1:3] for ln in out.splitlines() if ln.startswith("| ")
             and ln.split("|")[1].strip().isdigit()]
    assert [(k.strip(), c.strip()) for k, c in order] == [("1", "old"), ("1", "new"),
                                                          ("2", "old"), ("2", "new")], out
    assert "machine: " in out and "cores" in out


def test_parse_speed_text_reads_the_real_bench_table():
    text = """bodydesk bench speed: kind rgbd, scenario calm, 300 frames at 640x480 pre-decoded
CPU: Intel(R) Xeon(R) Processor, 2 cores; OpenCV threads 2; numpy 2.4.6; load average 0.74

stage (median ms)        default       paper
depth                       0.41        0.41
foreground                  2.31        1.69
total                       8.54        7.10

stage (mean ms)          default       paper
depth                       0.47        0.44
mean ms/frame              10.26        8.12
CPU ms/frame               13.08       10.49
end-to-end fps              97.4       123.2   (sequential: the table above)
pipelined fps               90.1       119.4   (tracker.pipelined, two threads)
pipelined/sequential        0.93        0.97
"""
    fig = ab.parse_speed_text(text)["configs"]
    assert fig["default"]["stages_median_ms"] == {"depth": 0.41, "foreground": 2.31,
                                                  "total": 8.54}
    assert fig["paper"]["stages_median_ms"]["foreground"] == 1.69
    assert (fig["default"]["fps"], fig["paper"]["fps"]) == (97.4, 123.2)
    assert (fig["default"]["pipelined_fps"], fig["paper"]["pipelined_fps"]) == (90.1, 119.4)
    assert (fig["default"]["cpu_ms_per_frame"], fig["paper"]["cpu_ms_per_frame"]) == (13.08,
                                                                                      10.49)


def test_caches_per_seed():
    assert ab.caches_for(None, [7, 11]) == [None, None]
    assert ab.caches_for(["/a"], [7, 11]) == ["/a", "/a"]
    assert ab.caches_for(["/a", "/b"], [7, 11]) == ["/a", "/b"]
    with pytest.raises(ab.InputError, match="one folder for every seed"):
        ab.caches_for(["/a", "/b"], [7, 11, 13])


@pytest.mark.slow
def test_the_real_tree_against_itself_changes_nothing(tmp_path, capsys):
    """The real bench: a fresh repository of this tree's HEAD (so the working tree is that
    commit, whatever is being edited here), HEAD exported against it on one short mono scene
    with the person there from frame 0: a real head rate on both sides, every figure equal."""
    repo = tmp_path / "repo"
    repo.mkdir()
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", "HEAD"], capture_output=True,
                         check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(repo)], input=tar, check=True)
    _git(repo, "init", "-q")
    _commit(repo, "HEAD of the tree under test")
    argv = ["--kind", "mono", "--frames", "90", "--scenarios", "calm+present", "--configs",
            "default", "--cache", str(tmp_path / "cache"), "--against", "HEAD", "--repo",
            str(repo)]
    assert run_accuracy(_parse("accuracy", argv)) == 0
    out = capsys.readouterr().out
    head = _table_rows(out)[("calm (present from frame 0)", "default", "head")]
    assert float(head[0]) > 10 and head[1] == head[0] and head[2] == "+0.0", out
    assert "renderer" not in out  # one set of renders (the cache) for both sides
    assert "summary (seed 7, HEAD -> now): over 1 runs, mean change of the head rate +0.00 " \
           "points, of the hand rates +0.00 points" in out and "every figure identical" in out
    assert (tmp_path / "cache" / "calm_p_mono_90_7" / ".complete").exists()


def test_add_speed_has_json_and_accuracy_has_seeds():
    p = argparse.ArgumentParser()
    add_speed(p)
    a = p.parse_args(["--json", "--against", "main", "--rounds", "2"])
    assert a.json and a.against == "main" and a.rounds == 2
    p = argparse.ArgumentParser()
    add_accuracy(p)
    assert p.parse_args(["--seeds", "7", "11"]).seeds == [7, 11]
    with pytest.raises(SystemExit):
        p.parse_args(["--seed", "13", "--seeds", "11"])


def _m(head, px, acq, phantoms=0):
    row = {t: (None, None, None) for t in ab.TARGETS}
    row["head"] = (head, px, 0.02)
    row["left_hand"] = (0.5, 3.0, None)
    return {**row, "acq": acq, "phantoms": phantoms}


def test_seed_means_and_their_table():
    per_seed = {7: {("calm", "default"): _m(0.9, 2.0, 4), ("sign", "default"): _m(1.0, 1.0, -1)},
                11: {("calm", "default"): _m(0.7, 4.0, 10, phantoms=2)}}
    mean = ab.seed_means(per_seed)
    assert mean[("calm", "default")]["head"] == pytest.approx((0.8, 3.0, 0.02))
    assert mean[("calm", "default")]["acq"] == 7 and mean[("calm", "default")]["phantoms"] == 1
    assert mean[("sign", "default")]["acq"] == -1  # never acquired in one seed: never
    assert mean[("calm", "default")]["right_hand"] == (None, None, None)
    lines = ab.metrics_table(mean).splitlines()
    assert lines[1] == "|" + "---|" * 15
    assert lines[2] == ("| calm | default | 80.0 | 50.0 | - | 3.00 | 3.00 | - | 2.00 | - | - | "
                        "- | - | 7 | 1.0 |")
    assert lines[3].endswith("| never | 0.0 |")


@pytest.mark.slow
def test_seeds_print_each_seed_and_the_mean(tmp_path, capsys):
    argv = ["--kind", "mono", "--frames", "6", "--scenarios", "calm", "--configs", "default",
            "--seeds", "7", "11", "--cache", str(tmp_path / "a"), str(tmp_path / "b")]
    assert run_accuracy(_parse("accuracy", argv)) == 0
    out = capsys.readouterr().out
    assert "seed 7, configurations default" in out and "seed 11, configurations default" in out
    assert "== mean over seeds 7, 11 (mono)" in out
    assert [ln for ln in out.splitlines() if ln.startswith("| calm | default |")]
    assert (tmp_path / "a" / "calm_mono_6_7" / ".complete").exists()  # one cache per seed
    assert (tmp_path / "b" / "calm_mono_6_11" / ".complete").exists()
    assert not (tmp_path / "a" / "calm_mono_6_11").exists()


@pytest.mark.slow
def test_speed_json_agrees_with_its_own_text_table(tmp_path, capsys):
    """``bench speed --json`` (what --against reads from new trees) and the text table (what it
    reads from old ones) carry the same figures."""
    from tracker.commands.bench import run_speed

    args = _parse("speed", ["--kind", "mono", "--frames", "10", "--configs", "default",
                            "--runner", "sequential", "--cache", str(tmp_path), "--json"])
    assert run_speed(args) == 0
    out = capsys.readouterr().out
    fig = ab.json_rows(out, ("configs",))[-1]["configs"]["default"]
    text = ab.parse_speed_text(out)["configs"]["default"]
    assert fig["fps"] > 0 and text["fps"] == pytest.approx(fig["fps"], abs=0.051)
    assert text["cpu_ms_per_frame"] == pytest.approx(fig["cpu_ms_per_frame"], abs=0.006)
    assert set(text["stages_median_ms"]) == set(fig["stages_median_ms"]) and "total" in text[
        "stages_median_ms"]
    for k, v in fig["stages_median_ms"].items():
        assert text["stages_median_ms"][k] == pytest.approx(v, abs=0.006), k


def test_summary_counts_only_runs_both_sides_made():
    a = {("calm", "default"): _m(0.9, 2.0, 4), ("sign", "default"): _m(0.5, 2.0, 4)}
    b = {("calm", "default"): _m(0.9, 2.0, 4)}
    s = ab.ab_summary(a, b)
    assert s["runs"] == 1 and s["head"] == 0.0 and not s["identical"]  # sign: REV only
    assert "(not run by the current code)" in ab.ab_table(a, b)
    s = ab.ab_summary(b, {("calm", "default"): _m(0.8, 2.5, 6)})
    assert s["head"] == pytest.approx(-10.0) and s["largest"][1] == "calm [default] head"
