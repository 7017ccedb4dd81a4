"""Drum benchmark (not a test). The paper-preset drum (cohesion 4500 J/m^3, 4 baffles of
L_b/R = 0.5), settled and turned for --spin-up seconds once, then the same saved state timed
for a fixed number of rotation steps with

  yade          InsertionSortCollider, InteractionLoop + YADE's Law2_ScGeom_MindlinPhys_Mindlin (EDEM damping, no cohesion), NewtonIntegrator
  ours          InsertionSortCollider, InteractionLoop + our Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin (YADE's functor path) + BoundedRollingFriction, NewtonIntegrator
  ours-verlet   GridCollider, VerletInteractionLoop + our law, LeanNewtonIntegrator (the optimised path; what drum scenes use)
  yade-verlet   InsertionSortCollider, VerletInteractionLoop + YADE's law, NewtonIntegrator (how much of the gain is the loop's)

Every variant starts from the loaded state with its interactions cleared, so all rebuild their
contact network alike in the warm-up. Variants are interleaved over --repeats rounds (this
machine is a VM with noisy neighbours); the best round is the figure, the median is printed too,
and so is the median over rounds of each variant's throughput over YADE's in the same round.
With --check, ours and ours-verlet (with InsertionSortCollider) are also run side by side from one
state and the largest difference of positions and angular velocities after --check steps is
reported (0 expected: both visit the real contacts in the same order with the same functors), and
so are ours-verlet's positions and angular velocities with GridCollider against it (the same
pairs, created in another order, so forces summed in another order: rounding differences, which
the contacts amplify step by step: from 1e-13 after 5 steps to 1e-8 m in positions after 200, and
faster in the spins of a few loose particles).

--length-factor m builds a drum m times longer with m times the particles, placed by tiling the
settled 1x bed along the (periodic) axis, for the scaling series.

    bin/yade -n -j THREADS -x bench/bench_drum.py [--steps 1000] [--repeats 3] [--length-factor 1] [--out FILE]
"""
import argparse
import hashlib
import math
import os
import statistics
import sys
import time
from pathlib import Path

from yade import O, Vector3
from yade.wrapper import BoundedRollingFriction, InteractionLoop, LeanNewtonIntegrator, NewtonIntegrator, VerletInteractionLoop

from drummix import materials, scene
from drummix.presets import paper_preset
from drummix.recorder import atomic_write_json, provenance

VARIANTS = ("yade", "ours", "ours-verlet", "yade-verlet")

ap = argparse.ArgumentParser(prog="bench_drum.py")
ap.add_argument("--steps", type=int, default=1000, help="timed rotation steps per variant and round")
ap.add_argument("--warmup", type=int, default=200, help="untimed steps after loading, per variant and round")
ap.add_argument("--repeats", type=int, default=3, help="interleaved rounds over the variants")
ap.add_argument("--variants", default=",".join(VARIANTS), help=f"comma-separated subset of {','.join(VARIANTS)}")
ap.add_argument("--spin-up", type=float, default=1.0, help="rotation of the 1x drum before the state is saved [s]")
ap.add_argument("--length-factor", type=int, default=1, help="drum length and particle count times this (scaling series)")
ap.add_argument("--check", type=int, default=0, help="also compare ours and ours-verlet trajectories over this many steps")
ap.add_argument("--cache", default=os.path.join(os.environ.get("DRUMMIX_CACHE", os.path.expanduser("~/.cache/drummix")), "bench"),
                help="folder for the settled states (keyed by plugin, scripts and parameters)")
ap.add_argument("--out", default=None, help="also write the figures as JSON here")
args = ap.parse_args(sys.argv[1:])
variants = [v for v in args.variants.split(",") if v]
for v in variants:
    if v not in VARIANTS:
        sys.exit(f"bench_drum.py: --variants: unknown variant '{v}' (allowed: {', '.join(VARIANTS)})")
if args.length_factor < 1 or args.steps < 1 or args.repeats < 1:
    sys.exit("bench_drum.py: --length-factor, --steps and --repeats must be >= 1")

REPO = Path(__file__).resolve().parents[1]
PRESET = paper_preset(4500.0)


def state_key(*parts) -> str:
    """Settled states depend on the plugin binary, the scene code, this script (the tiling) and the parameters."""
    h = hashlib.sha256()
    plugin = Path(os.environ.get("YADE_PREFIX", "")).rglob("libdrummix.so")
    for f in [*plugin, Path(__file__).resolve(), *sorted((REPO / "scripts" / "drummix").glob("*.py"))]:
        h.update(f.read_bytes())
    h.update(repr((PRESET, *parts)).encode())
    return h.hexdigest()[:16]


def settled_state(factor: int) -> str:
    os.makedirs(args.cache, exist_ok=True)
    path = os.path.join(args.cache, f"drum-x{factor}-{state_key(factor, args.spin_up)}.yade.bz2")
    if os.path.exists(path):
        return path
    t0 = time.time()
    if factor == 1:
        scene.build(PRESET, progress=lambda s: None)
        O.run(max(1, int(args.spin_up / O.dt)), True)
    else:
        O.load(settled_state(1))
        L = PRESET.drum_length
        # A periodic cell keeps unwrapped positions: a particle that crossed the period sits
        # outside [0, L) and, tiled as it is, would overlap a neighbouring tile's particles.
        spheres = [(Vector3(b.state.pos[0], b.state.pos[1] - math.floor(b.state.pos[1] / L) * L, b.state.pos[2]), b.state.vel, b.state.angVel)
                   for b in O.bodies if b.shape.__class__.__name__ == "Sphere"]
        long = PRESET.with_overrides(drum_length=L * factor, n_particles=len(spheres) * factor)
        ds = scene.build(long, settle=False, axial_segments=scene.PERIODIC_AXIAL_SEGMENTS * factor)
        if len(ds.particle_ids) != len(spheres) * factor:
            sys.exit(f"bench_drum.py: the {factor}x drum got {len(ds.particle_ids)} particles, not {len(spheres) * factor}")
        for k in range(factor):
            for j, (p, v, w) in enumerate(spheres):
                s = O.bodies[ds.particle_ids[k * len(spheres) + j]].state
                s.pos, s.vel, s.angVel = (p[0], p[1] + k * L, p[2]), v, w
        scene.start_rotation(ds)
        O.run(max(1, int(0.05 / O.dt)), True)  # let the tiles' seams relax
    tmp = path + ".tmp.yade.bz2"
    O.save(tmp)
    os.replace(tmp, path)
    print(f"prepared the {factor}x state in {time.time() - t0:.0f} s: {path}", flush=True)
    return path


def configure(state: str, variant: str, collider: str | None = None) -> None:
    O.load(state)
    col = scene.swap_collider(collider or ("grid" if variant == "ours-verlet" else "insertion"))
    engines = O.engines
    i = next(k for k, e in enumerate(engines) if isinstance(e, InteractionLoop))
    old = engines[i]
    phys, law = old.physDispatcher.functors, old.lawDispatcher.functors
    if variant.startswith("yade"):
        phys, law = materials.yade_mindlin_functors(PRESET.particle.restitution)
    cls = VerletInteractionLoop if variant.endswith("verlet") else InteractionLoop
    engines[i] = cls(old.geomDispatcher.functors, phys, law)
    engines = [e for e in engines if not isinstance(e, BoundedRollingFriction)]
    if variant == "ours":  # YADE's loop leaves our law's per-body rolling friction to this engine
        engines.insert(i + 1, BoundedRollingFriction())
    O.engines = engines
    scene.swap_integrator(LeanNewtonIntegrator if variant == "ours-verlet" else NewtonIntegrator)
    # Contacts cache their functors: drop them (for every variant alike) and let a full re-sort
    # find them again; the warm-up rebuilds the contact network.
    O.interactions.clear()
    col.doSort = True


def timed(state: str, variant: str) -> dict:
    configure(state, variant)
    O.run(args.warmup, True)
    start = time.time()
    O.run(args.steps, True)
    wall = time.time() - start
    contacts = O.interactions.countReal()
    n = sum(1 for b in O.bodies if b.shape.__class__.__name__ == "Sphere")
    return dict(seconds=wall, particles=n, particle_steps_per_second=n * args.steps / wall, contacts=contacts,
                interactions=len(O.interactions), us_per_contact_step=wall / args.steps / max(contacts, 1) * 1e6)


def trajectory_difference(state: str, steps: int) -> tuple[float, float, float]:
    """(ours-verlet against ours, both with InsertionSortCollider; ours-verlet with GridCollider
    against that: positions, angular velocities)."""
    def run(variant, collider):
        configure(state, variant, collider)
        O.run(steps, True)
        return [(tuple(b.state.pos), tuple(b.state.angVel)) for b in O.bodies]
    def diff(a, b, k=None):
        return max(abs(x - y) for p, q in zip(a, b) for j in ((0, 1) if k is None else (k,)) for x, y in zip(p[j], q[j]))
    ref, verlet = run("ours", "insertion"), run("ours-verlet", "insertion")
    grid = run("ours-verlet", "grid")
    return diff(ref, verlet), diff(verlet, grid, 0), diff(verlet, grid, 1)


state = settled_state(args.length_factor)
rounds = {v: [] for v in variants}
for r in range(args.repeats):
    for v in variants:
        res = timed(state, v)
        rounds[v].append(res)
        print(f"round {r + 1}/{args.repeats} {v:12s} {res['particle_steps_per_second']:10.4g} particle-steps/s", flush=True)

best = {v: max(rs, key=lambda x: x["particle_steps_per_second"]) for v, rs in rounds.items()}
median = {v: statistics.median(x["particle_steps_per_second"] for x in rs) for v, rs in rounds.items()}
print(f"threads {O.numThreads}, {best[variants[0]]['particles']} particles, {args.steps} steps, best of {args.repeats}:")
for v in variants:
    b = best[v]
    print(f"  {v:12s} {b['particle_steps_per_second']:10.4g} particle-steps/s (median {median[v]:.4g}), "
          f"{b['us_per_contact_step']:.3f} us per contact-step, {b['contacts']} contacts of {b['interactions']} interactions")
ratios, paired = {}, {}
if "yade" in best:
    base = best["yade"]["particle_steps_per_second"]
    ratios = {v: best[v]["particle_steps_per_second"] / base for v in variants}
    print("  throughput / yade: " + ", ".join(f"{v} {x:.2f}" for v, x in ratios.items()))
    # The VM's speed drifts over minutes: a variant against YADE's law in the same round (run
    # next to each other) is steadier than the best of each; the median of those is reported too.
    paired = {v: statistics.median(x["particle_steps_per_second"] / y["particle_steps_per_second"]
                                   for x, y in zip(rounds[v], rounds["yade"])) for v in variants}
    print("  median over rounds of throughput / yade in the same round: " + ", ".join(f"{v} {x:.2f}" for v, x in paired.items()))
diff = grid_pos = grid_spin = None
if args.check:
    diff, grid_pos, grid_spin = trajectory_difference(state, args.check)
    print(f"  ours vs ours-verlet after {args.check} steps: max |difference| of positions [m] and angular velocities [rad/s] = {diff:.3g}"
          f" (both with InsertionSortCollider); ours-verlet with GridCollider against it: positions {grid_pos:.3g} m, "
          f"angular velocities {grid_spin:.3g} rad/s")
if args.out:
    atomic_write_json(args.out, dict(provenance(sys.argv), threads=O.numThreads, length_factor=args.length_factor,
                                     steps=args.steps, warmup=args.warmup, repeats=args.repeats, best=best, median=median,
                                     rounds=rounds, ratios=ratios, paired_ratios=paired, trajectory_check_steps=args.check,
                                     trajectory_max_difference=diff, grid_collider_position_difference=grid_pos,
                                     grid_collider_spin_difference=grid_spin))
