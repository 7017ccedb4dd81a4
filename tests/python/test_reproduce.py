"""bin/drummix reproduce: a finished run re-run from its params.json and compared row by row."""
from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
from pathlib import Path

from conftest import REPO, TINY

from drummix.reproduce import compare, rerun_flags

# Row times as recorded: the first step past each multiple of the interval, drifting.
ROWS = [{"record": str(i), "time": f"{0.1000344 * i:.9g}", "lacey": f"{0.1 + 0.01 * i:.9g}"} for i in range(6)]


def test_compare_counts_identical_rows_and_names_the_largest_differences():
    """Records 0 .. last are compared as printed text; a changed value is named with its record,
    column and relative difference; a series cut short is never 'the same'; a NaN against a
    number is an infinite difference, not one that sorts anywhere."""
    c = compare(ROWS, [dict(r) for r in ROWS], 3)
    assert c.same and (c.rows, c.identical) == (4, 4)  # records 0 .. 3, whatever their times
    changed = [dict(r) for r in ROWS]
    changed[2]["lacey"] = "0.1200001"
    c = compare(ROWS, changed, 3)
    assert not c.same and (c.rows, c.identical) == (4, 3)
    d, record, col, was, now = c.worst[0]
    assert (record, col, was, now) == (2, "lacey", "0.12", "0.1200001") and abs(d - 1e-7 / 0.1200001) < 1e-12
    assert compare(ROWS, changed, 1).same  # the change lies past the last compared record
    c = compare(ROWS, ROWS[:3], 3)
    assert not c.same and c.rows == 4 and c.worst[0][2] == "(rows)"
    changed[1]["lacey"] = "nan"
    assert compare(ROWS, changed, 3).worst[0][:3] == (float("inf"), 1, "lacey")


def test_rerun_flags_repeat_the_recorded_options_and_collider_settings():
    """The re-run gets the recorded options, the recorded collider settings explicitly (exact
    doubles: repr round-trips), and its own output folder, duration, no resumption. The study's
    records predate GridCollider.sortInterval: their runs never sorted, so the re-run gets 0,
    not today's default."""
    params = json.loads((REPO / "results" / "study" / "cases" / "k4500_lb0.500_nb4_rpm10_s1" / "params.json").read_text())
    flags = rerun_flags(params, Path("/x/out"), 2.05)
    assert len([f for f in flags if f == "--collider-option"]) == 7  # every recorded setting, and sortInterval
    pairs = {flags[i]: flags[i + 1] for i in range(len(flags) - 1) if flags[i].startswith("--") and not flags[i + 1].startswith("--")}
    assert pairs["--cohesion"] == "4500.0" and pairs["--baffle-ratio"] == "0.5" and pairs["--seed"] == "1"
    assert pairs["--out"] == "/x/out" and pairs["--duration"] == "2.05"
    assert "--no-resume" in flags and "--quiet" in flags
    collider = [flags[i + 1] for i, f in enumerate(flags) if f == "--collider-option"]
    assert "minSweepDistFactor=0.1" in collider and "verletDist=0.000875" in collider and "sortInterval=0" in collider, collider
    assert float(next(c for c in collider if c.startswith("verletDist=")).split("=")[1]) == params["collider"]["verletDist"]


def reproduce(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(REPO / "bin" / "drummix"), "reproduce", *args], capture_output=True, text=True, timeout=600,
                          stdin=subprocess.DEVNULL)


def test_a_tiny_run_is_reproduced_bit_for_bit_and_a_tampered_one_is_not(tmp_path):
    """A tiny drum run (100 particles, 0.4 s, a collider setting off the scene's default) re-run
    from its params.json: every row to 0.3 s identical as printed (one thread: bit for bit).
    The same with one value of its recorded series changed in the last digit: exit 1, the record
    and column named. Exit 2 before any run: a folder without params.json, `until` past the
    series, a recorded collider setting this checkout does not know or one it lacks."""
    run = tmp_path / "run"
    cmd = [str(REPO / "bin" / "drummix"), "run", *TINY, "--collider-option", "minSweepDistFactor=0.2", "--out", str(run)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=dict(os.environ, DRUMMIX_THREADS="1"),
                       stdin=subprocess.DEVNULL)
    assert p.returncode == 0, p.stderr[-3000:]
    r = reproduce(str(run), "--until", "0.3")
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    assert "identical: 4 rows" in r.stdout and "minSweepDistFactor=0.2" in r.stdout, r.stdout
    tampered = tmp_path / "tampered"
    shutil.copytree(run, tampered)
    with open(tampered / "timeseries.csv") as f:
        rows = list(csv.DictReader(f))
    value = rows[3]["kinetic_energy"]
    rows[3]["kinetic_energy"] = value[:-1] + ("1" if value[-1] != "1" else "2")
    with open(tampered / "timeseries.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    r = reproduce(str(tampered), "--until", "0.3")
    assert r.returncode == 1 and "3 of 4 rows identical" in r.stdout and "record 3 kinetic_energy" in r.stdout, r.stdout
    params = json.loads((run / "params.json").read_text())
    for change, named in (({"coarseGrid": 1.0}, "coarseGrid"), ({"minSweepDistFactor": None}, "minSweepDistFactor")):
        other = dict(params, collider={k: v for k, v in {**params["collider"], **change}.items() if v is not None})
        (tampered / "params.json").write_text(json.dumps(other))
        r = reproduce(str(tampered), "--until", "0.3")
        assert r.returncode == 2 and named in r.stderr and "re-running" not in r.stdout, (r.stdout, r.stderr)
    (tampered / "params.json").unlink()
    r = reproduce(str(tampered))
    assert r.returncode == 2 and "params.json" in r.stderr, r.stderr
    r = reproduce(str(run), "--until", "5")
    assert r.returncode == 2 and "until" in r.stderr and "allowed" in r.stderr, r.stderr
