#!/usr/bin/python3
"""Whole runs side by side: drummix (`bin/drummix run`, analysis and recording as in a campaign)
and LIGGGHTS 3.8 on the identical paper drum (5500 particles, Table 1, k = 4500 J/m^3, 4 baffles
of L_b/R = 0.5, periodic, 10 rpm, the same STL, the same settled bed, the same dt), interleaved
over --rounds rounds, at each thread count (ours: OpenMP threads; LIGGGHTS: MPI ranks). Not a
test. LIGGGHTS is installed from Debian when missing (needs root), without its recommended
paraview (which would remove the VTK packages YADE's build needs).

    /usr/bin/python3 bench/bench_vs_liggghts.py [--duration 10] [--rounds 5] [--threads 1,2]
                                                [--length-factors 1,4,16] [--concurrent]

--concurrent (one thread against one rank) runs each round's two codes at the same time on one
CPU, which this VM needs: its speed drifts by up to 1.8x between runs minutes apart, and two
processes sharing a CPU in millisecond slices see the same drift.

--length-factors runs the scaling series too: drums F times as long (the same radius, baffles
and fill: F x 5500 particles, 3F rings of facets along the axis so that the facets keep their
size), whose cost per particle-step should not grow with F.

Figures: particle-steps per second over the rotation (each code's own clock around its time loop:
our run's `wall_time_rotation`, LIGGGHTS' "Loop time"), best and median over rounds, and the
ratio ours / LIGGGHTS per round (median and best). The rotation starts from the bed our first run
settled (its `states/state_00000.npz`), so both codes turn the same particles from the same places.
Writes results/bench/liggghts-<threads>.json and the section of results/benchmarks.md between
its markers (with --out DIR: the JSONs in DIR only, for trial runs).
"""
from __future__ import annotations

import argparse
import concurrent.futures
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))
import numpy as np  # noqa: E402

from drummix import liggghts  # noqa: E402
from drummix.presets import paper_preset  # noqa: E402
from drummix.recorder import atomic_write_bytes, atomic_write_json, cpu_model, provenance, replace_section  # noqa: E402

MESH = REPO / "meshes" / "periodic" / "drum_R200_L60_nb4_lb0.500.stl"
OUT = REPO / "results" / "bench"
SECTION = "bench_vs_liggghts"  # the marked section of results/benchmarks.md (recorder.replace_section)
BEGIN, END = f"<!-- {SECTION}: begin -->", f"<!-- {SECTION}: end -->"


def ensure_liggghts() -> None:
    if liggghts.available():
        return
    if os.geteuid() != 0:
        sys.exit("bench_vs_liggghts: liggghts is not installed and this is not root: "
                 "apt-get install --no-install-recommends liggghts")
    print("+ apt-get install --no-install-recommends liggghts", flush=True)
    subprocess.run(["apt-get", "install", "-y", "--no-install-recommends", "liggghts"], check=True,
                   env=dict(os.environ, DEBIAN_FRONTEND="noninteractive"))


def scaled_preset(factor: int):
    """The benchmark's scene, `factor` times as long along the (periodic) axis."""
    base = paper_preset(4500.0, rolling_model="relative")
    return base.with_overrides(drum_length=factor * base.drum_length, n_particles=factor * base.n_particles)


def mesh_for(factor: int, work: Path) -> Path:
    """The committed mesh for the paper drum; for a longer drum one made alike (3 rings per 60 mm)."""
    if factor == 1:
        return MESH
    from drummix.geometry import DrumGeometry, drum_mesh, write_stl
    preset = scaled_preset(factor)
    path = work / f"drum_R200_L{round(preset.drum_length * 1000)}_nb4_lb0.500.stl"
    if not path.exists():
        work.mkdir(parents=True, exist_ok=True)
        write_stl(drum_mesh(DrumGeometry(radius=preset.drum_radius, length=preset.drum_length, baffle_count=4,
                                         baffle_ratio=0.5, axial_segments=3 * factor)), path, binary=True)
    return path


def ours_command(out: Path, duration: float, factor: int, mesh: Path, collider_options: dict | None = None) -> list[str]:
    cmd = [str(REPO / "bin" / "drummix"), "run", "--out", str(out), "--duration", str(duration), "--mesh", str(mesh),
           "--rolling-model", "relative", "--no-resume", "--quiet", "--vtk-interval", "0", "--timing"]
    if factor != 1:
        preset = scaled_preset(factor)
        cmd += ["--length", repr(preset.drum_length), "--particles", str(preset.n_particles)]
    for name, value in sorted((collider_options or {}).items()):
        cmd += ["--collider-option", f"{name}={value}"]
    return cmd


def ours_env(threads: int) -> dict:
    return dict(os.environ, DRUMMIX_THREADS=str(threads), OMP_NUM_THREADS=str(threads))


def run_ours(work: Path, threads: int, duration: float, collider_options: dict | None = None, factor: int = 1) -> dict:
    out = work / "ours"
    shutil.rmtree(out, ignore_errors=True)
    cmd = ours_command(out, duration, factor, mesh_for(factor, work.parent), collider_options)
    print("+", " ".join(cmd), f"(DRUMMIX_THREADS={threads})", flush=True)
    t0 = time.time()
    subprocess.run(cmd, check=True, env=ours_env(threads), stdout=subprocess.DEVNULL)
    return ours_result(out, threads, duration, collider_options, time.time() - t0)


def ours_result(out: Path, threads: int, duration: float, collider_options: dict | None, wall: float) -> dict:
    """The row of a finished run of ours in `out`."""
    s = json.loads((out / "summary.json").read_text())
    steps = int(round(duration / s["dt"]))
    # The collider the run used, as it recorded it (overrides or the scene's default at this commit).
    recorded = json.loads((out / "params.json").read_text()).get("collider") or {}
    return dict(code="drummix", collider_options=dict(collider_options or {}),
                collider_settings={k: recorded[k] for k in SWEEP_SETTINGS if k in recorded}, threads=threads, particles=s["particles"], steps=steps, dt=s["dt"],
                rotation_seconds=s["wall_time_rotation"], stepping_seconds=s.get("wall_time_stepping"), process_seconds=wall,
                recording_seconds=s.get("wall_time_recording"), collider_runs=s.get("collider_runs"),
                engine_seconds=s.get("engine_seconds"),
                psps=s["particles"] * steps / s["wall_time_rotation"], bed=str(out / "states" / "state_00000.npz"))


def run_liggghts(work: Path, procs: int, duration: float, dt: float, bed: Path, skin: float, factor: int = 1) -> dict:
    d = work / "liggghts"
    deck, n = liggghts_deck(d, mesh_for(factor, work.parent), duration, dt, bed, skin, factor)
    print(f"+ liggghts -in {deck} ({procs} rank{'s' if procs > 1 else ''})", flush=True)
    return liggghts_result(liggghts.run(deck, procs, log=d / "log.lammps"), n, dt, skin)


def liggghts_result(t: liggghts.Timing, particles: int, dt: float, skin: float) -> dict:
    return dict(code="liggghts", threads=t.procs, particles=particles, atoms_at_end=t.atoms, steps=t.steps, dt=dt, skin=skin,
                rotation_seconds=t.loop_seconds, process_seconds=t.wall_seconds, psps=t.particle_steps_per_second,
                sections=dict(t.sections), neighbour_builds=t.neighbour_builds)


def liggghts_deck(d: Path, mesh: Path, duration: float, dt: float, bed: Path, skin: float, factor: int = 1) -> tuple[Path, int]:
    """A fresh folder `d` with the LIGGGHTS input of the benchmark's scene; its deck and atom count."""
    shutil.rmtree(d, ignore_errors=True)
    (d / "dumps").mkdir(parents=True)
    preset = scaled_preset(factor)
    n = liggghts.write_data(d / "bed.data", dict(np.load(bed)), preset, margin=0.05)
    liggghts.write_ascii_stl(mesh, d / "drum.stl")
    deck = liggghts.Deck(duration=duration, dt=dt, skin=skin, record_interval=0.1)
    liggghts.check_same_scene(preset, deck)
    (d / "drum.in").write_text(liggghts.input_deck(preset, deck, d / "bed.data", d / "drum.stl", d / "dumps"))
    return d / "drum.in", n


@dataclass
class Looper:
    """One code's runs in a pair that shares a CPU: `start(k)` launches its k-th run (pinned, in a
    session of its own), `finish(k, process, wall)` reads the row of a run that ended cleanly."""

    name: str
    start: Callable[[int], subprocess.Popen]
    finish: Callable[[int, subprocess.Popen, float], dict]
    done: list[dict] = field(default_factory=list)


def co_run(loopers: list[Looper], poll: float = 0.5) -> list[dict]:
    """Run every looper at once and each again whenever it finishes, until each has finished one
    run; the runs still going then are killed and not counted. So every counted run had the others
    beside it on the CPU from its start to its end: both codes' clocks run at the shared speed, and
    any drift of the machine's speed falls on both (the faster code's runs cover the start of the
    slower one's only: see `coverage`)."""
    running: dict[str, tuple[int, subprocess.Popen, float]] = {}

    def launch(lp: Looper, k: int) -> None:
        running[lp.name] = (k, lp.start(k), time.time())

    try:
        for lp in loopers:
            launch(lp, 0)
        while not all(lp.done for lp in loopers):
            time.sleep(poll)
            for lp in loopers:
                k, proc, t0 = running[lp.name]
                if proc.poll() is None:
                    continue
                if proc.returncode != 0:
                    raise RuntimeError(f"{lp.name}: run {k} failed (exit {proc.returncode})")
                row = lp.finish(k, proc, time.time() - t0)
                lp.done.append(dict(row, started=t0, ended=time.time()))
                if all(x.done for x in loopers):
                    break
                launch(lp, k + 1)
    finally:
        for _, proc, _ in running.values():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    return [row for lp in loopers for row in lp.done]


def coverage(rows: list[dict]) -> float:
    """The share of the slowest counted run's time that the other code's counted runs covered."""
    slow = max(rows, key=lambda r: r["ended"] - r["started"])
    others = [r for r in rows if r["code"] != slow["code"]]
    span = slow["ended"] - slow["started"]
    covered = sum(max(0.0, min(r["ended"], slow["ended"]) - max(r["started"], slow["started"])) for r in others)
    return min(1.0, covered / span) if span > 0 else 1.0


def concurrent_rounds(work: Path, rounds: int, duration: float, skin: float, factor: int, options: dict) -> list[dict]:
    """--concurrent: a short run of ours settles the bed both codes turn, then the rounds, as many
    side by side as there are CPUs (round k on the k-th CPU modulo their count)."""
    settle = run_ours(work / "settle", 1, min(duration, 0.2), options, factor)
    bed = work / "bed.npz"
    shutil.copy(settle["bed"], bed)
    cpus = sorted(os.sched_getaffinity(0))[:2]
    rows: list[dict] = []
    for first in range(0, rounds, len(cpus)):
        batch = range(first, min(rounds, first + len(cpus)))
        with concurrent.futures.ThreadPoolExecutor(len(cpus)) as pool:
            futures = [pool.submit(concurrent_round, work, k, cpus[k % len(cpus)], duration, settle["dt"], bed, skin,
                                   factor, options) for k in batch]
            for f in futures:
                for r in f.result():
                    rows.append(r)
                    print(json.dumps(r), flush=True)
    return rows


def pinned(cpu: int, cmd: list[str]) -> list[str]:
    return ["taskset", "-c", str(cpu), *cmd]


def concurrent_round(work: Path, k: int, cpu: int, duration: float, dt: float, bed: Path, skin: float,
                     factor: int, options: dict) -> list[dict]:
    """Round k: ours and LIGGGHTS at once on one CPU (one thread, one rank), each repeated until
    both have finished a whole run."""
    d = work / f"round-{k}"
    mesh = mesh_for(factor, work.parent)

    def start_ours(j: int) -> subprocess.Popen:
        out = d / f"ours-{j}"
        shutil.rmtree(out, ignore_errors=True)
        out.parent.mkdir(parents=True, exist_ok=True)
        return subprocess.Popen(pinned(cpu, ours_command(out, duration, factor, mesh, options)), env=ours_env(1),
                                stdout=subprocess.DEVNULL, start_new_session=True)

    def finish_ours(j: int, proc: subprocess.Popen, wall: float) -> dict:
        return ours_result(d / f"ours-{j}", 1, duration, options, wall)

    atoms: dict[int, int] = {}

    def start_liggghts(j: int) -> subprocess.Popen:
        deck, atoms[j] = liggghts_deck(d / f"liggghts-{j}", mesh, duration, dt, bed, skin, factor)
        out = open(deck.parent / "stdout.txt", "w")
        try:
            return subprocess.Popen(pinned(cpu, liggghts.command(deck, 1, deck.parent / "log.lammps")), cwd=deck.parent,
                                    env=liggghts.ENV, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        finally:
            out.close()

    def finish_liggghts(j: int, proc: subprocess.Popen, wall: float) -> dict:
        text = (d / f"liggghts-{j}" / "stdout.txt").read_text(errors="replace")
        return liggghts_result(liggghts.timing(text, proc.returncode, wall), atoms[j], dt, skin)

    print(f"+ round {k} on CPU {cpu}: ours and LIGGGHTS at once", flush=True)
    rows = co_run([Looper("drummix", start_ours, finish_ours), Looper("liggghts", start_liggghts, finish_liggghts)])
    share = coverage(rows)
    for r in rows:
        r.update(round=k, cpu=cpu, concurrent=True, coverage=share)
    return rows


def summarise(rows: list[dict], options: dict | None = None) -> dict:
    """Best and median of each code, and ours over LIGGGHTS within each round, for our runs with
    the collider setting `options` (all our rows when None)."""
    mine = per_round([r for r in rows if r["code"] == "drummix" and (options is None or r.get("collider_options", {}) == options)])
    theirs = per_round([r for r in rows if r["code"] == "liggghts"])
    out = {}
    for code, v in (("drummix", list(mine.values())), ("liggghts", list(theirs.values()))):
        out[code] = dict(best=max(v), median=statistics.median(v), rounds=len(v))
    ratios = [mine[k] / theirs[k] for k in sorted(mine)]
    out["ratio"] = dict(median=statistics.median(ratios), best_over_best=out["drummix"]["best"] / out["liggghts"]["best"],
                        per_round=ratios)
    return out


def per_round(rows: list[dict]) -> dict[int, float]:
    """Each round's rate: the mean over the round's runs (one, or several when the faster code ran
    again beside the slower one, --concurrent)."""
    by: dict[int, list[float]] = {}
    for r in rows:
        by.setdefault(r["round"], []).append(r["psps"])
    return {k: statistics.fmean(v) for k, v in sorted(by.items())}


def against_default(rows: list[dict], options: dict) -> dict:
    """Our runs with `options` over our runs with the default collider in the same round."""
    ours = lambda o: {r["round"]: r["psps"] for r in rows if r["code"] == "drummix" and r.get("collider_options", {}) == o}  # noqa: E731
    a, b = ours({}), ours(options)
    per_round = [b[k] / a[k] for k in sorted(a) if k in b]
    return dict(median=statistics.median(per_round), min=min(per_round), max=max(per_round), per_round=per_round)


def options_text(options: dict) -> str:
    return ", ".join(f"{k}={v:g}" for k, v in sorted(options.items())) or "default"


# The collider settings a table row names; rows measured before the benchmark recorded them
# (035cad7) ran the scene's default of their commit: YADE's sweeps up to 917e8b0.
SWEEP_SETTINGS = ("maxSweepFactor", "minSweepDistFactor", "targetInterv", "verletDist", "sortInterval")
UNRECORDED_DEFAULT = "maxSweepFactor=1, targetInterv=100 (scene default then)"


def collider_text(result: dict) -> str:
    """The sweep settings our runs of a result used, as they recorded them, and whether they were
    set (--collider-option) or the scene's default."""
    options = result.get("collider_options", {})
    recorded = [r["collider_settings"] for r in result["rows"] if r["code"] == "drummix" and r.get("collider_options", {}) == options
                and r.get("collider_settings")]
    if not recorded:
        return options_text(options) if options else UNRECORDED_DEFAULT
    return options_text(recorded[0]) + (" (set)" if options else " (scene default)")


def result_name(threads: int, options: dict, factor: int = 1, concurrent: bool = False, duration: float = 10.0) -> str:
    """The JSON of one thread count, collider setting, drum length, method and rotation time (the
    default's keeps its old name; a shorter scaling series never replaces the 10 s result)."""
    return (f"liggghts-{threads}" + (f"-x{factor}" if factor != 1 else "")
            + "".join(f"-{k}{v:g}" for k, v in sorted(options.items())) + ("-concurrent" if concurrent else "")
            + (f"-{duration:g}s" if duration != 10.0 else "") + ".json")


def how_text(result: dict) -> str:
    """How a result's rounds ran: each code in turn, or both at once on one CPU (with the least
    share of the slower run that the faster code's counted runs covered)."""
    if not result.get("concurrent"):
        return "in turn"
    return f"at once on one CPU (covered ≥ {min(r.get('coverage', 1.0) for r in result['rows']):.0%})"


def against_text(a: dict | None) -> str:
    return f"{a['median']:.2f} ({a['min']:.2f}–{a['max']:.2f})" if a else "–"


def render(results: list[dict]) -> str:
    lines = ["| threads / ranks | drummix collider | drummix best (median) [p-steps/s] | LIGGGHTS best (median) | ratio median (best/best) | against the default in the same rounds, median (range) | rounds | how | rotation | commit |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in (r for r in results if r.get("length_factor", 1) == 1):
        s = r["summary"]
        lines.append(f"| {r['threads']} | {collider_text(r)} | {s['drummix']['best']:.3g} ({s['drummix']['median']:.3g}) | "
                     f"{s['liggghts']['best']:.3g} ({s['liggghts']['median']:.3g}) | {s['ratio']['median']:.2f} "
                     f"({s['ratio']['best_over_best']:.2f}) | {against_text(r.get('against_default'))} | {s['drummix']['rounds']} | {how_text(r)} | {r['duration']} s | "
                     f"{r['provenance']['commit'][:7]}{' (dirty)' if r['provenance'].get('dirty') else ''} |")
    commands = sorted({r["provenance"]["command"] for r in results})
    lines += ["", "Command: " + "; ".join(f"`{c}`" for c in commands) + f". Machine: {results[0]['cpu']}. "
              "Particle-steps per second over the rotation by each code's own clock; ratio: drummix over "
              "LIGGGHTS in the same round. Rounds run at once on one CPU give each code about half its speed "
              "alone: their ratio is the figure, not their rates."]
    lines += breakdown_table(results) + scaling_table(results)
    return "\n".join(lines)


def breakdown(rows: list[dict]) -> dict[str, float] | None:
    """Where one code's runs spent the rotation, medians over the runs [s]: ours by engine (its
    --timing) plus the recording between steps, and collider runs; LIGGGHTS by its own sections,
    and its neighbour-list builds. None if a run did not record it (older rows)."""
    parts: list[dict[str, float]] = []
    for r in rows:
        if r["code"] == "drummix":
            if not r.get("engine_seconds") or r.get("recording_seconds") is None or r.get("collider_runs") is None:
                return None
            part: dict[str, float] = {}
            for k, v in r["engine_seconds"].items():  # by class: two engines of one class add up
                part[k.split(" ")[0]] = part.get(k.split(" ")[0], 0.0) + v
            part.update(recording=r["recording_seconds"], runs=float(r["collider_runs"]))
        else:
            if not r.get("sections") or r.get("neighbour_builds") is None:
                return None
            part = dict(r["sections"], runs=float(r["neighbour_builds"]))
        part["total"] = r["rotation_seconds"]
        parts.append(part)
    keys = sorted({k for p in parts for k in p})
    return {k: statistics.median(p.get(k, 0.0) for p in parts) for k in keys} if parts else None


def breakdown_table(results: list[dict]) -> list[str]:
    """One line per code and result that recorded its breakdown (paper drum, default collider)."""
    lines = []
    for r in (r for r in results if r.get("length_factor", 1) == 1 and not r.get("collider_options")):
        for code in ("drummix", "liggghts"):
            b = breakdown([x for x in r["rows"] if x["code"] == code])
            if not b:
                continue
            total, runs = b.pop("total"), b.pop("runs")
            parts = ", ".join(f"{k} {v / total:.0%}" for k, v in sorted(b.items(), key=lambda kv: -kv[1]) if v / total >= 0.005)
            what = "collider runs" if code == "drummix" else "neighbour-list builds"
            lines.append(f"| {r['threads']} | {code} | {total:.0f} s | {runs:.0f} {what} | {parts} | {how_text(r)} | "
                         f"{r['provenance']['commit'][:7]} |")
    if not lines:
        return []
    return ["", "Where a whole run's rotation time goes (medians over the rounds; ours by engine, YADE's "
            "O.timingEnabled, and the recording between steps; LIGGGHTS by its own sections):", "",
            "| threads / ranks | code | rotation | lists | share of the rotation | how | commit |",
            "|---|---|---|---|---|---|---|", *lines]


def scaling_rows(results: list[dict]) -> list[dict]:
    """Per thread count, each drum length's medians and its cost per particle-step relative to the
    paper drum's in the same benchmark (default collider only)."""
    out = []
    series = lambda r: (r["threads"], r.get("duration"), bool(r.get("concurrent")))  # noqa: E731
    runs = [r for r in results if not r.get("collider_options")]
    # Only series (thread count, rotation time, method) that have a longer drum: a paper-drum run on
    # its own is no scaling figure.
    scaled = {series(r) for r in runs if r.get("length_factor", 1) != 1}
    runs = [r for r in runs if series(r) in scaled]
    for r in sorted(runs, key=lambda r: (r["threads"], r.get("length_factor", 1))):
        # the paper drum of the same series (the cost per step depends on the phase and the method)
        base = next((b for b in runs if series(b) == series(r) and b.get("length_factor", 1) == 1), None)
        row = dict(threads=r["threads"], factor=r.get("length_factor", 1), particles=r["rows"][0]["particles"],
                   commit=r["provenance"]["commit"][:7])
        for code in ("drummix", "liggghts"):
            m = r["summary"][code]["median"]
            row[code] = m
            # cost per particle-step is 1 / rate: relative cost = base rate / this rate
            row[code + "_cost"] = base["summary"][code]["median"] / m if base else None
        out.append(row)
    return out


def scaling_table(results: list[dict]) -> list[str]:
    rows = scaling_rows(results)
    if not any(r["factor"] != 1 for r in rows):
        return []
    cost = lambda c: "–" if c is None else f"{c:.2f}"  # noqa: E731
    lines = ["", "Scaling (the drum F times as long, F x 5500 particles; cost per particle-step relative to F = 1, "
             "flat within ±20 % is the goal):", "",
             "| threads / ranks | F | particles | drummix median [p-steps/s] | cost | LIGGGHTS median | cost | commit |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['threads']} | {r['factor']} | {r['particles']} | {r['drummix']:.3g} | {cost(r['drummix_cost'])} | "
                     f"{r['liggghts']:.3g} | {cost(r['liggghts_cost'])} | {r['commit']} |")
    return lines


def positive_list(ap: argparse.ArgumentParser, flag: str, text: str) -> list[int]:
    """A comma-separated list of positive integers, or the parser's error naming the flag."""
    try:
        values = [int(x) for x in text.split(",") if x]
    except ValueError:
        values = []
    if not values or min(values) < 1:
        ap.error(f"{flag} {text!r} (allowed: comma-separated positive integers)")
    return values


def update_markdown(results: list[dict], saved_dir: Path, md: Path) -> None:
    """Rewrite md's table from every result saved in saved_dir (each row names its own commit and
    command), with this run's results in place of saved ones of the same key."""
    key = lambda r: (r["threads"], r.get("length_factor", 1), options_text(r.get("collider_options", {})) != "default",  # noqa: E731
                     options_text(r.get("collider_options", {})), bool(r.get("concurrent")), float(r.get("duration", 10.0)))
    saved = {key(r): r for r in (json.loads(f.read_text()) for f in sorted(saved_dir.glob("liggghts-*.json")))}
    saved.update({key(r): r for r in results})
    text = md.read_text() if md.exists() else ""
    if BEGIN not in text:  # a file without the section gets it at its end
        atomic_write_bytes(md, (text.rstrip() + f"\n\n## Whole runs against LIGGGHTS 3.8\n\n{BEGIN}\n{END}\n").lstrip().encode())
    replace_section(md, SECTION, render([saved[k] for k in sorted(saved)]))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bench_vs_liggghts.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated rotation per run [s] (default 10)")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds per thread count (default 5)")
    ap.add_argument("--threads", default=None, help="comma-separated thread / rank counts (default 1,2; with --concurrent 1)")
    ap.add_argument("--length-factors", default="1",
                    help="comma-separated drum lengths in paper drums (1: 5500 particles; F: F x 5500) (default 1)")
    ap.add_argument("--work", default=str(Path(os.environ.get("DRUMMIX_CACHE", Path.home() / ".cache" / "drummix")) / "bench-liggghts"),
                    help="folder for the runs' files (outside the repository)")
    ap.add_argument("--collider-option", action="append", default=None, metavar="NAME=VALUE",
                    help="passed to our runs (bin/drummix run --collider-option); LIGGGHTS keeps its skin (liggghts.SKIN_DIAMETERS)")
    ap.add_argument("--also-default", action="store_true",
                    help="with --collider-option: every round also runs ours with the default collider, so the setting "
                         "is compared with the default in the same rounds")
    ap.add_argument("--concurrent", action="store_true",
                    help="run each round's two codes at the same time on one CPU (one thread against one rank), the "
                         "faster one again until the slower one has finished, so that both share every drift of the "
                         "machine's speed; rounds run side by side on the CPUs there are, each CPU taking every other round")
    ap.add_argument("--out", default=str(OUT),
                    help="folder for the result JSONs (default results/bench); any other folder leaves "
                         "results/benchmarks.md as it is (a trial run, e.g. a short --duration, then never "
                         "replaces a committed result)")
    ap.add_argument("--no-render", action="store_true", help="do not rewrite results/benchmarks.md")
    ap.add_argument("--render-only", action="store_true",
                    help="run nothing: rewrite results/benchmarks.md's table from the results saved in results/bench")
    a = ap.parse_args(argv)
    out_dir = Path(a.out).resolve()
    if a.render_only:
        if a.no_render:
            ap.error("--render-only and --no-render exclude each other")
        if out_dir != OUT.resolve():
            ap.error(f"--render-only renders results/benchmarks.md from {OUT.relative_to(REPO)} only (got --out {a.out})")
        update_markdown([], OUT, REPO / "results" / "benchmarks.md")
        return 0
    render = not a.no_render and out_dir == OUT.resolve()
    if not (a.duration > 0) or a.duration == float("inf"):
        ap.error(f"--duration {a.duration} (allowed: > 0 s, finite)")
    if a.rounds < 1:
        ap.error(f"--rounds {a.rounds} (allowed: >= 1)")
    a.threads = a.threads or ("1" if a.concurrent else "1,2")
    counts = positive_list(ap, "--threads", a.threads)
    factors = positive_list(ap, "--length-factors", a.length_factors)
    from drummix.scene import collider_options
    try:
        chosen = collider_options(a.collider_option)
    except ValueError as e:
        ap.error(str(e))
    if a.also_default and not chosen:
        ap.error("--also-default needs a --collider-option to compare with the default")
    if a.concurrent and counts != [1]:
        ap.error(f"--concurrent with --threads {a.threads} (allowed: --threads 1: two codes share one CPU)")
    if a.concurrent and a.also_default:
        ap.error("--concurrent and --also-default exclude each other (two codes share a CPU, not three)")
    ensure_liggghts()
    # Taken now: the commit and state of the tree that is measured, not the one at the end.
    prov = dict(provenance([sys.argv[0], *(argv if argv is not None else sys.argv[1:])]), parameters=vars(a))
    work = Path(a.work)
    work.mkdir(parents=True, exist_ok=True)
    skin = liggghts.SKIN_DIAMETERS * paper_preset().particle_diameter
    variants = [{}, chosen] if a.also_default else [chosen]
    results = []
    for n, factor in ((n, f) for n in counts for f in factors):
        rows: list[dict] = []
        bed = None
        if a.concurrent:
            rows = concurrent_rounds(work / f"t1-x{factor}", a.rounds, a.duration, skin, factor, chosen)
        for k in range(0 if not a.concurrent else a.rounds, a.rounds):
            # Alternate the order so that a drift of the VM's speed does not favour one run.
            order = [("ours", v) for v in variants] + [("liggghts", None)]
            if k % 2 == 1:
                order.reverse()
            if bed is None:
                order.sort(key=lambda c: c[0] != "ours")  # the first round's first run settles the bed both codes turn
            for code, options in order:
                if code == "ours":
                    r = run_ours(work / f"t{n}", n, a.duration, options, factor)
                    if bed is None:
                        bed = work / f"bed-t{n}-x{factor}.npz"
                        shutil.copy(r["bed"], bed)
                        dt = r["dt"]
                else:
                    r = run_liggghts(work / f"t{n}", n, a.duration, dt, bed, skin, factor)
                r["round"] = k
                rows.append(r)
                print(json.dumps(r), flush=True)
        for options in variants:
            res = dict(threads=n, duration=a.duration, rows=rows, summary=summarise(rows, options), cpu=cpu_model(),
                       provenance=prov, collider_options=options, length_factor=factor, concurrent=a.concurrent)
            if options and a.also_default:
                res["against_default"] = against_default(rows, options)
            out_dir.mkdir(parents=True, exist_ok=True)
            atomic_write_json(out_dir / result_name(n, options, factor, a.concurrent, a.duration), res)
            results.append(res)
            print(json.dumps(dict(collider=options_text(options), **res["summary"])), flush=True)
    if render:
        update_markdown(results, OUT, REPO / "results" / "benchmarks.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
