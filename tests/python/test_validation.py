"""bench/validate_vs_liggghts.py without its runs: finished pairs are published as they finish
(and committed), a later call skips them, and the report computes t_R of both codes and their
difference paired by seed. The runs themselves (hours) are not a test."""
from __future__ import annotations

import csv
import importlib.util
import json
import subprocess

import pytest

from conftest import REPO

spec = importlib.util.spec_from_file_location("validate_vs_liggghts", REPO / "bench" / "validate_vs_liggghts.py")
val = importlib.util.module_from_spec(spec)
spec.loader.exec_module(val)


BED_OURS = dict(angle_of_repose=30.0, active_speed=0.2, active_thickness=0.05, particles=5500)
BED_THEIRS = dict(angle_of_repose=28.0, active_speed=0.25, active_thickness=0.05, particles=5498)


def fake_pair(root, run: str, t_ours: float, t_theirs: float, extra: float = 0.0, angle_late: float | None = None):
    """A finished pair in `root` (a run folder of ours, one of LIGGGHTS'): Lacey rising linearly
    to cross 0.9 at the given times (to the 0.1 s record), then staying above; beds as BED_OURS
    and BED_THEIRS; LIGGGHTS turning `extra` s longer, its angle then `angle_late` (not compared)."""
    ours, theirs = root / f"ours-{run}", root / f"liggghts-{run}"
    ours.mkdir(parents=True)
    theirs.mkdir(parents=True)
    times = [round(0.1 * i, 1) for i in range(int(max(t_ours, t_theirs) * 10) + 25)]
    lacey = lambda t, tr: 0.9 * t / tr if t < tr else 0.95  # noqa: E731
    with open(ours / "timeseries.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["record", "time", "lacey", *BED_OURS])
        for i, t in enumerate(times):
            w.writerow([i, t, lacey(t, t_ours), *BED_OURS.values()])
    (ours / "params.json").write_text("{}")
    (ours / "summary.json").write_text(json.dumps(dict(commit="abcdef0123456", particle_steps_per_second=2.0)))
    (theirs / "drum.in").write_text("run 1\n")
    late = [round(times[-1] + 0.1 * i, 1) for i in range(1, int(extra * 10) + 1)]
    rows = [dict(time=t, lacey=lacey(t, t_theirs), **BED_THEIRS) for t in times]
    rows += [dict(time=t, lacey=0.95, **dict(BED_THEIRS, angle_of_repose=angle_late)) for t in late]
    (theirs / "series.json").write_text(json.dumps(dict(rows=rows, duration=(late or times)[-1], psps=1.0)))
    return ours, theirs


def test_published_pairs_are_skipped_and_reported(tmp_path):
    """Every pair of two seeds published: the call runs nothing (no LIGGGHTS needed) and writes the
    report from the published copies. Hand values: k = 1500 without baffles, ours 12.0 and 13.0 s,
    LIGGGHTS 11.0 and 11.4 s: paired differences 1.0 and 1.6 s, mean 1.3 s."""
    pub, runs = tmp_path / "pub", tmp_path / "runs"
    times = {(1500.0, 0, 0.0): [(12.0, 11.0), (13.0, 11.4)], (4500.0, 4, 0.25): [(20.0, 22.0), (21.0, 22.5)],
             (4500.0, 4, 0.75): [(15.0, 15.0), (16.0, 15.5)]}
    for (k, nb, lb), seeds in times.items():
        for s, (to, tt) in enumerate(seeds, 1):
            run = val.name(k, nb, lb, s)
            ours, theirs = fake_pair(runs, run, to, tt, extra=5.0, angle_late=80.0)
            val.publish_pair(pub, run, ours, theirs, git_commit=False)
            assert val.published(pub, run) == (pub / "runs" / run / "drummix", pub / "runs" / run / "liggghts")
    assert val.main(["--seeds", "2", "--publish", str(pub), "--results", str(tmp_path / "res"), "--work", str(tmp_path / "w")]) == 0
    md = (tmp_path / "res" / "validation.md").read_text()
    row = next(line for line in md.splitlines() if line.startswith("| 1500 | 0 × 0 |"))
    assert "| 12.0, 13.0 | 11.0, 11.4 |" in row and "1.3 s [" in row
    # The beds over the common time only (LIGGGHTS' 80° after drummix's run ended is left out):
    # 30 against 28°, each seed +2.0 (a zero-width interval); 2 atoms lost; twice the speed.
    bed = [line for line in md.splitlines() if line.startswith("| 1500 | 0 × 0 |")][1]
    assert "| 30.0 / 28.0 (+2.0 [+2.0, +2.0]) |" in bed and "| 0.200 / 0.250 (-0.050 [" in bed
    assert bed.endswith("| 2 | 2.00, 2.00 |")
    t = json.loads((tmp_path / "res" / "validation.json").read_text())["t_mix"]["k=1500,nb=0,lb=0"]
    assert t["drummix"] == pytest.approx([12.0, 13.0]) and t["paired_difference"] == pytest.approx([1.0, 1.6])
    assert (tmp_path / "res" / "validation_curves.png").stat().st_size > 1000
    assert not list((tmp_path / "w").rglob("ours-*"))  # nothing was run
    # A second call keeps what was written by hand around the generated section.
    path = tmp_path / "res" / "validation.md"
    path.write_text(path.read_text() + "\n## What causes the differences\n\nBy hand.\n")
    assert val.main(["--seeds", "2", "--publish", str(pub), "--results", str(tmp_path / "res"), "--work", str(tmp_path / "w")]) == 0
    assert path.read_text().endswith("## What causes the differences\n\nBy hand.\n") and path.read_text().count("| 1500 | 0 × 0 |") == 2


def test_bed_state_needs_records_after_the_start_up():
    rows = [dict(time=t, angle_of_repose=1.0, active_speed=1.0, active_thickness=1.0, particles=10) for t in (0.0, 0.5)]
    with pytest.raises(ValueError, match="no record between 1 s and 0.5 s"):
        val.bed_state(rows, 0.5)


def test_a_published_pair_is_committed_on_its_own(tmp_path):
    """--git-commit: the pair's folder, and only it, is committed; a copy cut short (its .part-
    folder) is not taken for a published pair."""
    repo = tmp_path / "repo"
    repo.mkdir()
    git = ["git", "-C", str(repo)]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "config", "user.email", "t@t"], check=True)
    subprocess.run([*git, "config", "user.name", "t"], check=True)
    (repo / "other.txt").write_text("not mine\n")
    ours, theirs = fake_pair(tmp_path / "runs", "k1500_nb0_lb0.000_s1", 12.0, 11.0)
    pub = repo / "results" / "validation"
    val.publish_pair(pub, "k1500_nb0_lb0.000_s1", ours, theirs, git_commit=True)
    log = subprocess.run([*git, "log", "--format=%s", "--name-only"], capture_output=True, text=True, check=True).stdout
    assert log.startswith("validation: run k1500_nb0_lb0.000_s1 (drummix at abcdef0)")
    assert "results/validation/runs/k1500_nb0_lb0.000_s1/liggghts/series.json" in log and "other.txt" not in log
    (pub / "runs" / ".part-k4500_nb4_lb0.250_s1" / "drummix").mkdir(parents=True)
    assert val.published(pub, "k4500_nb4_lb0.250_s1") is None and val.published(None, "x") is None


def test_git_commit_needs_publish(capsys):
    with pytest.raises(SystemExit):
        val.main(["--git-commit"])
    assert "--git-commit needs --publish DIR" in capsys.readouterr().err
