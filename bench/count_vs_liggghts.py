#!/usr/bin/python3
"""Instructions a step, counted by callgrind, of drummix and LIGGGHTS 3.8 taking up the same
instant of the same drum: where each code's work goes. Not a test, and not a speed: counts are
exact and do not drift with the VM (this one has no hardware counters and its speed drifts by up
to 1.8x); what they leave out (cache misses, instructions' cost) the timed benchmarks measure.

    /usr/bin/python3 bench/count_vs_liggghts.py --state STATE.yade [--steps 60] [--warmup 100]
        [--cache-sim] [--time-steps 3000] [--concurrent-seconds 20] [--rounds 3 --cpu 1]
        [--out results/bench/count-vs-liggghts.json]

The saved scene (an `O.save` of a drum run: spheres, facets, our law) is exported
(`bench/export_scene.py`: every sphere's radius, position, velocity and spin, every facet where
it stands at that instant) and read by LIGGGHTS with the same materials, cohesion, rolling model
(`relative` = `cdt`, required), time step and skin (twice our verletDist) as
`bench/bench_vs_liggghts.py`. LIGGGHTS starts with no contact history; both codes take --warmup
steps uncounted, then --steps counted, on one thread / one rank. Ours: `bench/window.py` under
callgrind, collecting inside `Scene::moveToNextTimeStep` once the warm-up is done; LIGGGHTS:
collecting inside its `run` commands, the warm-up run alone subtracted (count_liggghts). Needs valgrind (Debian `valgrind`) and liggghts.
--time-steps N also times both codes natively on that window (N steps after the warm-up, one
after the other on one CPU, alternating; a ratio within each round), to set the counts beside
the speeds; --concurrent-seconds S runs them at the same time on one CPU for S seconds instead
(the method of bench_vs_liggghts.py --concurrent), to show what that method costs each code.
Run it on an idle machine.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))
import numpy as np  # noqa: E402

from drummix import liggghts  # noqa: E402
from drummix.presets import DrumPreset, ParticleMaterial  # noqa: E402
from drummix.recorder import atomic_write_json, cpu_model, provenance  # noqa: E402

_spec = importlib.util.spec_from_file_location("ab_builds", REPO / "bench" / "ab_builds.py")
ab = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ab)

PYTHON = "/usr/bin/python3"  # YADE's interpreter (bin/yade is a script: valgrind runs the interpreter)
TOP = 15


def run_yade(script: str, *args: str) -> None:
    """bench/<script> run by this clone's bin/yade on one thread; RuntimeError with its output's tail if it fails."""
    cmd = [str(REPO / "bin" / "yade"), "-n", "-j", "1", "-x", str(REPO / "bench" / script), *args]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({out.returncode}):\n{(out.stdout + out.stderr)[-2000:]}")


def export(state: Path, work: Path) -> dict:
    run_yade("export_scene.py", str(state), str(work))
    return json.loads((work / "scene.json").read_text())


# With --cache-sim: the L1d valgrind reads from this guest (48 KiB 12-way) and a per-core L2 of
# 1 MiB 16-way as callgrind's last level (what a Zen 5 core of that L1d has; the VM does not
# report it, and its L3 is shared with whatever else runs); callgrind's default last level would
# be the VM's reported 512 MiB.
CACHE_SIM = ["--cache-sim=yes", "--branch-sim=yes", "--D1=49152,12,64", "--LL=1048576,16,64"]
# Summed events: L1 data misses, L2 (simulated last level) data misses, mispredicted branches.
DERIVED = {"D1_misses": ("D1mr", "D1mw"), "L2_misses": ("DLmr", "DLmw"), "mispredicted_branches": ("Bcm", "Bim")}


def annotate(dump: Path) -> tuple[dict[str, int], dict[str, dict[str, int]]]:
    """A callgrind dump's totals by event (Ir, and with --cache-sim the cache and branch events)
    and every function's own (exclusive) counts."""
    out = subprocess.run(["callgrind_annotate", "--inclusive=no", "--threshold=100", "--auto=no", str(dump)],
                         capture_output=True, text=True, check=True).stdout
    shown = re.search(r"^Events shown:\s+(.+)$", out, re.M)
    if shown is None:
        raise RuntimeError(f"callgrind_annotate {dump}: no event list in\n{out[:2000]}")
    events = shown.group(1).split()
    cell = r"\s*(?:([\d,]+)(?:\s+\(\s*[\d.]+%\))?|(\.))"
    line = re.compile(r"^" + cell * len(events) + r"\s+(\S.*?)\s*$", re.M)
    totals: dict[str, int] | None = None
    counts: dict[str, dict[str, int]] = {}
    for m in line.finditer(out):
        values = {e: int((m.group(1 + 2 * k) or "0").replace(",", "")) for k, e in enumerate(events)}
        label = m.group(1 + 2 * len(events))
        if "PROGRAM TOTALS" in label:
            totals = values
            continue
        name = (label.split(":", 1)[1] if ":" in label else label).split(" [")[0]  # drop "file:" and "[object]"
        row = counts.setdefault(name, dict.fromkeys(events, 0))
        for e, v in values.items():
            row[e] += v
    if totals is None:
        raise RuntimeError(f"callgrind_annotate {dump}: no program total in\n{out[:2000]}")
    return totals, counts


def summed(c: dict[str, int]) -> dict[str, int]:
    """Instructions and, where simulated, the summed miss and misprediction counts."""
    out = {"instructions": c["Ir"]}
    out.update({k: sum(c[e] for e in es) for k, es in DERIVED.items() if all(e in c for e in es)})
    return out


def top(total: dict[str, int], counts: dict[str, dict[str, int]]) -> list[dict]:
    """The TOP functions by their own instruction count, with their share of the total."""
    rows = sorted(counts.items(), key=lambda kv: -kv[1]["Ir"])[:TOP]
    return [dict(function=f, share=c["Ir"] / total["Ir"], **summed(c)) for f, c in rows]


def yade_under_valgrind() -> tuple[str, dict]:
    """YADE's own launcher (a Python script) and the environment bin/yade gives it: bin/yade is a
    shell wrapper, which valgrind would trace instead of YADE."""
    env_file = REPO / "build" / "yade.env"
    values = dict(ln.split("=", 1) for ln in env_file.read_text().splitlines() if "=" in ln)
    overlay = values["DRUMMIX_OVERLAY"]
    path = os.environ.get("PYTHONPATH")
    env = dict(os.environ, YADE_PREFIX=overlay, PYTHONPATH=str(REPO / "scripts") + (":" + path if path else ""))
    return str(Path(overlay) / "bin" / "yade"), env


def difference(a: tuple[dict, dict], b: tuple[dict, dict]) -> tuple[dict[str, int], dict[str, dict[str, int]]]:
    """Counts of b minus counts of a (totals and each function's), for two runs alike up to a's end."""
    (ta, ca), (tb, cb) = a, b
    return ({e: n - ta[e] for e, n in tb.items()},
            {f: {e: n - ca.get(f, {}).get(e, 0) for e, n in c.items()} for f, c in cb.items()})


def callgrind_window(state: Path, steps: int, warmup: int, work: Path, sim: list[str]) -> tuple[tuple[dict, dict], dict]:
    """window.py under callgrind, collecting inside the steps after its warm-up: the counts and
    the window's JSON line."""
    out_file, barrier, err = work / f"ours-{steps}.callgrind", work / "ours.go", work / "ours.err"
    barrier.unlink(missing_ok=True)  # left by an earlier count in the same folder
    exe, env = yade_under_valgrind()
    cmd = ["valgrind", "--tool=callgrind", *sim, "--instr-atstart=no", f"--callgrind-out-file={out_file}",
           "--toggle-collect=yade::Scene::moveToNextTimeStep*", PYTHON, exe, "-n", "-j", "1", "-x",
           str(REPO / "bench" / "window.py"), str(state), str(steps), str(warmup), f"--barrier={barrier}"]
    print("+", " ".join(cmd), flush=True)
    with err.open("w") as stderr:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=stderr, text=True, env=env)
        try:
            lines = []
            for line in proc.stdout:  # the warm-up runs uninstrumented; counting starts at "ready"
                lines.append(line)
                if line.strip() == "ready":
                    subprocess.run(["callgrind_control", "-i", "on", str(proc.pid)], check=True, capture_output=True)
                    barrier.touch()
                    break
            lines += proc.stdout.readlines()
            proc.wait()
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    found = [ln for ln in lines if ln.startswith("{")]
    if proc.returncode != 0 or not found:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{err.read_text()[-2000:]}")
    return annotate(out_file), json.loads(found[-1])


def count_ours(state: Path, steps: int, warmup: int, work: Path, sim: list[str]) -> dict:
    """Our steps counted: windows of `steps` and of twice as many after the same warm-up; their
    difference is `steps` steps of one run, without its first step (which is not quiet: each
    O.run starts a new simulation thread)."""
    short, w1 = callgrind_window(state, steps, warmup, work, sim)
    long, w2 = callgrind_window(state, 2 * steps, warmup, work, sim)
    total, counts = difference(short, long)
    return dict(code="drummix", steps=steps, warmup=warmup, **summed(total), top=top(total, counts),
                collider_runs=w2["collider_runs"] - w1["collider_runs"])


def with_runs(deck: Path, name: str, runs: str) -> Path:
    """The deck's set-up (base.in, written by liggghts_deck) followed by `runs`, as a deck `name`."""
    out = deck.parent / name
    out.write_text((deck.parent / "base.in").read_text() + runs)
    return out


def liggghts_deck(scene: dict, work: Path, steps: int, warmup: int) -> tuple[Path, dict]:
    if scene["rolling_model"] != "relative":
        raise SystemExit(f"count_vs_liggghts: the saved scene's rollingModel is {scene['rolling_model']!r}; "
                         "LIGGGHTS' cdt is our 'relative' (needed)")
    preset = DrumPreset(drum_radius=scene["drum_radius"], drum_length=scene["drum_length"], n_particles=scene["spheres"],
                        rpm=scene["rpm"], particle=ParticleMaterial(**scene["particle"]), wall=ParticleMaterial(**scene["wall"]),
                        rolling_model="relative")
    d = work / "liggghts"
    d.mkdir()
    bed = dict(np.load(work / "scene.npz"))
    liggghts.write_data(d / "bed.data", bed, preset, margin=0.05, motion=True)
    shutil.copy(work / "drum.stl", d / "drum.stl")
    # LIGGGHTS' skin is a gap between two spheres, our verletDist enlarges each one's bounds: twice it.
    deck = liggghts.Deck(duration=(warmup + steps) * scene["dt"], dt=scene["dt"], skin=2 * scene["verlet_dist"], record_interval=0)
    liggghts.check_same_scene(preset, deck)
    text = liggghts.input_deck(preset, deck, d / "bed.data", d / "drum.stl", None)
    last = f"run {warmup + steps}\n"
    assert text.endswith(last), text[-200:]
    # Contacts (contact/atom counts each pair at both atoms) printed at the end of each run.
    text = text[: -len(last)].replace("thermo_style custom step atoms ke",
                                      "compute cn all contact/atom\ncompute nc all reduce sum c_cn\n"
                                      "thermo_style custom step atoms ke c_nc")
    (d / "base.in").write_text(text)
    return with_runs(d / "base.in", "drum.in", f"run {warmup}\nrun {steps}\n"), \
        dict(skin=deck.skin, cohesion=preset.particle.cohesion, rpm=preset.rpm)


def count_liggghts(deck: Path, steps: int, warmup: int, work: Path, sim: list[str]) -> dict:
    """LIGGGHTS' steps counted, collecting inside its run commands: the warm-up and `steps` steps,
    then the same and `steps` more; the difference is the last run (which, as every run command,
    starts on neighbour lists its set-up rebuilt: `neighbour_builds` says how many it made)."""
    results = []
    for name, runs in (("count-a.in", f"run {warmup}\nrun {steps}\n"), ("count-b.in", f"run {warmup}\nrun {steps}\nrun {steps}\n")):
        out_file = work / f"liggghts-{name}.callgrind"
        cmd = ["valgrind", "--tool=callgrind", *sim, f"--callgrind-out-file={out_file}", "--collect-atstart=no",
               "--toggle-collect=LAMMPS_NS::Verlet::run*", *liggghts.command(with_runs(deck, name, runs), 1, deck.parent / "log.lammps")]
        print("+", " ".join(cmd), flush=True)
        out = subprocess.run(cmd, capture_output=True, text=True, errors="replace", cwd=deck.parent, env=liggghts.ENV)
        if out.returncode != 0 or "ERROR" in out.stdout:
            raise RuntimeError(f"liggghts under callgrind failed ({out.returncode}):\n{(out.stdout + out.stderr)[-3000:]}")
        results.append((annotate(out_file), out.stdout))
    total, counts = difference(results[0][0], results[1][0])
    stdout = results[1][1]
    # Pairs in contact (contact/atom counts each at both atoms), printed at each run's start and end.
    contacts = [float(m.group(1)) / 2 for m in re.finditer(r"^\s*\d+\s+\d+\s+\S+\s+(\S+)\s*$", stdout, re.M)]
    builds = [int(m.group(1)) for m in liggghts.NEIGHBOUR_BUILDS.finditer(stdout)]
    return dict(code="liggghts", steps=steps, warmup=warmup, **summed(total), top=top(total, counts),
                contacts_at_run_starts_and_ends=contacts, neighbour_builds=builds[-1] if builds else None)


def time_both(state: Path, deck: Path, steps: int, warmup: int, rounds: int, cpu: int) -> list[dict]:
    """Both codes timed natively on the same window (--warmup steps, then `steps` timed), one after
    the other on one CPU, alternating which goes first: the rates and the ratio within each round
    (this VM's speed drifts over minutes; back-to-back windows of seconds see nearly the same)."""
    timed = with_runs(deck, "timed.in", f"run {warmup}\nrun {steps}\n")  # `steps` are --time-steps, not the counted ones
    rows = []
    for k in range(rounds):
        rates = {}
        for code in (("drummix", "liggghts") if k % 2 == 0 else ("liggghts", "drummix")):
            if code == "drummix":
                rates[code] = ab.window(REPO, state, steps, warmup, cpu=cpu)["particle_steps_per_second"]
            else:
                out = subprocess.run(["taskset", "-c", str(cpu), *liggghts.command(timed, 1, None)], capture_output=True, text=True,
                                     errors="replace", cwd=deck.parent, env=liggghts.ENV)
                runs = list(liggghts.LOOP_TIME.finditer(out.stdout))
                if out.returncode != 0 or len(runs) != 2 or int(runs[1].group(3)) != steps:
                    raise RuntimeError(f"liggghts failed ({out.returncode}):\n{(out.stdout + out.stderr)[-2000:]}")
                rates[code] = int(runs[1].group(4)) * steps / float(runs[1].group(1))
        rows.append(dict(round=k, **{f"{c}_particle_steps_per_second": v for c, v in rates.items()},
                         ratio_ours_per_liggghts=rates["drummix"] / rates["liggghts"]))
        print(f"round {k}: drummix {rates['drummix']:.3g}, LIGGGHTS {rates['liggghts']:.3g} particle-steps/s: "
              f"{rows[-1]['ratio_ours_per_liggghts']:.2f}x", flush=True)
    return rows


def concurrent_both(state: Path, deck: Path, seconds: float, warmup: int, rounds: int, cpu: int, atoms: int) -> list[dict]:
    """Both codes on the same window at the same time on one CPU, as bench_vs_liggghts.py
    --concurrent and ab_builds.py --concurrent measure (the kernel interleaves them in slices of
    milliseconds): after --warmup steps each waits at a barrier, then runs for `seconds` of wall
    time (ours: window.py in one O.run, paused at the end; LIGGGHTS: one long run, its progress read from
    thermo lines every 250 steps up to our end). Set beside time_both, it shows what sharing a
    CPU costs each code."""
    wait, ready, go = deck.parent / "wait.sh", deck.parent / "liggghts.ready", deck.parent / "go"
    wait.write_text(f"touch {ready}\nwhile [ ! -f {go} ]; do sleep 0.005; done\n")
    shared = with_runs(deck, "shared.in", f"run {warmup}\nshell sh {wait}\nthermo 250\nthermo_style custom step cpu\n"
                       "thermo_modify flush yes\nrun 100000000\n")
    window = [str(REPO / "bin" / "yade"), "-n", "-j", "1", "-x", str(REPO / "bench" / "window.py"), str(state), "50", str(warmup),
              f"--barrier={go}", f"--seconds={seconds}"]
    rows = []
    for k in range(rounds):
        for f in (ready, go):
            f.unlink(missing_ok=True)
        # Progress from the log file, which thermo_modify flush writes through (the screen output
        # is buffered and lost when the run is killed).
        log = deck.parent / "shared.log"
        log.unlink(missing_ok=True)
        start_liggghts = lambda: subprocess.Popen(["taskset", "-c", str(cpu), *liggghts.command(shared, 1, log)],  # noqa: E731
                                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=deck.parent,
                                                  env=liggghts.ENV, start_new_session=True)
        start_ours = lambda: subprocess.Popen(["taskset", "-c", str(cpu), *window], stdout=subprocess.PIPE,  # noqa: E731
                                              stderr=subprocess.DEVNULL, text=True)
        lig, ours = (start_liggghts(), start_ours()) if k % 2 == 0 else (None, start_ours())
        if lig is None:
            lig = start_liggghts()
        try:
            for line in ours.stdout:  # YADE's banner first
                if line.strip() == "ready":
                    break
            else:
                raise RuntimeError(f"window.py ended before its barrier ({ours.wait()})")
            while not ready.exists():
                if lig.poll() is not None:
                    raise RuntimeError("liggghts ended before its barrier:\n" + (log.read_text()[-2000:] if log.exists() else ""))
                time.sleep(0.005)
            go.touch()
            lines = [ln for ln in ours.stdout.read().splitlines() if ln.startswith("{")]
            if ours.wait() != 0 or not lines:
                raise RuntimeError(f"window.py failed ({ours.returncode})")
            mine = json.loads(lines[-1])
        finally:  # neither left running, whatever failed
            if ours.poll() is None:
                ours.kill()
                ours.wait()
            if lig.poll() is None:
                try:
                    os.killpg(lig.pid, 9)
                except ProcessLookupError:
                    pass
                lig.wait()
        marks = [(int(m.group(1)), float(m.group(2))) for m in re.finditer(r"^\s*(\d+)\s+([\d.eE+-]+)\s*$", log.read_text(), re.M)]
        inside = [m for m in marks if m[1] <= mine["wall"]]
        if len(inside) < 2:
            raise RuntimeError(f"liggghts printed {len(inside)} progress lines within our {mine['wall']:.1f} s:\n"
                               f"{log.read_text()[-1500:]}")
        theirs = atoms * (inside[-1][0] - inside[0][0]) / (inside[-1][1] - inside[0][1])
        rows.append(dict(round=k, seconds=mine["wall"], drummix_particle_steps_per_second=mine["particle_steps_per_second"],
                         liggghts_particle_steps_per_second=theirs,
                         ratio_ours_per_liggghts=mine["particle_steps_per_second"] / theirs))
        print(f"round {k} (one CPU at once): drummix {mine['particle_steps_per_second']:.3g}, LIGGGHTS {theirs:.3g} "
              f"particle-steps/s: {rows[-1]['ratio_ours_per_liggghts']:.2f}x", flush=True)
    return rows


def window_arguments(ap: argparse.ArgumentParser, state: str, steps: int, steps_help: str, rounds: int, rounds_help: str) -> None:
    """The options this script and order_cost.py share (a saved scene, its window, the rounds)."""
    ap.add_argument("--state", type=Path, required=True, help=state)
    ap.add_argument("--steps", type=int, default=steps, help=steps_help + " (>= 10)")
    ap.add_argument("--warmup", type=int, default=100, help="steps before timing or counting (>= 1)")
    ap.add_argument("--rounds", type=int, default=rounds, help=rounds_help + " (>= 1)")
    ap.add_argument("--cache-sim", action="store_true",
                    help="also simulate the caches and branch predictor (callgrind; ~2x slower): misses a step")
    ap.add_argument("--cpu", type=int, default=1, help="the CPU timed windows are pinned to")
    ap.add_argument("--out", type=Path, help="JSON to write (default: print only)")


def check_window_arguments(ap: argparse.ArgumentParser, a: argparse.Namespace) -> None:
    for flag, value, least in (("--steps", a.steps, 10), ("--warmup", a.warmup, 1), ("--rounds", a.rounds, 1)):
        if value < least:
            ap.error(f"{flag} {value}: at least {least}")
    if not a.state.is_file():
        ap.error(f"--state {a.state}: no such file")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    window_arguments(ap, "a saved drum scene (O.save), rolling model 'relative'", 60, "steps counted", 3,
                     "timing rounds, alternating which code goes first")
    ap.add_argument("--time-steps", type=int, default=0,
                    help="also time both codes natively over this many steps of the same window (0: no timing)")
    ap.add_argument("--concurrent-seconds", type=float, default=0.0,
                    help="also run both codes on the same window at the same time on one CPU for this many seconds "
                         "(the concurrent benchmarks' method; 0: not)")
    a = ap.parse_args(argv)
    if a.time_steps < 0 or 0 < a.time_steps < 100:
        ap.error(f"--time-steps {a.time_steps}: 0 (no timing) or at least 100")
    if not (a.concurrent_seconds == 0 or 1 <= a.concurrent_seconds < 3600):
        ap.error(f"--concurrent-seconds {a.concurrent_seconds}: 0 (not) or 1 to 3600 s")
    check_window_arguments(ap, a)
    for tool in ("valgrind", "callgrind_annotate", "callgrind_control"):
        if shutil.which(tool) is None:
            sys.exit(f"count_vs_liggghts: {tool} not found (Debian: apt-get install valgrind)")
    if liggghts.available() is None:
        sys.exit("count_vs_liggghts: liggghts not found (Debian: apt-get install --no-install-recommends liggghts)")
    t0 = time.time()
    with tempfile.TemporaryDirectory(prefix="count-vs-liggghts-") as tmp:
        work = Path(tmp)
        scene = export(a.state.resolve(), work)
        deck, settings = liggghts_deck(scene, work, a.steps, a.warmup)
        sim = CACHE_SIM if a.cache_sim else []
        ours = count_ours(a.state.resolve(), a.steps, a.warmup, work, sim)
        theirs = count_liggghts(deck, a.steps, a.warmup, work, sim)
        timing = time_both(a.state.resolve(), deck, a.time_steps, a.warmup, a.rounds, a.cpu) if a.time_steps else []
        shared = (concurrent_both(a.state.resolve(), deck, a.concurrent_seconds, a.warmup, a.rounds, a.cpu, scene["spheres"])
                  if a.concurrent_seconds else [])
    n = scene["spheres"]
    for r in (ours, theirs):
        r["per_step"] = r["instructions"] / r["steps"]
        r["per_particle_step"] = r["per_step"] / n
        r["per_step_events"] = {k: r[k] / r["steps"] for k in ("instructions", *DERIVED) if k in r}
    result = dict(provenance=provenance(sys.argv if argv is None else ["bench/count_vs_liggghts.py", *argv]),
                  cpu=cpu_model(), scene={k: v for k, v in scene.items() if k != "state"} | dict(state=str(a.state)),
                  liggghts_settings=settings, ours=ours, liggghts=theirs,
                  ratio_instructions_ours_per_liggghts=ours["per_step"] / theirs["per_step"], timing=timing, one_cpu_at_once=shared,
                  wall_seconds=time.time() - t0)
    for r in (ours, theirs):
        print(f"{r['code']:9s} {r['per_step'] / 1e6:6.2f} M instructions a step, {r['per_particle_step']:6.0f} a particle-step"
              + "".join(f", {v / 1e3:.1f} k {k.replace('_', ' ')}" for k, v in r["per_step_events"].items() if k != "instructions"))
        for t in r["top"][:8]:
            print(f"    {t['share'] * 100:5.1f} %  {t['function'][:110]}")
    print(f"ours / LIGGGHTS: {result['ratio_instructions_ours_per_liggghts']:.2f}x the instructions a step; over the counted "
          f"steps {ours['collider_runs']} collider runs, {theirs['neighbour_builds']} neighbour-list builds")
    if a.out:
        atomic_write_json(a.out, result)
        print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
