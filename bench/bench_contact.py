"""Contact-law benchmark (not a test): one dense settled packing of Table-1 spheres in a box,
timed for N steps with YADE's own Law2_ScGeom_MindlinPhys_Mindlin (betan = betas = the EDEM
value, no cohesion) and with our cohesive law (cohesion on), in the same run.

    bin/yade -n -j THREADS -x bench/bench_contact.py [--particles 10000] [--steps 2000] [--out FILE]

Prints particle-steps/s, microseconds per contact per step and the ratio ours / YADE's (a
ratio of time per step: <= 1.0 means ours costs no more).
"""
import argparse
import math
import sys
import time

from yade import O, pack, utils
from yade.wrapper import (Bo1_Facet_Aabb, Bo1_Sphere_Aabb, Bo1_Wall_Aabb, ForceResetter, FrictMat, Ig2_Facet_Sphere_ScGeom,
                          Ig2_Sphere_Sphere_ScGeom, Ig2_Wall_Sphere_ScGeom, InsertionSortCollider, InteractionLoop,
                          NewtonIntegrator)

from drummix import materials
from drummix.presets import ParticleMaterial
from drummix.recorder import atomic_write_json, provenance

ap = argparse.ArgumentParser(prog="bench_contact.py")
ap.add_argument("--particles", type=int, default=10000, help="number of spheres (>= 10000 for the recorded figure)")
ap.add_argument("--steps", type=int, default=2000, help="timed steps per law")
ap.add_argument("--settle", type=float, default=0.4, help="settling time before timing [s]")
ap.add_argument("--out", default=None, help="also write the figures as JSON here")
args = ap.parse_args(sys.argv[1:])

P = ParticleMaterial(cohesion=4500.0)
r = 0.0035


def box_walls(side, height, mat):
    return [utils.wall(0, axis=0, material=mat), utils.wall(side, axis=0, material=mat),
            utils.wall(0, axis=1, material=mat), utils.wall(side, axis=1, material=mat),
            utils.wall(0, axis=2, material=mat)]


def packing():
    """Positions of a settled packing (made once, with our law, then reused for both laws)."""
    side = (args.particles * (2 * r) ** 3 / 0.3 / 3) ** (1 / 3)  # a loose cloud 3 side-lengths tall
    sp = pack.SpherePack()
    n = sp.makeCloud((r, r, r), (side - r, side - r, 3 * side), rMean=r, rRelFuzz=0, num=args.particles, seed=1)
    if n < args.particles:
        raise SystemExit(f"only {n} spheres fit the cloud box")
    return side, [c for c, _ in sp]


def setup(law, side, centers):
    O.reset()
    if law == "yade":
        mat = FrictMat(young=P.young, poisson=P.poisson, density=P.density, frictionAngle=math.atan(P.static_friction))
        loop = InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Facet_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
                               *materials.yade_mindlin_functors(P.restitution))
    else:
        mat = materials.yade_material(P)
        loop = materials.interaction_loop("EdemV1")
    O.materials.append(mat)
    O.bodies.append(box_walls(side, 3 * side, mat))
    O.bodies.append([utils.sphere(c, r, material=mat) for c in centers])
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb(), Bo1_Wall_Aabb()], verletDist=0.25 * r),
                 loop, NewtonIntegrator(gravity=(0, 0, -9.81), damping=0.0)]
    O.dt = 0.2 * P.rayleigh_time(r)


side, centers = packing()
setup("ours", side, centers)
O.run(int(args.settle / O.dt), True)
settled = [tuple(O.bodies[i].state.pos) for i in range(5, len(O.bodies))]

results = {}
for law in ("yade", "ours"):
    setup(law, side, settled)
    O.run(200, True)  # warm-up: contacts form, collider settles into its stride
    t0 = time.time()
    O.run(args.steps, True)
    wall = time.time() - t0
    contacts = sum(1 for i in O.interactions if i.isReal)
    pss = args.particles * args.steps / wall
    results[law] = dict(seconds=wall, particle_steps_per_second=pss, contacts=contacts,
                        us_per_contact_step=wall / args.steps / max(contacts, 1) * 1e6)
    print(f"{law:5s}: {pss:10.4g} particle-steps/s, {results[law]['us_per_contact_step']:.3f} us per contact-step, "
          f"{contacts} contacts, {wall:.1f} s", flush=True)

ratio = results["ours"]["seconds"] / results["yade"]["seconds"]
print(f"time ratio ours / YADE Mindlin = {ratio:.3f} (threads: {O.numThreads}, particles: {args.particles}, steps: {args.steps})")
if args.out:
    atomic_write_json(args.out, dict(provenance(sys.argv), results=results, time_ratio=ratio, threads=O.numThreads,
                                     particles=args.particles, steps=args.steps))
