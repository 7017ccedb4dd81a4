"""The fast path's counters along a whole run, to see where a run's cost comes from (not a test).

    bin/yade -n -j 1 -x bench/loop_counters.py --every 0.5 --csv OUT.csv [bin/drummix run options]

Builds and settles the scene as `bin/drummix run` does with the same options (paper preset by
default; e.g. `--mesh meshes/periodic/drum_R200_L60_nb4_lb0.500.stl --rolling-model relative`
is the LIGGGHTS benchmark's scene), turns it for --duration seconds and writes one CSV row per
--every seconds of rotation: the wall time of those steps and particle-steps per second, the
collider's runs and the loop's rebuilds in them, and at the interval's end the real and
potential sphere and facet contacts, the contacts fused, the candidates checked and the
interactions visited in full in the last step, the potential pairs left out at the last rebuild
(`skipped_at_rebuild`), and the contacts taken again (begun or ended) during the interval. No recording, no files
besides the CSV and, beside it, OUT.provenance.json (command, commit, CPU, dt), each written to
a temporary file, then renamed.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from yade import O

from drummix import main, scene
from drummix.recorder import CsvSeries, atomic_write_json, cpu_model, provenance

COLUMNS = ["time", "wall", "particle_steps_per_second", "collider_runs", "rebuilds", "real_sphere", "potential_sphere",
           "real_facet", "potential_facet", "fused_last_step", "checked_last_step", "skipped_at_rebuild", "reclassified",
           "visited_last_step"]


def contact_counts(spheres: set[int]) -> dict[str, int]:
    out = dict(real_sphere=0, potential_sphere=0, real_facet=0, potential_facet=0)
    for i in O.interactions.all():
        kind = "sphere" if i.id1 in spheres and i.id2 in spheres else "facet"
        out[("real_" if i.isReal else "potential_") + kind] += 1
    return out


def main_(argv: list[str]) -> int:
    own = argparse.ArgumentParser(prog="loop_counters.py", add_help=False)
    own.add_argument("--every", type=main.finite, default=0.5, help="simulated seconds per row (default 0.5)")
    own.add_argument("--csv", type=Path, required=True, help="output CSV")
    mine, rest = own.parse_known_args(argv)
    prov = provenance(["bench/loop_counters.py", *argv])  # the tree measured, taken before the run
    if not (mine.every > 0):
        own.error(f"--every {mine.every} (allowed: > 0 s)")
    args = main.parser().parse_args(rest)
    try:  # a bad option is named (ParameterError, ValueError), as by bin/drummix run
        preset = main.validated_preset(args)
        colliding = scene.collider_options(args.collider_option)
    except ValueError as exc:
        own.error(str(exc))
    ds = scene.build(preset, mesh_file=args.mesh, mesh_scale=args.mesh_scale, measured_dt_limit=not args.dt_unchecked,
                     collider_options=colliding)
    try:
        loop, collider = scene.engine_named("VerletInteractionLoop"), scene.engine_named("GridCollider")
    except LookupError as exc:
        raise SystemExit(f"loop_counters.py: {exc} (drum scenes use it)")
    spheres = set(ds.particle_ids)
    steps = max(1, int(round(mine.every / ds.dt)))
    rows = []
    for k in range(int(round(args.duration / mine.every))):
        runs0, rebuilds0, reclassified0 = collider.numAction, loop.nRebuilds, loop.nReclassified
        t0 = time.time()
        O.run(steps, True)
        wall = time.time() - t0
        rows.append(dict(time=round(ds.time(), 6), wall=wall, particle_steps_per_second=len(spheres) * steps / wall,
                         collider_runs=collider.numAction - runs0, rebuilds=loop.nRebuilds - rebuilds0,
                         **contact_counts(spheres), fused_last_step=loop.nFused, checked_last_step=loop.nChecked,
                         skipped_at_rebuild=loop.nSkipped, reclassified=loop.nReclassified - reclassified0,
                         visited_last_step=loop.nVisited))
        print(",".join(f"{rows[-1][c]:.4g}" for c in COLUMNS), flush=True)
    mine.csv.parent.mkdir(parents=True, exist_ok=True)
    CsvSeries.rewrite(mine.csv, COLUMNS, rows)
    atomic_write_json(mine.csv.with_suffix(".provenance.json"), dict(prov, cpu=cpu_model(), threads=O.numThreads, dt=ds.dt))
    return 0


if __name__ == "__main__":
    sys.exit(main_(sys.argv[1:]))
