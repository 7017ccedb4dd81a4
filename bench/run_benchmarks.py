#!/usr/bin/python3
"""Run the drum benchmark for 1 and 2 threads and a scaling series, then write
results/benchmarks.md from the JSON files (results/bench/). Not a test; takes ~30 min here.

    /usr/bin/python3 bench/run_benchmarks.py [--threads 1,2] [--factors 1,4] [--render-only]

The 1x drum runs every variant over --repeats interleaved rounds with a trajectory check; the
longer drums of the scaling series run YADE's law and the optimised path once each.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "results" / "bench"
sys.path.insert(0, str(REPO / "scripts"))
from drummix.recorder import atomic_write_bytes, cpu_model, provenance  # noqa: E402


def run(threads: int, factor: int, repeats: int, steps: int) -> Path:
    out = OUT / f"drum-x{factor}-{threads}threads.json"
    cmd = [str(REPO / "bin" / "yade"), "-n", "-j", str(threads), "-x", str(REPO / "bench" / "bench_drum.py"),
           "--length-factor", str(factor), "--out", str(out)]
    if factor == 1:
        cmd += ["--repeats", str(repeats), "--steps", str(steps), "--check", "200" if threads == 1 else "0"]
    else:
        cmd += ["--repeats", "1", "--steps", str(max(100, steps // factor)), "--warmup", "100", "--variants", "yade,ours-verlet"]
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, env=dict(os.environ, OMP_NUM_THREADS=str(threads)))
    return out


def render() -> str:
    rows = []
    for f in sorted(OUT.glob("drum-x*-*threads.json")):
        d = json.loads(f.read_text())
        rows.append(d)
    rows.sort(key=lambda d: (d["length_factor"], d["threads"]))
    lines = ["# Drum benchmarks", "",
             f"Machine: {cpu_model()}, {os.cpu_count()} cores (a VM: expect +-20 % between runs; each figure is the best "
             "of interleaved rounds; the last ratio is the median over rounds of the variant against YADE's law in the "
             "same round, steadier when the VM's speed drifts). Regenerate with `/usr/bin/python3 bench/run_benchmarks.py`.", "",
             "Scene: paper preset (Table 1), cohesion 4500 J/m^3, 4 baffles of L_b/R = 0.5, dt = 0.2 T_R, 10 rpm, "
             "settled and turned 1 s; every variant starts from that state with its interactions cleared. "
             "`yade` = InsertionSortCollider + InteractionLoop + Law2_ScGeom_MindlinPhys_Mindlin (no cohesion) + "
             "NewtonIntegrator; `ours` = InsertionSortCollider + InteractionLoop + our law + NewtonIntegrator; "
             "`ours-verlet` = GridCollider + VerletInteractionLoop + our law + LeanNewtonIntegrator (what drum scenes "
             "use); `yade-verlet` = InsertionSortCollider + VerletInteractionLoop + YADE's law + NewtonIntegrator. "
             "Rows are kept per file: each names the commit that produced it.", "",
             "| drum | particles | threads | variant | particle-steps/s | median | us per contact-step | contacts | / yade | / yade, same round (median) | commit | command |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    checks = []
    for d in rows:
        for v, b in d["best"].items():
            ratio = d["ratios"].get(v)
            paired = d.get("paired_ratios", {}).get(v)
            lines.append(f"| {d['length_factor']}x | {b['particles']} | {d['threads']} | {v} | {b['particle_steps_per_second']:.3g} | "
                         f"{d['median'][v]:.3g} | {b['us_per_contact_step']:.3f} | {b['contacts']} | "
                         f"{'' if ratio is None else f'{ratio:.2f}'} | {'' if paired is None else f'{paired:.2f}'} | {d['commit'][:10]}{' (dirty)' if d['dirty'] else ''} | "
                         f"`{d['command']}` |")
        if d.get("trajectory_check_steps"):
            checks.append(f"- {d['length_factor']}x drum, {d['threads']} thread: ours vs ours-verlet after "
                          f"{d['trajectory_check_steps']} steps, max |difference| of positions and angular velocities "
                          f"= {d['trajectory_max_difference']:.3g} (both with InsertionSortCollider)"
                          + ("" if d.get("grid_collider_position_difference") is None else
                             f"; ours-verlet with GridCollider against it: positions {d['grid_collider_position_difference']:.3g} m, "
                             f"angular velocities {d['grid_collider_spin_difference']:.3g} rad/s (the same pairs created in "
                             "another order: forces summed in another order, the rounding amplified over the steps)"))
    lines += ["", "Trajectory checks (identical physics of the optimised path; 0 expected on one thread with the same "
              "collider, rounding-level with GridCollider):", *checks, ""]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(prog="run_benchmarks.py", description=__doc__.splitlines()[0])
    ap.add_argument("--threads", default="1,2", help="comma-separated thread counts")
    ap.add_argument("--factors", default="1,4", help="comma-separated drum length factors (1 = paper drum)")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved rounds on the 1x drum")
    ap.add_argument("--steps", type=int, default=1000, help="timed steps on the 1x drum (divided by the factor for longer drums)")
    ap.add_argument("--render-only", action="store_true", help="only rewrite results/benchmarks.md from results/bench/*.json")
    a = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    if not a.render_only:
        for factor in (int(x) for x in a.factors.split(",")):
            for threads in (int(x) for x in a.threads.split(",")):
                run(threads, factor, a.repeats, a.steps)
    text = render() + f"\nWritten by `{provenance(sys.argv)['command']}`.\n"
    atomic_write_bytes(REPO / "results" / "benchmarks.md", text.encode())
    print(text)


if __name__ == "__main__":
    main()
