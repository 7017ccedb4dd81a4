"""The main job: a paper-preset drum run that writes a mixing curve, pictures and a CSV.

Run with ``bin/yade -n -x scripts/run_drum.py [options]`` (see ``--help``); under
``bin/yade-batch TABLE scripts/run_drum.py`` each table line is one job whose columns (named
like the long options with '_' for '-', values as Python literals) override the defaults.
"""
from __future__ import annotations

import argparse
import functools
import io
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from .mixing import Grid, IndexSettings, bed_metrics
from .presets import ROLLING_MODELS, DrumPreset, ParameterError, ParticleMaterial, check_range
from .scene import COLLIDER_OPTIONS, collider_options, run_steps
from .recorder import CsvSeries, atomic_write_bytes, atomic_write_json, provenance, read_rows

# timing.csv (--timing): per record, since the rotation started: wall time [s], of it in the steps
# [s], steps, collider runs.
TIMING_COLUMNS = ["record", "time", "wall", "stepping", "steps", "collider_runs"]
COLUMNS = ["record", "time", "revolutions", "kinetic_energy", "particles", "escaped", "lacey", "entropy", "cells_used",
           "mean_per_cell", "angle_of_repose", "active_thickness", "active_speed"]


def finite(text: str) -> float:
    """argparse type: a finite float (inf and nan are refused with the value named)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


@functools.lru_cache(maxsize=1)
def option_actions() -> dict[str, argparse.Action]:
    """run_drum.py's options by argparse dest (help left out), built once: campaigns ask per case."""
    return {a.dest: a for a in parser()._actions if a.dest != "help"}


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="run_drum.py", description=__doc__.split("\n\n")[0])
    a = p.add_argument
    f = finite
    a("--out", default="out/main", help="output folder (default out/main)")
    a("--cohesion", type=f, default=4500.0, help="cohesion energy density k [J/m^3] (default 4500; the paper: 1500 low, 4500 high)")
    a("--baffles", type=int, default=4, help="number of baffles N_b (default 4)")
    a("--baffle-ratio", type=f, default=0.5, help="baffle length L_b/R [-], in [0, 1) (default 0.5)")
    a("--rpm", type=f, default=10.0, help="drum speed [rev/min] (default 10)")
    a("--ramp", type=f, default=0.0, help="linear ramp-up of the drum speed at the start [s] (default 0)")
    a("--mesh", default=None, help="drum mesh as STL, binary or ASCII (axis along y through x = z = 0, ends at y = 0 and L) "
                                   "instead of the generated one: meshes/periodic/ for the default run, meshes/capped/ with --end-walls")
    a("--mesh-scale", type=f, default=1.0, help="factor from the mesh file's unit to metres (0.001 for millimetres; default 1)")
    a("--duration", type=f, default=12.0, help="simulated rotation time [s] (default 12, the paper's Fig. 2)")
    a("--particles", type=int, default=5500, help="number of particles (default 5500)")
    a("--diameter", type=f, default=0.007, help="particle diameter d_p [m] (default 0.007)")
    a("--radius", type=f, default=0.2, help="drum radius R [m] (default 0.2)")
    a("--length", type=f, default=0.06, help="drum length L [m], the axial period (default 0.06)")
    a("--end-walls", action="store_true", help="close the drum with end caps instead of an axially periodic cell")
    a("--wall-restitution", type=f, default=None, help="particle-wall restitution [-] (default: the particles')")
    a("--wall-friction", type=f, default=None, help="particle-wall static friction [-] (default: the particles')")
    a("--wall-rolling-friction", type=f, default=None, help="particle-wall rolling friction [-] (default: the particles')")
    a("--wall-cohesion", type=f, default=None, help="particle-wall cohesion energy density [J/m^3] (default: the particles')")
    a("--dt-fraction", type=f, default=0.2,
      help="time step as a fraction of the Rayleigh time [-], up to the limit measured for the cohesion (default 0.2)")
    a("--dt-unchecked", action="store_true",
      help="allow dt fractions beyond the stable limit measured for the cohesion (up to 0.3): for time-step studies")
    a("--rolling-model", choices=ROLLING_MODELS, default="standard",
      help="rolling friction: 'standard' (EDEM's, the paper's; default) or 'relative' (as LIGGGHTS cdt)")
    a("--record-interval", type=f, default=0.1, help="simulated time between CSV rows [s] (default 0.1)")
    a("--snapshot-interval", type=f, default=2.0, help="simulated time between PNG snapshots [s] (default 2)")
    a("--vtk-interval", type=f, default=0.5, help="simulated time between VTK files [s]; 0: none (default 0.5)")
    a("--cell-size", type=f, default=None, help="mixing grid cell size [m] (default 3 d_p)")
    a("--n-min", type=int, default=10, help="minimum particles per cell for the indices (default 10)")
    a("--threshold", type=f, default=0.9, help="mixing index threshold for t_R [-] (default 0.9)")
    a("--seed", type=int, default=1, help="random seed of the initial packing (default 1)")
    a("--no-states", action="store_true", help="do not save particle states (npz) at each record")
    a("--stop-when-mixed", type=f, default=0.0,
      help="stop once the Lacey index has stayed at or above --threshold for this long [s]; 0: run the full duration (default 0)")
    a("--checkpoint-interval", type=f, default=0.0,
      help="simulated time between checkpoints (O.save) [s]; 0: none (default 0). A killed run restarted with the same --out "
           "continues from its last checkpoint")
    a("--no-resume", dest="resume", action="store_false",
      help="start afresh even if --out holds a checkpoint or a finished run (by default a run resumes)")
    a("--collider-option", action="append", default=None, metavar="NAME=VALUE",
      help="a GridCollider setting for this run, repeatable: " + ", ".join(f"{k} [{u}]" for k, u in COLLIDER_OPTIONS.items())
           + " (default: the scene's; e.g. maxSweepFactor=3 targetInterv=60). Changes which potential pairs exist, "
             "so results differ from the default's by rounding")
    a("--timing", action="store_true",
      help="time every engine (YADE's O.timingEnabled): summary.json's engine_seconds gives each engine's wall time over "
           "the rotation, the rest of wall_time_stepping being YADE's own loop; timing.csv the wall time, steps and collider "
           "runs at each record")
    a("--quiet", action="store_true", help="no progress lines")
    return p


def last_record(duration: float, interval: float) -> int:
    """The last record of a run of ``duration`` seconds (records 0 .. this, one every ``interval``)."""
    return int(math.floor(duration / interval + 1e-9))


def preset_from(args: argparse.Namespace) -> DrumPreset:
    particle = ParticleMaterial(cohesion=args.cohesion)
    wall_overrides = {k: v for k, v in dict(restitution=args.wall_restitution, static_friction=args.wall_friction,
                                            rolling_friction=args.wall_rolling_friction, cohesion=args.wall_cohesion).items()
                      if v is not None}
    wall = ParticleMaterial(**{**particle.__dict__, **wall_overrides}) if wall_overrides else None
    return DrumPreset(drum_radius=args.radius, drum_length=args.length, particle_diameter=args.diameter,
                      n_particles=args.particles, rpm=args.rpm, ramp_time=args.ramp, baffle_count=args.baffles if args.baffle_ratio > 0 else 0,
                      baffle_ratio=args.baffle_ratio, particle=particle, wall=wall, periodic=not args.end_walls,
                      dt_fraction=args.dt_fraction, seed=args.seed, rolling_model=args.rolling_model)


def check_args(args: argparse.Namespace) -> None:
    # yade-batch table values bypass argparse's types
    for name, value in vars(args).items():
        if isinstance(value, float):
            check_range(name, value, math.isfinite(value), "a finite number")
    check_range("duration", args.duration, args.duration > 0, "> 0 s")
    check_range("record_interval", args.record_interval, 0 < args.record_interval <= args.duration, "0 < interval <= duration s")
    check_range("snapshot_interval", args.snapshot_interval, args.snapshot_interval > 0, "> 0 s")
    check_range("vtk_interval", args.vtk_interval, args.vtk_interval >= 0, ">= 0 s")
    check_range("threshold", args.threshold, 0 < args.threshold < 1.2, "0 < threshold < 1.2")
    check_range("n_min", args.n_min, args.n_min >= 1, ">= 1")
    if args.cell_size is not None:
        check_range("cell_size", args.cell_size, args.cell_size > 0, "> 0 m")
    check_range("stop_when_mixed", args.stop_when_mixed, args.stop_when_mixed >= 0, ">= 0 s")
    check_range("checkpoint_interval", args.checkpoint_interval, args.checkpoint_interval >= 0, ">= 0 s")
    collider_options(args.collider_option)


def batch_args(args: argparse.Namespace) -> argparse.Namespace:
    """Under yade-batch (YADE_BATCH names the table line) take parameters from the table:
    columns are named like the long options with '_' for '-', values are Python literals
    (quote strings); columns left out keep the defaults. Without an ``out`` column a line
    writes to out/<its description>."""
    if not os.environ.get("YADE_BATCH"):
        return args
    from yade import utils
    defaults = dict(vars(args))
    utils.readParamsFromTable(noTableOk=True, unknownOk=False, **defaults)
    from yade import O
    from yade.params import table
    for k in defaults:
        setattr(args, k, getattr(table, k))
    given = O.tags["params"].split(",") if "params" in O.tags.keys() else []
    if not any(p.startswith("out=") for p in given):
        # No out column: each line its own folder, named by its description (given or made up by
        # yade-batch from the line's values), so lines never share or skip each other's results.
        safe = "".join(c if c.isalnum() or c in "._-" else "_" for c in O.tags["description"])
        args.out = str(Path(defaults["out"]).parent / safe)
    return args


class Progress:
    def __init__(self, total: float, quiet: bool, n_particles: int):
        self.total, self.quiet, self.n = total, quiet, n_particles
        self.t_wall0 = time.time()
        self.iter0 = None

    def __call__(self, t: float, iteration: int) -> str:
        if self.iter0 is None:
            self.iter0, self.t_wall0 = iteration, time.time()
            return ""
        wall = time.time() - self.t_wall0
        frac = t / self.total
        eta = wall / frac * (1 - frac) if frac > 0 else float("nan")
        rate = (iteration - self.iter0) * self.n / wall if wall > 0 else float("nan")
        line = (f"t = {t:6.2f} / {self.total:g} s ({100 * frac:5.1f} %), wall {wall:6.0f} s, ETA {eta:6.0f} s, "
                f"{rate:.3g} particle-steps/s")
        if not self.quiet:
            print(line, flush=True)
        return line


PVD_FILES = {"particles.pvd": "drum-spheres.", "drum.pvd": "drum-facets."}


def write_pvd(out: Path, dt: float, t0: float) -> None:
    """ParaView collections of the VTK files, with simulated time since rotation started as
    their time axis: particles.pvd (spheres) and drum.pvd (facets), beside vtk/."""
    from xml.sax.saxutils import quoteattr
    from .recorder import atomic_write_bytes
    for name, prefix in PVD_FILES.items():
        files = []
        for f in (out / "vtk").glob(prefix + "*.vtu"):
            it = f.name[len(prefix):-len(".vtu")]
            if it.isdigit():
                files.append((int(it), f))
        lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1">', "  <Collection>"]
        for it, f in sorted(files):
            # The recorder runs after the integrator: its files hold the state at the end of step it.
            lines.append(f'    <DataSet timestep="{(it + 1) * dt - t0:.6f}" group="" part="0" file={quoteattr("vtk/" + f.name)}/>')
        lines += ["  </Collection>", "</VTKFile>", ""]
        atomic_write_bytes(out / name, "\n".join(lines).encode())


CHECKPOINT_META = "checkpoint.json"


def engine_seconds(so_far: dict[str, float] | None) -> dict[str, float] | None:
    """so_far plus each engine's time since it was made or loaded (O.timingEnabled) [s], by class
    (and label); None without timing. A checkpoint's O.load makes the engines anew, so the run
    adds their times up before each one."""
    from yade import O
    if so_far is None:
        return None
    out = dict(so_far)
    for i, e in enumerate(O.engines):
        name = type(e).__name__ + (f" ({e.label})" if e.label else "")
        name = name if sum(1 for f in O.engines[:i] if type(f) is type(e) and f.label == e.label) == 0 else f"{name} #{i}"
        out[name] = out.get(name, 0.0) + e.execTime * 1e-9
    return out


def collider_runs() -> int:
    """How often the scene's colliders have run (GridCollider, InsertionSortCollider: numAction,
    kept in a saved scene)."""
    from yade import O
    from yade.wrapper import Collider
    return sum(e.numAction for e in O.engines if isinstance(e, Collider))


def save_checkpoint(out: Path, ds, state: dict) -> None:
    """O.save to a new file, then point checkpoint.json at it (renamed last, so a kill at any
    moment leaves a consistent pair), then drop the previous file. YADE's binary format without
    compression: 0.5 s to save and load the 5500-particle drum against 1.7 s as .yade.bz2 (twice
    the size, ~7 MB, one file per run); checkpoints written as .yade.bz2 before still load."""
    from yade import O
    stem = f"checkpoint-{state['next_record']:05d}"
    name = stem + ".yade"
    O.save(str(out / (stem + ".tmp.yade")))  # (O.save picks the format by the ending)
    os.replace(out / (stem + ".tmp.yade"), out / name)
    old = None
    meta_path = out / CHECKPOINT_META
    if meta_path.exists():
        old = json.loads(meta_path.read_text()).get("file")
    atomic_write_json(meta_path, dict(state, file=name, particle_ids=ds.particle_ids, facet_ids=ds.facet_ids,
                                      baffle_ids=ds.baffle_ids, colors=ds.colors.tolist(), t0=ds.t0, dt=ds.dt,
                                      settle_time=ds.settle_time, fill_fraction=ds.fill_fraction))
    if old and old != name and (out / old).exists():
        (out / old).unlink()


def load_checkpoint(out: Path, preset, collider: dict | None = None):
    """(scene, loop state) from out's checkpoint, or None when there is none; ``collider``: the
    run's collider options, set again (unsaved ones come back as defaults)."""
    from yade import O
    from . import scene
    meta_path = out / CHECKPOINT_META
    if not meta_path.exists():
        return None
    m = json.loads(meta_path.read_text())
    O.load(str(out / m["file"]))
    scene.apply_collider_options(collider)
    drum = scene.engine_named("DrumRotationEngine")
    geometry = scene.geometry_of(preset)
    ds = scene.DrumScene(preset, geometry, tuple(drum.center), m["particle_ids"], m["facet_ids"], m["baffle_ids"], drum,
                         m["dt"], t0=m["t0"], colors=np.array(m["colors"], dtype=int), settle_time=m["settle_time"],
                         fill_fraction=m["fill_fraction"])
    return ds, m


def validated_preset(args: argparse.Namespace) -> DrumPreset:
    """The run's preset, every option and the mesh checked before anything is built or written
    (a bad one raises ParameterError / ValueError naming it)."""
    from . import scene
    check_args(args)
    preset = preset_from(args)
    scene.validate(preset, measured_dt_limit=not args.dt_unchecked)
    if args.mesh:
        scene.load_mesh(args.mesh, scene.geometry_of(preset), preset.periodic, args.mesh_scale)
    return preset


def run(args: argparse.Namespace) -> dict:
    from yade import O
    from . import scene
    preset = validated_preset(args)
    out = Path(args.out)
    if (out / "summary.json").exists() and args.resume:
        return json.loads((out / "summary.json").read_text())  # finished before: nothing to do
    cell = args.cell_size if args.cell_size is not None else 3 * args.diameter
    settings = IndexSettings(cell_size=cell, n_min=args.n_min)
    settings.validate()
    log = (lambda s: None) if args.quiet else (lambda s: print(s, flush=True))
    grid = Grid.covering(0.0, 0.0, preset.drum_radius, cell)
    collider = collider_options(args.collider_option)  # (checked at parsing: cannot fail here)
    restored = load_checkpoint(out, preset, collider) if args.resume else None
    t_build = time.time()
    if restored:
        ds, loop = restored
        meta = json.loads((out / "params.json").read_text())
        rows = [r for r in read_rows(out / "timeseries.csv") if int(r["record"]) < loop["next_record"]]
        # Said even with --quiet (not a progress line): a case's log must show that it resumed.
        print(f"resuming {out} at t = {ds.time():.2f} s (record {loop['next_record']})", flush=True)
        # Which code ran the rest: params.json (and the summary) list every resumption.
        meta.setdefault("resumed", []).append(dict(provenance(sys.argv), time=ds.time(), record=loop["next_record"]))
        atomic_write_json(out / "params.json", meta)
        CsvSeries.rewrite(out / "timeseries.csv", COLUMNS, rows)
        if (out / "timing.csv").exists():
            CsvSeries.rewrite(out / "timing.csv", TIMING_COLUMNS,
                              [r for r in read_rows(out / "timing.csv") if int(r["record"]) < loop["next_record"]])
    else:
        for stale in out.glob("checkpoint*"):
            stale.unlink()
        (out / "snapshots").mkdir(parents=True, exist_ok=True)
        ds = scene.build(preset, progress=log, mesh_file=args.mesh, mesh_scale=args.mesh_scale,
                         measured_dt_limit=not args.dt_unchecked, collider_options=collider)
        meta = dict(provenance(sys.argv), parameters=vars(args), preset=preset.to_dict(), dt=ds.dt,
                    particles=len(ds.particle_ids), facets=len(ds.facet_ids), fill_fraction=ds.fill_fraction,
                    settle_time=ds.settle_time, settle_ke_per_particle=ds.settle_ke, settled=ds.settled,
                    settle_ke_total_per_particle=ds.settle_ke_total,
                    index_settings=settings.as_dict(), area_law="EdemV1", rolling_model=preset.rolling_model,
                    threads=O.numThreads, columns=COLUMNS, collider=scene.collider_settings(COLLIDER_OPTIONS))
        atomic_write_json(out / "params.json", meta)
        for old in ("timeseries.csv", "timing.csv"):
            if (out / old).exists():
                (out / old).unlink()
        if args.vtk_interval > 0:
            from yade.wrapper import VTKRecorder
            (out / "vtk").mkdir(exist_ok=True)
            O.engines = O.engines + [VTKRecorder(fileName=str(out / "vtk" / "drum-"),
                                                 recorders=["spheres", "facets", "colors", "velocity"],
                                                 iterPeriod=max(1, int(round(args.vtk_interval / ds.dt))), label="vtk")]
        loop = dict(next_record=0, next_snap=0.0, next_checkpoint=args.checkpoint_interval, wall=0.0, steps=0, stepping=0.0,
                    build_wall=time.time() - t_build, mixed_since=None, collider_runs0=collider_runs(),
                    engine_seconds={} if args.timing else None)
    # (a checkpoint of a run without --timing, or older: engine times unknown for the whole run)
    timed = args.timing and loop.get("engine_seconds") is not None
    if args.timing and not timed:
        print(f"--timing: {out}'s checkpoint was written without it: no engine times for this run", flush=True)
    if not timed and (out / "timing.csv").exists():
        (out / "timing.csv").unlink()  # the part before the resume only: not the run's
    O.timingEnabled = timed
    series = CsvSeries(out / "timeseries.csv", COLUMNS)
    timing = CsvSeries(out / "timing.csv", TIMING_COLUMNS) if timed else None
    progress = Progress(args.duration, args.quiet, len(ds.particle_ids))
    steps_per_record = max(1, int(round(args.record_interval / ds.dt)))
    n_records = last_record(args.duration, args.record_interval)
    if not args.no_states:
        (out / "states").mkdir(exist_ok=True)
    wall0, iter0 = time.time() - loop["wall"], O.iter - loop["steps"]
    # Wall time inside O.run; unknown (None) after resuming from a checkpoint that did not count it.
    stepping = loop.get("stepping")
    for rec in range(loop["next_record"], n_records + 1):
        if rec > 0:
            t_run = time.time()
            run_steps(steps_per_record)
            if stepping is not None:
                stepping += time.time() - t_run
        t = ds.time()
        s = ds.state()
        esc = ds.escaped(state=s)
        row = dict(record=rec, time=t, revolutions=ds.revolutions(), kinetic_energy=scene.kinetic_energy(ds),
                   particles=len(ds.particle_ids), escaped=esc,
                   **bed_metrics(s["x"], s["z"], s["vx"], s["vz"], s["color"], grid, settings, preset.drum_radius,
                                 args.diameter))
        series.append(row)
        if timing is not None:  # the run's speed as it goes (wall clock: not in timeseries.csv, which reruns reproduce)
            timing.append(dict(record=rec, time=t, wall=time.time() - wall0, stepping=stepping, steps=O.iter - iter0,
                               collider_runs=collider_runs() - loop["collider_runs0"]))
        if not args.no_states:
            # float64: a recomputation must put every particle in the same cell as the run did
            np.savez_compressed(out / "states" / f"state_{rec:05d}.npz", time=t, angle=ds.angle(), **s)
        if t >= loop["next_snap"] - 1e-9:
            section_picture(out / "snapshots" / f"snap_{t:06.2f}s.png", ds, s, t, args)
            loop["next_snap"] += args.snapshot_interval
        progress(t, O.iter)
        if args.vtk_interval > 0:
            write_pvd(out, ds.dt, ds.t0)
        if esc:
            raise RuntimeError(f"{esc} particle(s) left the drum at t = {t:.3f} s; results so far are in {out}")
        if args.stop_when_mixed > 0:
            mixed = row["lacey"] >= args.threshold
            loop["mixed_since"] = (loop["mixed_since"] if loop["mixed_since"] is not None else t) if mixed else None
            if mixed and t - loop["mixed_since"] >= args.stop_when_mixed - 1e-9:
                log(f"mixed: Lacey >= {args.threshold} since t = {loop['mixed_since']:.2f} s; stopping at {t:.2f} s")
                break
        if args.checkpoint_interval > 0 and t >= loop["next_checkpoint"] - 1e-9 and rec < n_records:
            loop.update(next_record=rec + 1, wall=time.time() - wall0, steps=O.iter - iter0, stepping=stepping,
                        next_checkpoint=loop["next_checkpoint"] + args.checkpoint_interval,
                        engine_seconds=engine_seconds(loop.get("engine_seconds") if timed else None))
            save_checkpoint(out, ds, loop)
            # Continue from the file just written, exactly as a resumed run would: this makes a
            # killed-and-resumed run identical to an uninterrupted one (O.load rebuilds the
            # collider and interaction order, which changes round-off).
            O.load(str(out / json.loads((out / CHECKPOINT_META).read_text())["file"]))
            scene.apply_collider_options(collider)
            ds.engine = scene.engine_named("DrumRotationEngine")
    wall = time.time() - wall0
    runs0 = loop.get("collider_runs0")
    summary = finish(out, args, meta, wall, (O.iter - iter0) * len(ds.particle_ids) / wall, loop["build_wall"], ds,
                     stepping=stepping, steps=O.iter - iter0, collider_runs=None if runs0 is None else collider_runs() - runs0,
                     engines=engine_seconds(loop.get("engine_seconds") if timed else None))
    for f in out.glob("checkpoint*"):
        f.unlink()
    return summary


def section_picture(path: Path, ds, s: dict, t: float, args) -> None:
    """The transverse section of state ``s`` at rotation time t, baffles at the drum's angle."""
    from . import plots
    g = ds.geometry
    plots.snapshot(path, s["x"], s["z"], s["color"], ds.radius, ds.preset.particle_diameter,
                   g.baffle_angles() if g.baffle_ratio > 0 else (), g.baffle_ratio, ds.angle(),
                   title=f"t = {t:.1f} s, k = {args.cohesion:g} J/m$^3$, $L_b/R$ = {args.baffle_ratio:g}")


def finish(out: Path, args, meta: dict, wall: float, rate: float, build_wall: float, ds, stepping: float | None,
           steps: int | None = None, collider_runs: int | None = None, engines: dict[str, float] | None = None) -> dict:
    from . import scene
    from .postprocess import summarise, write_figures
    rows = read_rows(out / "timeseries.csv")
    # Of the rotation's wall time: in the time steps, and in the recording between them (indices,
    # states, pictures, checkpoints), so that a user sees what the Python side costs.
    summary = dict(meta, wall_time_rotation=wall, wall_time_stepping=stepping,
                   wall_time_recording=None if stepping is None else wall - stepping,
                   wall_time_build_and_settle=build_wall, particle_steps_per_second=rate,
                   # the rotation's steps, and its collider runs (None: resumed from a checkpoint that did not count them)
                   steps=steps, collider_runs=collider_runs, engine_seconds=engines,
                   # the collider's settings at the end (params.json has them at the start)
                   collider_at_end=scene.collider_settings(COLLIDER_OPTIONS),
                   **summarise(rows, args.threshold, ds.preset.rpm / 60.0))
    s = ds.state()
    write_figures(out, rows, summary, args.threshold, ds.preset.rpm / 60.0, s, ds.radius, args.diameter)
    # The final section, as a picture and as a compact state (kilobytes: what a campaign commits).
    t_end = float(rows[-1]["time"]) if rows else 0.0
    section_picture(out / "final_snapshot.png", ds, s, t_end, args)
    buf = io.BytesIO()
    np.savez_compressed(buf, time=t_end, angle=ds.angle(), x=s["x"].astype(np.float32), z=s["z"].astype(np.float32),
                        color=s["color"].astype(np.int8))
    atomic_write_bytes(out / "final_state.npz", buf.getvalue())
    atomic_write_json(out / "summary.json", summary)
    return summary


def main(argv: list[str] | None = None) -> int:
    p = parser()
    args = batch_args(p.parse_args(argv))
    try:
        summary = run(args)
    except ParameterError as exc:
        p.exit(2, f"{p.prog}: error: {exc}\n")
    if not args.quiet:
        print(f"done: {args.out} (t_R Lacey = {summary['t_mix_lacey']}, entropy = {summary['t_mix_entropy']})")
    return 0
