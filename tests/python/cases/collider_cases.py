"""Tiny YADE scenes for the GridCollider tests; run as
``bin/yade -n -x collider_cases.py CASE OUT.json '{"param": value}'``.

The scenes are verlet_cases' (a tiny periodic or aperiodic paper drum, an open box of facets
with polydisperse spheres); a scene is brought to a flowing state and saved, then each collider
starts from that same file."""
import builtins
import json
import math
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
from yade import Matrix3, O, utils  # noqa: E402
from yade.wrapper import Bo1_Sphere_Aabb, ForceResetter, GridCollider, InsertionSortCollider, NewtonIntegrator, PyRunner  # noqa: E402

from drummix import scene  # noqa: E402
import verlet_cases  # noqa: E402


def collider():
    return O.engines[verlet_cases.collider_index()]


def pairs():
    """Every interaction in container order: ids, cellDist, real or not."""
    return [[i.id1, i.id2, *i.cellDist, bool(i.isReal)] for i in O.interactions.all(False)]


def saved(p, d):
    path = os.path.join(d, "state.yade.gz")
    verlet_cases.prepare(p, path)
    return path


def first_run(kind):
    """The interactions right after the first run of a new collider of ``kind`` (in the first
    step after loading: bounds are recomputed there, a loaded file has none)."""
    c = scene.swap_collider(kind)
    seen = []
    builtins._collider_record = lambda: seen.append(pairs()) if not seen else None
    engines = O.engines
    engines.insert(verlet_cases.collider_index() + 1, PyRunner(iterPeriod=1, initRun=True, command="_collider_record()"))
    O.engines = engines
    O.step()
    return c, seen[0]


def case_pairs(p):
    """From one saved flowing state, the first run of each collider (a new object: a fresh run):
    the interactions each leaves, and the grid's statistics."""
    out = {}
    with tempfile.TemporaryDirectory() as d:
        path = saved(p, d)
        for kind in ("insertion", "grid"):
            O.load(path)
            c, out[kind] = first_run(kind)
            if kind == "grid":
                out["grid_stats"] = dict(nLarge=c.nLarge, nNew=c.nNew, nErased=c.nErased, gridSize=list(c.gridSize),
                                         cellSize=list(c.cellSize), bodies=len(O.bodies))
                out["shapes"] = verlet_cases.shape_pairs()
                out["facets"] = [b.id for b in O.bodies if b and type(b.shape).__name__ == "Facet"]
    return out


def case_one_run(p):
    """One GridCollider run from a saved state (p["path"], made by case_save): the container's order."""
    O.load(p["path"])
    return dict(pairs=first_run("grid")[1])


def case_save(p):
    verlet_cases.prepare(p, p["path"])
    return {}


def case_trajectory(p):
    """From one saved flowing state, p["steps"] steps with each collider (the scene's own loop and
    integrator): bodies, real contacts and collider runs."""
    out = {}
    with tempfile.TemporaryDirectory() as d:
        path = saved(p, d)
        for kind in ("insertion", "grid"):
            O.load(path)
            c = scene.swap_collider(kind)
            runs0 = c.numAction
            O.run(p["steps"], True)
            out[kind] = dict(bodies=verlet_cases.body_state(), real=O.interactions.countReal(), runs=c.numAction - runs0,
                             pairs=sorted((i.id1, i.id2) for i in O.interactions if i.isReal))
    return out


def case_strides(p):
    """The drum with GridCollider: runs in p["steps"] steps; then the runs triggered by clearing the
    interactions and by adding a body, each followed by one step."""
    with tempfile.TemporaryDirectory() as d:
        O.load(saved(p, d))
    c = collider()
    assert type(c).__name__ == "GridCollider"
    runs0 = c.numAction
    O.run(p["steps"], True)
    out = dict(runs=c.numAction - runs0, strideActive=c.strideActive, verletDist=c.verletDist,
               newton=type(c.newton).__name__, real=O.interactions.countReal())
    quiet = c.numAction
    O.step()
    O.step()
    out["quiet_two_steps"] = c.numAction - quiet  # most pairs of steps: no run
    n = c.numAction
    O.interactions.clear()
    O.step()
    out.update(after_clear=c.numAction - n, real_after_clear=O.interactions.countReal())
    n = c.numAction
    O.bodies.append(utils.sphere(O.bodies[len(O.bodies) - 1].state.pos + (0.0, 0.0, 0.02), 1e-3))
    O.step()
    out["after_append"] = c.numAction - n
    n = c.numAction
    O.step()
    c.doSort = True
    O.step()
    out["after_doSort"] = c.numAction - n  # the step before may have run too (the new body)
    c.verletDist = 0  # no strides: every step
    n = c.numAction
    O.run(20, True)
    out.update(no_stride_runs=c.numAction - n, no_stride_active=c.strideActive)
    return out


def case_sweep_cap(p):
    """From one saved flowing state, p["steps"] steps with the scene's GridCollider at each
    maxSweepFactor of p["factors"]: collider runs, the sweep lengths in use, bodies and real
    contacts at the end; then the error for a factor below 1."""
    out = {}
    with tempfile.TemporaryDirectory() as d:
        path = saved(p, d)
        for f in p["factors"]:
            O.load(path)
            c = collider()
            c.maxSweepFactor = f
            runs0 = c.numAction
            O.step()  # the first run after a load: every body gets the cap there
            first = max(b.bound.sweepLength for b in O.bodies if b and b.bound and type(b.shape).__name__ == "Sphere")
            O.run(p["steps"] - 1, True)
            sweeps = [b.bound.sweepLength for b in O.bodies if b and b.bound and type(b.shape).__name__ == "Sphere"]
            out[str(f)] = dict(runs=c.numAction - runs0, bodies=verlet_cases.body_state(), verletDist=c.verletDist, first_sweep_max=first,
                               sweep_max=max(sweeps), sweep_min=min(sweeps), targetInterv=c.targetInterv, minSweepDistFactor=c.minSweepDistFactor,
                               pairs=sorted((i.id1, i.id2) for i in O.interactions if i.isReal))
        c.maxSweepFactor = 0.5
        c.doSort = True
        try:
            O.step()
            out["error"] = None
        except Exception as e:  # noqa: BLE001 (the message is what is tested)
            out["error"] = str(e)
    return out


def binned_bodies():
    """The bodies GridCollider bins (the others are its large bodies), from the bounds of its last
    run, by its rule: an extent (the largest side of the bounds) at most twice the lower
    quartile's."""
    ext = {b.id: max(b.bound.max[k] - b.bound.min[k] for k in range(3)) for b in O.bodies if b and b.bound}
    values = sorted(ext.values())
    limit = 2 * values[len(values) // 4]
    return {i for i, e in ext.items() if e <= limit}


def grid_key(i, c, binned):
    """The key GridCollider sorts interaction i by: the cell of its binned body (the one of the
    smaller id if both are), from the bounds of the collider's last run, with its arithmetic (the periodic cell's origin at 0,
    each low wrapped into the cell), numbered with the axis of the most cells slowest; the cell
    count for neither."""
    n = c.gridSize
    for body in (O.bodies[min(i.id1, i.id2)], O.bodies[max(i.id1, i.id2)]):
        if body.id not in binned:
            continue
        cell = []
        for ax in range(3):
            size = O.cell.size[ax]
            x = body.bound.min[ax]
            k = math.floor(x * (1 / size))
            w = x - k * size
            if w >= size:
                w -= size
            if w < 0:
                w += size
            f = math.floor(w * (1 / c.cellSize[ax]))
            cell.append(0 if not f >= 0 else min(int(f), n[ax] - 1))
        a = sorted((2, 1, 0), key=lambda ax: -n[ax])  # the axis with the most cells first (stable: z on a tie)
        return (cell[a[0]] * n[a[1]] + cell[a[1]]) * n[a[2]] + cell[a[2]]
    return n[0] * n[1] * n[2]


def consistent():
    """Every interaction of the container is the one its ids look up, no pair is listed twice,
    and the bodies' own lists hold exactly the container's interactions (none left behind by an
    erase that took the wrong place)."""
    ids = [(i.id1, i.id2) for i in O.interactions.all(False)]
    found = all(O.interactions.has(a, b) and O.interactions[a, b].id1 == a for a, b in ids)
    listed = sum(len(O.interactions.withBodyAll(b.id)) for b in O.bodies if b)
    return found and len(set(ids)) == len(ids) == len(O.interactions) and listed == 2 * len(ids)


def case_sort(p):
    """From one saved flowing state, p["steps"] steps with GridCollider.sortInterval 1 (every run
    sorts) and with 0 (never): after the sorting runs the container's keys in order, its
    consistency, runs, sorts and the pairs erased by runs after a sorting one; the count of the
    grid's large bodies and of those the key takes as large; bodies and real pairs of both; then
    the error for a negative interval."""
    out = {}
    with tempfile.TemporaryDirectory() as d:
        path = saved(p, d)
        for interval in (1, 0):
            O.load(path)
            c = collider()
            c.sortInterval = interval
            runs0, sorts0, erased = c.numAction, c.nSorts, 0
            for _ in range(p["steps"]):
                n = c.numAction
                O.step()
                erased += c.nErased if c.numAction > n > runs0 else 0  # erased by a run after a sorting one
            binned = binned_bodies()
            large = sum(1 for b in O.bodies if b and b.bound and b.id not in binned)
            out[str(interval)] = dict(runs=c.numAction - runs0, sorts=c.nSorts - sorts0, erased=erased, consistent=consistent(),
                                      nLarge=c.nLarge, large=large,
                                      keys=[grid_key(i, c, binned) for i in O.interactions.all(False)], bodies=verlet_cases.body_state(),
                                      pairs=sorted((i.id1, i.id2) for i in O.interactions if i.isReal))
        try:
            c.sortInterval = -1  # refused as it is set
            out["error"] = None
        except Exception as e:  # noqa: BLE001 (the message is what is tested)
            out["error"] = str(e)
    return out


def case_swap(p):
    """scene.swap_collider between kinds from a grid whose own settings are not the defaults:
    the settings of each new collider, in turn grid, insertion, grid."""
    O.reset()
    O.bodies.append(utils.sphere((0, 0, 0), 0.01))
    O.engines = [ForceResetter(), GridCollider([Bo1_Sphere_Aabb()], verletDist=0.002, maxSweepFactor=p["maxSweepFactor"],
                                               sortInterval=p["sortInterval"]), NewtonIntegrator()]
    out = []
    for kind in ("grid", "insertion", "grid"):
        c = scene.swap_collider(kind)
        out.append(dict(cls=type(c).__name__, verletDist=c.verletDist, **{a: getattr(c, a, None) for a in scene.GRID_ONLY_ATTRIBUTES}))
    return out


def case_sheared(p):
    """A tiny periodic drum whose cell is then sheared: the first run's error."""
    verlet_cases.build_drum(dict(p, periodic=True))
    h = O.cell.hSize
    O.cell.hSize = Matrix3(h[0, 0], 0.1 * h[1, 1], 0, 0, h[1, 1], 0, 0, 0, h[2, 2])
    try:
        O.step()
    except (RuntimeError, ValueError) as e:  # std::invalid_argument arrives as ValueError
        return dict(error=str(e))
    return dict(error=None)


def case_big_body(p):
    """A periodic unit cell with a small sphere (id 0) and one of radius p["radius"] (id 1; bounds
    over half the cell when > 0.25) that the small one touches across the cell's boundary; p["allow"] sets
    allowBiggerThanPeriod on both colliders. Each collider's pairs after one step, or its error."""
    out = {}
    for cls in (InsertionSortCollider, GridCollider):
        O.reset()
        O.periodic = True
        O.cell.setBox(1, 1, 1)
        O.bodies.append(utils.sphere((0.5, 0.5, 0.5 + p["radius"] + 0.01 - 1.0), 0.02))  # an image away, along z
        O.bodies.append(utils.sphere((0.5, 0.5, 0.5), p["radius"]))
        O.engines = [ForceResetter(), cls([Bo1_Sphere_Aabb()], allowBiggerThanPeriod=p["allow"]), NewtonIntegrator()]
        O.dt = 1e-6
        try:
            O.step()
            out[cls.__name__] = dict(pairs=pairs(), error=None)
        except (RuntimeError, ValueError) as e:
            out[cls.__name__] = dict(pairs=None, error=str(e))
    return out


if __name__ == "__main__":
    from drummix.recorder import atomic_write_json
    atomic_write_json(sys.argv[2], globals()["case_" + sys.argv[1]](json.loads(sys.argv[3] if len(sys.argv) > 3 else "{}")))
