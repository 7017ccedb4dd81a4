"""The main job end to end on a tiny drum: its files, yade-batch with a parameter table, and
refusal of bad parameters before anything runs."""
from __future__ import annotations

import csv
import json
import os
import subprocess
from pathlib import Path

import pytest

from conftest import REPO, TINY, run_yade_script

SCRIPT = REPO / "scripts" / "run_drum.py"


def test_launcher_without_a_build_says_what_to_run(tmp_path):
    fake = tmp_path / "clone"
    (fake / "bin").mkdir(parents=True)
    (fake / "bin" / "yade").write_bytes((REPO / "bin" / "yade").read_bytes())
    (fake / "bin" / "yade").chmod(0o755)
    (fake / "bin" / "yade-batch").symlink_to("yade")
    for tool in ("yade", "yade-batch"):
        p = subprocess.run([str(fake / "bin" / tool), "--version"], capture_output=True, text=True, cwd="/")
        assert p.returncode == 127
        assert f"{tool}: drummix is not built yet; run: bash {fake}/scripts/setup.sh" in p.stderr


def test_drummix_commands_need_no_build_except_run(tmp_path):
    """bin/drummix runs the package on Debian's python3; help and the commands that need no YADE
    work in a clone that was never set up (and set nothing up)."""
    fake = tmp_path / "clone"
    (fake / "bin").mkdir(parents=True)
    (fake / "bin" / "drummix").write_bytes((REPO / "bin" / "drummix").read_bytes())
    (fake / "bin" / "drummix").chmod(0o755)
    (fake / "scripts").symlink_to(REPO / "scripts")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PATH"] = "/usr/local/bin:/usr/bin:/bin"  # whatever python3 comes first, the launcher takes Debian's
    for args, expect in ((["--help"], "usage: bin/drummix COMMAND"), (["run", "--help"], "--rolling-model"),
                         (["campaign", "--help"], "status"), (["timestep", "--help"], "report"),
                         (["postprocess", "--help"], "usage"), (["reproduce", "--help"], "--until")):
        p = subprocess.run([str(fake / "bin" / "drummix"), *args], capture_output=True, text=True, cwd=tmp_path, env=env)
        assert p.returncode == 0 and expect in p.stdout, (args, p.stdout[-500:], p.stderr[-500:])
    assert not (fake / "build").exists()
    p = subprocess.run([str(fake / "bin" / "drummix"), "nope"], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert p.returncode == 2 and "unknown command 'nope'" in p.stderr


def test_launcher_passes_arguments_and_exit_code(tmp_path):
    script = tmp_path / "s.py"
    script.write_text("import sys\nprint('ARGS', sys.argv[1:])\nsys.exit(7)\n")
    p = subprocess.run([str(REPO / "bin" / "yade"), "-n", "-x", str(script), "a b", "k=1"], capture_output=True, text=True,
                       cwd=tmp_path)
    assert p.returncode == 7
    assert "ARGS ['a b', 'k=1']" in p.stdout


def test_main_job_writes_every_output(tmp_path):
    out = tmp_path / "run"
    p = run_yade_script(SCRIPT, *TINY, "--out", str(out))
    assert p.returncode == 0, p.stderr[-3000:]
    params = json.loads((out / "params.json").read_text())
    assert params["commit"] and params["command"] and params["parameters"]["particles"] == 100
    assert 0 < params["fill_fraction"] < 1
    rows = list(csv.DictReader((out / "timeseries.csv").open()))
    assert len(rows) == 5  # t = 0, 0.1, ..., 0.4
    assert [round(float(r["time"]), 6) for r in rows] == pytest.approx([0, 0.1, 0.2, 0.3, 0.4], abs=1e-3)
    assert float(rows[-1]["revolutions"]) == pytest.approx(0.4 * 20 / 60, rel=1e-3)
    assert all(int(r["escaped"]) == 0 for r in rows)
    # the layers start segregated: the first row's Lacey index is far below a mixed bed's
    assert float(rows[0]["lacey"]) < 0.5
    for f in ["mixing_curve.png", "velocity_field.png", "summary.json"]:
        assert (out / f).stat().st_size > 1000, f
    assert len(list((out / "snapshots").glob("*.png"))) >= 2
    vtk = list((out / "vtk").glob("*"))
    assert any(f.suffix in (".vtu", ".vtp", ".vtm") for f in vtk), vtk
    assert len(list((out / "states").glob("*.npz"))) == 5
    # ParaView: collections with simulated time, files that VTK's own reader opens
    import xml.etree.ElementTree as ET
    import vtk
    for pvd, points in (("particles.pvd", 100), ("drum.pvd", params["facets"] * 3)):
        sets = ET.parse(out / pvd).getroot().find("Collection").findall("DataSet")
        times = [float(d.get("timestep")) for d in sets]
        assert len(times) >= 2 and times == sorted(times), pvd
        assert times[0] == pytest.approx(0.0, abs=0.01) and times[-1] == pytest.approx(0.4, abs=0.01)  # rotation time [s]
        for d in sets:
            reader = vtk.vtkXMLUnstructuredGridReader()
            reader.SetFileName(str(out / d.get("file")))
            reader.Update()
            grid = reader.GetOutput()
            assert grid.GetNumberOfPoints() == points, (pvd, d.get("file"))
            if pvd == "particles.pvd":
                assert grid.GetPointData().GetArray("radii") is not None
    summary = json.loads((out / "summary.json").read_text())
    assert "t_mix_lacey" in summary and summary["particle_steps_per_second"] > 0
    # The rotation's wall time split into the steps and the recording between them (exactly, by construction).
    assert 0 < summary["wall_time_stepping"] < summary["wall_time_rotation"] and summary["wall_time_recording"] > 0
    assert summary["wall_time_stepping"] + summary["wall_time_recording"] == pytest.approx(summary["wall_time_rotation"], rel=1e-12)
    assert not list(out.rglob("*.tmp"))  # nothing half-written
    # post-processing from the saved states reproduces the in-run indices exactly
    from drummix.postprocess import main as post
    assert post([str(out), "--into", str(tmp_path / "post")]) == 0
    again = list(csv.DictReader((tmp_path / "post" / "timeseries.csv").open()))
    for a, b in zip(rows, again):
        for col in ("time", "lacey", "entropy", "cells_used", "angle_of_repose", "active_thickness"):
            assert a[col] == b[col], col
    assert (tmp_path / "post" / "mixing_curve.png").exists()


@pytest.mark.parametrize("args,name", [(["--baffle-ratio", "1.0"], "baffle_ratio"), (["--rpm", "0"], "rpm"),
                                       (["--baffles", "-2"], "baffle_count"), (["--particles", "100000"], "n_particles"),
                                       (["--dt-fraction", "0.9"], "dt_fraction"),
                                       # beyond the limit measured for k = 4500 (results/timestep.md), named with it
                                       (["--dt-fraction", "0.25"], "limit measured for cohesion k = 4500"),
                                       (["--duration", "inf"], "not a finite number"), (["--cell-size", "0"], "cell_size"),
                                       (["--wall-cohesion", "nan"], "not a finite number"),
                                       (["--collider-option", "sweep=2"], "collider_option='sweep=2'"),
                                       (["--collider-option", "maxSweepFactor=0.5"], "maxSweepFactor=0.5")])
def test_bad_parameters_stop_before_running(tmp_path, args, name):
    out = tmp_path / "bad"
    p = run_yade_script(SCRIPT, *TINY, "--out", str(out), *args)
    assert p.returncode != 0
    assert name in p.stderr, p.stderr[-2000:]
    assert not out.exists()  # refused before anything was written


def test_collider_options_reach_the_collider(tmp_path):
    """--collider-option NAME=VALUE sets the scene's GridCollider, and params.json records the
    collider's settings (here two sweep settings changed from the scene's defaults; the third,
    the sweep floor, stays the scene's: 0.5, not YADE's 0.1); the settings hold through the
    run's checkpoints, which it reloads (summary.json's collider_at_end)."""
    out = tmp_path / "run"
    p = run_yade_script(SCRIPT, *TINY, "--duration", "0.2", "--record-interval", "0.05", "--checkpoint-interval", "0.05",
                        "--out", str(out), "--collider-option", "maxSweepFactor=2.5", "--collider-option", "targetInterv=40",
                        "--collider-option", "sortInterval=0")
    assert p.returncode == 0, p.stderr[-3000:]
    c = json.loads((out / "params.json").read_text())["collider"]
    assert c["class"] == "GridCollider" and c["maxSweepFactor"] == 2.5 and c["targetInterv"] == 40, c
    assert c["minSweepDistFactor"] == 0.5, c
    # sortInterval is not saved with a scene: set again after each checkpoint's reload (the
    # run continues from the file it wrote), it is still the option at the end, not the default 8
    s = json.loads((out / "summary.json").read_text())["collider_at_end"]
    assert s["sortInterval"] == 0 and s["maxSweepFactor"] == 2.5, s
    # verletDist, not set here: GridCollider drum scenes' 0.1875 particle diameters (scene.GRID_VERLET_DIAMETERS).
    d = json.loads((out / "params.json").read_text())["preset"]["particle_diameter"]
    assert c["verletDist"] == pytest.approx(0.1875 * d, rel=1e-12), (c, d)


def test_collider_option_parsing_and_its_flags():
    from drummix.main import collider_options
    from drummix.presets import ParameterError
    from drummix.slurm import option_flags
    assert collider_options(["maxSweepFactor=3", "targetInterv=60"]) == {"maxSweepFactor": 3.0, "targetInterv": 60}
    assert collider_options(["sortInterval=0"]) == {"sortInterval": 0}
    assert collider_options(None) == {}
    for bad in ("targetInterv=6.5", "verletDist=-1", "maxSweepFactor", "overlapTolerance=inf", "sortInterval=-1", "sortInterval=2.5"):
        with pytest.raises(ParameterError, match="collider_option"):
            collider_options([bad])
    # a sweep file's value (a list) becomes the flag once a value on a SLURM task's command line
    assert option_flags({"collider_option": ["maxSweepFactor=3", "targetInterv=60"]}) == [
        "--collider-option", "maxSweepFactor=3", "--collider-option", "targetInterv=60"]
    assert option_flags({"collider_option": None}) == []


def test_main_job_runs_an_stl_mesh(tmp_path):
    from drummix.geometry import DrumGeometry, drum_mesh, write_stl
    mesh = drum_mesh(DrumGeometry(radius=0.05, length=0.03, baffle_count=2, baffle_ratio=0.4, segments=40, axial_segments=3))
    write_stl(mesh, tmp_path / "d.stl")
    out = tmp_path / "run"
    p = run_yade_script(SCRIPT, *TINY, "--duration", "0.2", "--no-states", "--vtk-interval", "0", "--out", str(out),
                        "--mesh", str(tmp_path / "d.stl"))
    assert p.returncode == 0, p.stderr[-3000:]
    params = json.loads((out / "params.json").read_text())
    assert params["facets"] == len(mesh)
    # a mesh whose facets span the whole period is refused before running, with the remedy
    write_stl(drum_mesh(DrumGeometry(radius=0.05, length=0.03, segments=40, baffle_count=0, baffle_ratio=0.0)), tmp_path / "whole.stl")
    p = run_yade_script(SCRIPT, *TINY, "--out", str(tmp_path / "whole"), "--mesh", str(tmp_path / "whole.stl"))
    assert p.returncode != 0 and "axial span" in p.stderr and "--axial-segments" in p.stderr, p.stderr[-2000:]


@pytest.mark.parametrize("mode", ["periodic", "capped"])
def test_shipped_meshes_run_in_their_mode(tmp_path, mode):
    """A shipped paper mesh (binary STL) in a short run of its mode: periodic cell, or end walls."""
    out = tmp_path / mode
    args = ["--particles", "150", "--duration", "0.05", "--record-interval", "0.05", "--snapshot-interval", "1",
            "--vtk-interval", "0", "--no-states", "--quiet", "--baffles", "4", "--baffle-ratio", "0.5"]
    if mode == "capped":
        args.append("--end-walls")
    mesh = REPO / "meshes" / mode / "drum_R200_L60_nb4_lb0.500.stl"
    p = run_yade_script(SCRIPT, *args, "--out", str(out), "--mesh", str(mesh))
    assert p.returncode == 0, p.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    from drummix.geometry import read_stl
    assert summary["facets"] == len(read_stl(mesh)) and summary["particles"] == 150
    assert summary["final_lacey"] == summary["final_lacey"]  # a number: the run recorded its indices


def test_mesh_file_that_does_not_parse_is_refused(tmp_path):
    bad = tmp_path / "bad.stl"
    bad.write_text("solid drum\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 nope\n")
    out = tmp_path / "bad"
    p = run_yade_script(SCRIPT, *TINY, "--out", str(out), "--mesh", str(bad))
    assert p.returncode != 0 and "bad.stl" in p.stderr and "bad vertex" in p.stderr, p.stderr[-2000:]
    assert not out.exists()


def yade_batch(tmp_path, columns: list[str], rows: list[list]) -> subprocess.CompletedProcess:
    """Write a yade-batch table (values as Python literals) and run run_drum.py over it, one job
    at a time, in tmp_path; its logs go to tmp_path (else next to the script, in the tree)."""
    table = tmp_path / "cases.table"
    table.write_text("\n".join([" ".join(columns), *(" ".join(repr(v) for v in r) for r in rows)]) + "\n")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run([str(REPO / "bin" / "yade-batch"), "-j", "1", "--disable-pynotify", "--log", str(tmp_path / "@.log"),
                           str(table), str(SCRIPT)],
                          capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env, stdin=subprocess.DEVNULL)


class Word(str):
    """A table cell written as is (a description), not as a Python literal."""
    def __repr__(self) -> str:
        return str(self)


def test_yade_batch_runs_the_main_job_from_a_table(tmp_path):
    """yade-batch passes no script arguments: every setting is a table column."""
    tiny = dict(radius=0.05, length=0.03, particles=100, rpm=20.0, duration=0.3, record_interval=0.1,
                snapshot_interval=0.3, vtk_interval=0.0, quiet=True, no_states=True)
    cases = (("k0", 0.0, 0.0), ("k1500", 1500.0, 0.5))
    p = yade_batch(tmp_path, ["description", "cohesion", "baffle_ratio", "out", *tiny],
                   [[Word(case), k, ratio, str(tmp_path / case), *tiny.values()] for case, k, ratio in cases])
    logs = "".join(f.read_text()[-2000:] for f in tmp_path.glob("*.log"))
    assert p.returncode == 0, (p.stdout[-3000:], logs)
    for case, k, ratio in cases:
        params = json.loads((tmp_path / case / "params.json").read_text())
        assert params["parameters"]["cohesion"] == k and params["parameters"]["baffle_ratio"] == ratio
        assert params["parameters"]["particles"] == 100
        assert (tmp_path / case / "summary.json").exists()


def test_yade_batch_table_without_out_column_gives_each_line_its_folder(tmp_path):
    """Lines of a table without an out column write to out/<description>, never to one shared
    folder (where the second line would find the first one's summary and return at once)."""
    tiny = dict(radius=0.05, length=0.03, particles=60, rpm=20.0, duration=0.2, record_interval=0.1,
                snapshot_interval=0.2, vtk_interval=0.0, quiet=True, no_states=True)
    cases = (("first", 0.0), ("second", 1500.0))
    p = yade_batch(tmp_path, ["description", "cohesion", *tiny], [[Word(case), k, *tiny.values()] for case, k in cases])
    assert p.returncode == 0, p.stdout[-3000:]
    for case, k in cases:
        params = json.loads((tmp_path / "out" / case / "params.json").read_text())
        assert params["parameters"]["cohesion"] == k
        assert (tmp_path / "out" / case / "summary.json").exists()
    assert not (tmp_path / "out" / "main").exists()


def test_example_table_parses_with_run_drum_options():
    """campaigns/example.table names only run_drum.py options (what yade-batch would refuse)."""
    from drummix.main import parser
    known = {a.dest for a in parser()._actions}
    rows = [ln.split() for ln in (REPO / "campaigns" / "example.table").read_text().splitlines()
            if ln.strip() and not ln.startswith("#")]
    assert rows[0][0] == "description" and set(rows[0][1:]) <= known
    assert len(rows) >= 3 and all(len(r) == len(rows[0]) for r in rows)


def test_timing_adds_up_engine_times_over_checkpoints(tmp_path):
    """--timing: summary.json's engine_seconds holds each engine's wall time over the whole
    rotation, summed over the checkpoints' reloads (each O.load makes the engines anew, their
    clocks at zero). With a checkpoint every record (three reloads in 0.4 s), times that were
    not carried over would cover the last quarter only (< 0.3 of the stepping time); the engines
    are the step, and what else O.run spends (YADE's loop, the ms poll of run_steps, the thread
    start per record: ~1 ms of ~30 ms a record here) leaves them >= 0.6 of it."""
    out = tmp_path / "run"
    p = run_yade_script(SCRIPT, *TINY, "--vtk-interval", "0", "--timing", "--checkpoint-interval", "0.1", "--out", str(out))
    assert p.returncode == 0, p.stderr[-3000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["steps"] == 4 * round(0.1 / s["dt"])  # four records of whole steps
    assert 1 <= s["collider_runs"] <= s["steps"]
    engines = s["engine_seconds"]
    for name in ("ForceResetter", "GridCollider", "VerletInteractionLoop", "DrumRotationEngine", "LeanNewtonIntegrator"):
        assert any(k.startswith(name) for k in engines), (name, engines)
    assert all(v >= 0 for v in engines.values())
    total = sum(engines.values())
    assert 0.6 * s["wall_time_stepping"] <= total <= s["wall_time_stepping"], (total, s["wall_time_stepping"])
    # timing.csv: one row a record (none twice over the reloads), clocks that only go forward,
    # ending where the summary does
    rows = list(csv.DictReader((out / "timing.csv").open()))
    assert [int(r["record"]) for r in rows] == [0, 1, 2, 3, 4]
    walls = [float(r["wall"]) for r in rows]
    assert walls == sorted(walls) and float(rows[-1]["stepping"]) == pytest.approx(s["wall_time_stepping"])
    assert int(rows[-1]["steps"]) == s["steps"] and int(rows[-1]["collider_runs"]) == s["collider_runs"]
    assert int(rows[0]["steps"]) == 0
    # without --timing: no engine times, the collider still counted
    out2 = tmp_path / "plain"
    p = run_yade_script(SCRIPT, *TINY, "--vtk-interval", "0", "--duration", "0.1", "--out", str(out2))
    assert p.returncode == 0, p.stderr[-3000:]
    s2 = json.loads((out2 / "summary.json").read_text())
    assert s2["engine_seconds"] is None and s2["collider_runs"] >= 0 and s2["steps"] == round(0.1 / s2["dt"])
    assert not (out2 / "timing.csv").exists()
