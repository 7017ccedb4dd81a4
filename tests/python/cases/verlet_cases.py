"""Tiny YADE scenes for the VerletInteractionLoop tests; run as
``bin/yade -n -x verlet_cases.py CASE OUT.json '{"param": value}'``.

A scene is built, brought to a state with many contacts forming and breaking, and saved with
O.save; each "run" then loads that same file, optionally changes the loop (plain InteractionLoop
with the same functor objects, verlet=False, the collider moved after the loop, ...), runs and
records the full state. The pytest side compares the runs."""
import builtins
import json
import os
import sys
import tempfile

from yade import Vector3, O, geom, pack, utils
from yade.wrapper import (Bo1_Facet_Aabb, Bo1_Sphere_Aabb, BoundedRollingFriction, ForceResetter, GridCollider, InsertionSortCollider, InteractionLoop,
                          NewtonIntegrator, PyRunner, State, SumIntrForcesCb, TranslationEngine)

from drummix import materials, scene
from drummix.presets import ParticleMaterial, paper_preset


# --- scenes -------------------------------------------------------------------------------------
def drum_preset(p):
    """The paper preset (Table 1, k = 4500 J/m^3, four baffles of L_b/R = 0.5) shrunk to a tiny drum."""
    return paper_preset(4500.0).with_overrides(drum_radius=p.get("radius", 0.07), drum_length=p.get("length", 0.035),
                                               n_particles=p.get("n", 300), rpm=p.get("rpm", 10.0),
                                               periodic=p.get("periodic", True), seed=p.get("seed", 1))


def build_drum(p):
    """A drum from scene.build without settling: rotation starts at once and the loose cloud
    falls into the turning drum, so during the warm-up and the compared steps contacts form,
    last and break (particle-particle and particle-facet)."""
    ds = scene.build(drum_preset(p), settle=False, collider_options=p.get("collider_options"))
    scene.start_rotation(ds)
    return ds


def build_box(p):
    """Aperiodic: polydisperse cohesive spheres falling into an open box of facets (no masks, so
    the collider also lists facet-facet pairs, which no functor handles). The spheres are
    appended before the facets, so every sphere-facet pair has the sphere as id1 and InteractionLoop
    swaps it on the first visit."""
    O.reset()
    mat = materials.yade_material(ParticleMaterial(cohesion=4500.0))
    O.materials.append(mat)
    r = 3.5e-3
    sp = pack.SpherePack()
    sp.makeCloud((0.0, 0.0, 0.0), (0.06, 0.06, 0.12), rMean=r, rRelFuzz=0.3, num=p.get("n", 300), seed=p.get("seed", 1))
    for c, rad in sp:
        O.bodies.append(utils.sphere(c, rad, material=mat))
    O.bodies.append(geom.facetBox((0.03, 0.03, 0.06), (0.03, 0.03, 0.06), wallMask=31, material=mat, fixed=True))
    rmin = min(rad for _, rad in sp)
    O.engines = [ForceResetter(),
                 InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb()], verletDist=0.25 * r),
                 materials.interaction_loop("EdemV1"),
                 NewtonIntegrator(gravity=(0, 0, -9.81), damping=0.0)]
    O.dt = 0.2 * mat.rayleighTime(rmin)


def prepare(p, path):
    if p["scene"] == "box":
        build_box(p)
    else:
        build_drum(dict(p, periodic=p["scene"] == "drum_periodic"))
    O.run(p["warm"], True)
    O.save(path)


# --- engine surgery ---------------------------------------------------------------------------
def loop_index():
    ix = [k for k, e in enumerate(O.engines) if isinstance(e, InteractionLoop)]
    assert len(ix) == 1, [type(e).__name__ for e in O.engines]
    return ix[0]


COLLIDERS = (InsertionSortCollider, GridCollider)


def collider_index():
    return [k for k, e in enumerate(O.engines) if isinstance(e, COLLIDERS)][0]


def set_up(spec, count_every=1):
    """spec = kind[+mod...]: kind 'plain' (YADE's InteractionLoop with the saved loop's functor
    objects, and BoundedRollingFriction after it), 'verlet' (the saved VerletInteractionLoop) or 'verlet_off' (it, with verlet=False);
    mods: 'collider_after', 'sorted' (loopOnSortedInteractions), 'callback' (SumIntrForcesCb),
    'nofuse' (fuse=False), 'nocompact' (compact=False), 'norecords' (compactState=False), 'sync5'
    (syncInterval=5), 'sort0' / 'sort1' (GridCollider.sortInterval 0 / 1), 'again' (none: the same spec run twice).
    The per-step counters are a PyRunner firing every count_every steps (0: none); a firing
    PyRunner is Python between two steps, so no step after it is quiet (StepWatch)."""
    kind, *mods = spec.split("+")
    engines = list(O.engines)
    k = loop_index()
    saved = engines[k]
    assert type(saved).__name__ == "VerletInteractionLoop", type(saved).__name__
    if kind == "plain":
        loop = InteractionLoop(list(saved.geomDispatcher.functors), list(saved.physDispatcher.functors),
                               list(saved.lawDispatcher.functors))
        assert type(loop).__name__ == "InteractionLoop"
    else:
        loop = saved
        loop.verlet = kind != "verlet_off"
    engines[k] = loop
    if kind == "plain":  # YADE's loop leaves the law's per-body rolling friction to this engine
        engines.insert(k + 1, BoundedRollingFriction())
    for m in mods:
        if m == "collider_after":
            c = engines.pop([j for j, e in enumerate(engines) if isinstance(e, COLLIDERS)][0])
            engines.insert(engines.index(loop) + 1, c)
        elif m == "sorted":
            loop.loopOnSortedInteractions = True
        elif m == "callback":
            loop.callbacks = [SumIntrForcesCb()]
        elif m == "again":  # no change: a second run of the same spec (thread-order noise floor)
            pass
        elif m == "nofuse":  # the fused pass for real contacts, where the engine has one
            if hasattr(loop, "fuse"):
                loop.fuse = False
        elif m == "nocompact":
            loop.compact = False
        elif m == "norecords":
            loop.compactState = False
        elif m == "sync5":
            loop.syncInterval = 5
        elif m in ("sort0", "sort1"):  # GridCollider sorts the container never / at every run
            engines[[j for j, e in enumerate(engines) if isinstance(e, COLLIDERS)][0]].sortInterval = int(m[-1])
        else:
            raise ValueError(m)
    # Counters after the integrator, once per step: what this step's loop visited and checked.
    if count_every:
        engines.append(PyRunner(iterPeriod=count_every, command="_verlet_count()"))
    O.engines = engines
    return loop


def counters(loop):
    c = dict(steps=0, visited=0, checked=0, fused=0, fused_facets=0, container=0, max_skipped=0)
    is_verlet = hasattr(loop, "nVisited")

    def count():
        c["steps"] += 1
        c["container"] += len(O.interactions)  # what InteractionLoop visits
        if is_verlet:
            c["visited"] += loop.nVisited
            c["checked"] += loop.nChecked
            c["fused"] += getattr(loop, "nFused", 0)
            c["fused_facets"] += getattr(loop, "nFusedFacets", 0)
            c["max_skipped"] = max(c["max_skipped"], loop.nSkipped)

    builtins._verlet_count = count
    return c


# --- measurements -----------------------------------------------------------------------------
def body_state():
    """Every body (particles and facets): id, position, velocity, angular velocity, orientation."""
    out = []
    for b in O.bodies:
        if b is None:
            continue
        s = b.state
        out.append([b.id, *s.pos, *s.vel, *s.angVel, *s.ori])
    return out


def contact_state():
    """Every real interaction in container order: ids, normal and shear force; and the sums."""
    rows, fn_sum, fn_abs = [], [0.0, 0.0, 0.0], 0.0
    for i in O.interactions:
        if not i.isReal:
            continue
        fn, fs = i.phys.normalForce, i.phys.shearForce
        rows.append([i.id1, i.id2, *fn, *fs])
        for j in range(3):
            fn_sum[j] += fn[j]
        fn_abs += fn.norm()
    return rows, fn_sum, fn_abs


def shape_pairs(only_real=False):
    out = {}
    for i in O.interactions.all(only_real):
        a, b = sorted((O.bodies[i.id1].shape.__class__.__name__, O.bodies[i.id2].shape.__class__.__name__))
        out[f"{a}-{b}"] = out.get(f"{a}-{b}", 0) + 1
    return out


def between(plan):
    """Python-side changes between runs, chosen deterministically from the current state.
    plan: contacts (real sphere-sphere contacts to erase), facet_contacts (real sphere-facet),
    potential (non-real interactions), bodies (particles with the most real contacts);
    grow (utils.growParticles factor), collider_dead (switch the collider off), sort_interval
    (GridCollider.sortInterval from now on), teleport (move
    the first sphere this far along x [m]), create (utils.createInteraction on that many
    potential sphere pairs: the container keeps its size but not its order); hold (that many of
    the spheres with the most real contacts get their rotations about x and y blocked, as many more are made
    non-dynamic: the rolling friction's per-body pass must see both)."""
    real = sorted((i for i in O.interactions if i.isReal), key=lambda i: (i.id1, i.id2))
    kind = lambda i: {O.bodies[i.id1].shape.__class__.__name__, O.bodies[i.id2].shape.__class__.__name__}  # noqa: E731
    ss = [i for i in real if kind(i) == {"Sphere"}][: plan.get("contacts", 0)]
    sf = [i for i in real if kind(i) == {"Sphere", "Facet"}][: plan.get("facet_contacts", 0)]
    pot = sorted((i for i in O.interactions.all(False) if not i.isReal and kind(i) == {"Sphere"}),
                 key=lambda i: (i.id1, i.id2))[: plan.get("potential", 0)]
    done = dict(interactions=[[i.id1, i.id2] for i in ss + sf + pot], bodies=[])
    for a, b in done["interactions"]:
        O.interactions.erase(a, b)
    n_real = {}  # real contacts per sphere
    for i in real:
        for j in (i.id1, i.id2):
            if O.bodies[j].shape.__class__.__name__ == "Sphere":
                n_real[j] = n_real.get(j, 0) + 1
    busiest = sorted(n_real, key=lambda j: (-n_real[j], j))
    if plan.get("bodies"):
        victims = busiest[: plan["bodies"]]
        for j in victims:
            assert O.bodies.erase(j)
        done["bodies"] = victims
    if plan.get("hold"):
        spun, frozen = busiest[: plan["hold"]], busiest[plan["hold"]: 2 * plan["hold"]]
        for j in spun:
            O.bodies[j].state.blockedDOFs = "XY"
        for j in frozen:
            O.bodies[j].dynamic = False
        done["held"] = dict(spin=[[j, *O.bodies[j].state.angVel] for j in spun],
                            frozen=[[j, *O.bodies[j].state.vel, *O.bodies[j].state.angVel] for j in frozen],
                            contacts=[n_real[j] for j in spun + frozen])
    if plan.get("grow"):
        utils.growParticles(plan["grow"], updateMass=False)
    if plan.get("collider_dead"):
        O.engines[collider_index()].dead = True
    if "sort_interval" in plan:
        O.engines[collider_index()].sortInterval = plan["sort_interval"]
    if plan.get("teleport"):
        j = min(b.id for b in O.bodies if b and b.shape.__class__.__name__ == "Sphere")
        O.bodies[j].state.pos = O.bodies[j].state.pos + Vector3(plan["teleport"], 0, 0)
        done["bodies"].append(j)
    if plan.get("create"):
        fresh = sorted((i for i in O.interactions.all(False) if not i.isReal and kind(i) == {"Sphere"}),
                       key=lambda i: (i.id1, i.id2))[: plan["create"]]
        for i in fresh:
            utils.createInteraction(i.id1, i.id2)
            done["interactions"].append([i.id1, i.id2])
    done["size_after"] = len(O.interactions)
    return done


def kick():
    """From a PyRunner, mid-run: the sphere with the lowest id gets a velocity kick (x) and a spin,
    so contacts must see the new motion in the next step."""
    j = min(b.id for b in O.bodies if b and b.shape.__class__.__name__ == "Sphere")
    s = O.bodies[j].state
    s.vel = s.vel + Vector3(0.3, 0, 0)
    s.angVel = s.angVel + Vector3(0, 0, 50.0)


def restate():
    """From a PyRunner, mid-run: every body gets a new State made in Python with the same values
    (invisible to the physics; LeanNewtonIntegrator moves them into a new block next step)."""
    for b in O.bodies:
        if b is not None:
            fresh = State()
            fresh.updateAttrs(b.state.dict())
            b.state = fresh


def push():
    """From a PyRunner before the loop, every step: the sphere with the lowest id gets a force and
    a torque through O.forces (the container's per-thread arrays, summed at sync)."""
    j = min(b.id for b in O.bodies if b and b.shape.__class__.__name__ == "Sphere")
    O.forces.addF(j, (2e-3, 0, 1e-3))
    O.forces.addT(j, (0, 1e-7, 0))


def contact_outputs():
    """Every value a script reads of the real contacts (container order), as one digest, and
    their count: normal and shear force, the law's outputs and spring, and the geometry."""
    import hashlib
    import struct
    values = []
    for i in O.interactions:
        if not i.isReal:
            continue
        ph, g = i.phys, i.geom
        values += [*ph.normalForce, *ph.shearForce, *ph.shearDisp, ph.kn, ph.ks, ph.elasticForce, ph.dampingForce,
                   ph.cohesionForce, float(ph.isSliding), float(ph.patchOwner),
                   *g.contactPoint, *g.normal, g.penetrationDepth, g.refR1, g.refR2, *g.shearInc]
    return [hashlib.sha256(struct.pack(f"{len(values)}d", *values)).hexdigest(), len(values)]


def in_run_changes(p):
    """Engines that change bodies during a run: p["kick"] a PyRunner calling kick() every that many
    steps (after the integrator, so the change lands between two steps); p["restate"] one calling
    restate() so; p["push"] forces and torques from Python (push(), every step before the loop)
    and permanent ones; p["translate"] a TranslationEngine (unknown to StepWatch) driving the sphere with
    the highest id along x."""
    engines = list(O.engines)
    if p.get("probe"):  # a script reading every contact's values from a PyRunner: {"iterPeriod": n} or {"virtPeriodSteps": x} (x O.dt)
        builtins._verlet_probes = []
        builtins._verlet_probe = lambda: builtins._verlet_probes.append([O.iter] + contact_outputs())
        period = {k: v for k, v in p["probe"].items() if k in ("iterPeriod", "realPeriod", "nDo")}
        if "virtPeriodSteps" in p["probe"]:
            period["virtPeriod"] = p["probe"]["virtPeriodSteps"] * O.dt
        runner = PyRunner(command="_verlet_probe()", **period)
        if p.get("probe_first"):  # before the loop: it reads what the step before left
            engines.insert(1, runner)
        else:
            engines.append(runner)
    if p.get("kick"):
        builtins._verlet_kick = kick
        engines.append(PyRunner(iterPeriod=p["kick"], command="_verlet_kick()"))
    if p.get("restate"):
        builtins._verlet_restate = restate
        engines.append(PyRunner(iterPeriod=p["restate"], command="_verlet_restate()"))
    if p.get("push"):  # forces from Python each step, and a permanent force on the highest sphere
        builtins._verlet_push = push
        engines.insert(1, PyRunner(iterPeriod=1, command="_verlet_push()"))
        j = max(b.id for b in O.bodies if b and b.shape.__class__.__name__ == "Sphere")
        O.forces.setPermF(j, (-1e-3, 0, 0))
        O.forces.setPermT(j, (0, 0, 2e-7))
    if p.get("translate"):
        j = max(b.id for b in O.bodies if b and b.shape.__class__.__name__ == "Sphere")
        engines.insert(1, TranslationEngine(ids=[j], velocity=p["translate"], translationAxis=(1, 0, 0)))
    O.engines = engines


def run_one(p, path, spec):
    O.load(path)
    loop = set_up(spec, p.get("count_every", 1))
    in_run_changes(p)
    if p.get("energy"):
        O.trackEnergy = True
    if p.get("never_erase"):  # contacts that end stay real, with zero forces
        for f in loop.lawDispatcher.functors:
            f.neverErase = True
    if "detection_factor" in p:  # set in every run the same way, as YADE scripts do after the first step
        ss = [f for f in loop.geomDispatcher.functors if type(f).__name__ == "Ig2_Sphere_Sphere_ScGeom"][0]
        ss.interactionDetectionFactor = p["detection_factor"]
    c = counters(loop)
    collider = O.engines[collider_index()]
    runs0 = collider.numAction
    start_real = {(i.id1, i.id2) for i in O.interactions if i.isReal}
    erased = []
    done = 0
    def by_time(n):  # a run that ends by O.stopAtTime after n steps
        O.stopAtTime = O.time + (n - 0.5) * O.dt
        O.run()
        O.wait()
    advance = ((lambda n: [O.step() for _ in range(n)]) if p.get("stepwise") else by_time if p.get("by_time")
               else (lambda n: O.run(n, True)))
    for at, plan in p.get("between", []):
        advance(at - done)
        done = at
        erased.append(between(plan))
    advance(p["steps"] - done)
    rows, fn_sum, fn_abs = contact_state()
    end_real = {(r[0], r[1]) for r in rows}
    reformed = sum(1 for e in erased for a, b in e["interactions"] if (a, b) in end_real or (b, a) in end_real)
    out = dict(spec=spec, loop=type(O.engines[loop_index()]).__name__, bodies=body_state(), contacts=rows,
               sorts=getattr(collider, "nSorts", 0), compactions=getattr(loop, "nCompactions", 0),
               fn_sum=fn_sum, fn_abs=fn_abs, n_real_start=len(start_real), n_real_end=len(end_real),
               formed=len(end_real - start_real), broken=len(start_real - end_real), collider_runs=collider.numAction - runs0,
               iter=O.iter, counters=c, erased=erased, reformed=reformed, pairs=shape_pairs(), time=O.time)
    if p.get("energy"):
        out["energy"] = {k: v for k, v in O.energy.items()}
    if hasattr(loop, "nRebuilds"):
        out.update(nRebuilds=loop.nRebuilds, nSkipped=loop.nSkipped, nChecked=loop.nChecked, nVisited=loop.nVisited,
                   verlet=loop.verlet, fuse=getattr(loop, "fuse", None), quietSteps=loop.quietSteps,
                   motionSteps=loop.motionSteps, nReclassified=loop.nReclassified,
                   recordSteps=getattr(loop, "recordSteps", None), lateFlushes=getattr(loop, "lateFlushes", None))
    if p.get("probe"):
        out["probes"] = builtins._verlet_probes
    out["outputs"] = contact_outputs()
    integrator = next(e for e in O.engines if isinstance(e, NewtonIntegrator))
    out.update(integrator=type(integrator).__name__, integrator_quiet=getattr(integrator, "quietSteps", None),
               integrator_compactions=getattr(integrator, "nStateCompactions", None),
               integrator_lean=getattr(integrator, "leanSteps", None))
    return out


def case_runs(p):
    """Prepare and save a scene once, then run it once per spec in p["runs"] from the saved file."""
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "state.yade.gz")
        prepare(p, path)
        runs = {spec: run_one(p, path, spec) for spec in p["runs"]}
    return dict(runs=runs, dt=O.dt)


def case_pause(p):
    """The saved drum run up to p["cycles"] times (while short of half of p["steps"]) for a few
    milliseconds and paused from this (Python) thread wherever the run happens to be, then run
    on to p["steps"] steps from the start; the
    same with InteractionLoop in one run. An O.pause() that comes after the loop's step began
    stops the run after a step on the records (about two thirds of a step's time): the next step
    finds them newer than the objects."""
    import random
    import time
    draw = random.Random(p.get("seed", 1))
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "state.yade.gz")
        prepare(p, path)
        out = {}
        for spec in ("plain", "verlet"):
            O.load(path)
            loop = set_up(spec, count_every=0)
            start = O.iter
            cycles, per_cycle, flushed = 0, [], 0
            while spec == "verlet" and cycles < p["cycles"] and O.iter - start < p["steps"] // 2:
                before, late = O.iter, loop.lateFlushes
                O.run()
                time.sleep(draw.uniform(0.001, 0.005))
                O.pause()
                # O.wait() returns as soon as the pause is asked (YADE's pyOmega::wait reads the flag),
                # while the step under way goes on: let it end, or the next O.run() lets that
                # thread run on (one continuous run, no pause seen).
                time.sleep(0.05)
                O.wait()
                cycles += 1
                per_cycle.append(O.iter - before)
                flushed += loop.lateFlushes - late  # by the paused step itself (its integrator)
            assert O.iter - start < p["steps"], (O.iter - start, "ran too far between pauses")
            O.run(start + p["steps"] - O.iter, True)
            out[spec] = dict(bodies=body_state(), contacts=contact_state()[0], outputs=contact_outputs(), iter=O.iter, cycles=cycles, steps_per_cycle=per_cycle, flushed_in_step=flushed,
                             lateFlushes=getattr(loop, "lateFlushes", None), recordSteps=getattr(loop, "recordSteps", None))
    return out


def case_sync_interval(p):
    """syncInterval set out of range: the error's text."""
    O.reset()
    from yade.wrapper import VerletInteractionLoop
    try:
        VerletInteractionLoop(syncInterval=p["value"])
    except Exception as e:  # noqa: BLE001 (the message is the result)
        return dict(error=f"{type(e).__name__}: {e}")
    return dict(error=None)


def case_handles(p):
    """Handles to the phys of real sphere-sphere contacts, taken after one step, against each
    contact's own phys after the collider has run at least twice: how many handles went stale."""
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "state.yade.gz")
        prepare(p, path)
        O.load(path)
    loop = set_up("verlet" if p["compact"] else "verlet+nocompact")
    counters(loop)  # defines the per-step counter set_up schedules
    O.run(1, True)
    spheres = {b.id for b in O.bodies if b.shape.__class__.__name__ == "Sphere"}
    handles = {(i.id1, i.id2): i.phys for i in O.interactions if i.isReal and i.id1 in spheres and i.id2 in spheres}
    collider = O.engines[collider_index()]
    runs0, compactions0 = collider.numAction, loop.nCompactions
    # Until the collider has run twice and (with compact) the block has been made again: it is
    # made again only once enough contacts are new.
    for _ in range(5000):
        if collider.numAction - runs0 >= 2 and (not loop.compact or loop.nCompactions > compactions0):
            break
        O.run(1, True)
    alive = stale = 0
    for (a, b), ph in handles.items():
        i = O.interactions[a, b] if O.interactions.has(a, b) else None
        if i is None or not i.isReal:
            continue
        alive += 1
        stale += tuple(ph.normalForce) != tuple(i.phys.normalForce)
    return dict(alive=alive, stale=stale, collider_runs=collider.numAction - runs0, compact=loop.compact,
                compactions=loop.nCompactions - compactions0, rebuilds=loop.nRebuilds)


def build_pair(p):
    """One contact that forms, lasts and ends between two collider runs: a spinning sphere (k = 0)
    flying at a second sphere, or at a facet appended after it (the sphere is then id1: the
    functor swaps the pair on its first visit). Every body is swept by verletDist = 4 mm
    (targetInterv off), far more than anything moves, so the collider runs once, at the start."""
    O.reset()
    mat = materials.yade_material(ParticleMaterial(cohesion=0.0))
    O.materials.append(mat)
    r, v = 3.5e-3, 0.05
    O.bodies.append(utils.sphere((0, 0, 0), r, material=mat))
    O.bodies[0].state.vel = (v, 0, 0)
    O.bodies[0].state.angVel = (0, 5, 20)
    if p["target"] == "sphere":
        O.bodies.append(utils.sphere((2 * r + 5e-4, 1e-3, 0), r, material=mat))
        O.bodies[1].state.vel = (-v, 0, 0)
    elif p["target"] == "facet_periodic":
        # The sphere meets the facet's periodic image across the cell's x = 0 face: the pair has
        # a non-zero cellDist, which the functor's swap negates.
        O.periodic = True
        O.cell.setBox(0.06, 0.06, 0.06)
        O.bodies[0].state.pos = (0, 0.03, 0.03)
        O.bodies[0].state.vel = (-v, 0, 0)
        x = 0.06 - (r + 5e-4)
        O.bodies.append(utils.facet([(x, 0.02, 0.02), (x, 0.04, 0.02), (x, 0.03, 0.042)], material=mat, fixed=True))
    else:
        x = r + 5e-4
        O.bodies.append(utils.facet([(x, -0.02, -0.02), (x, 0.02, -0.02), (x, 0.0, 0.03)], material=mat, fixed=True))
    factor = p.get("factor", 1.0)  # interaction detection factor (> 1: geometry made before the spheres touch)
    loop = materials.interaction_loop("EdemV1")
    for f in loop.geomDispatcher.functors:
        if type(f).__name__ == "Ig2_Sphere_Sphere_ScGeom":
            f.interactionDetectionFactor = factor
    O.engines = [ForceResetter(),
                 InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=factor), Bo1_Facet_Aabb()], verletDist=4e-3, targetInterv=-1),
                 loop,
                 NewtonIntegrator(gravity=(0, 0, 0), damping=0.0)]
    O.dt = 0.2 * mat.rayleighTime(r)


def case_pair(p):
    """The pair scene run with InteractionLoop and with VerletInteractionLoop, one O.step at a time
    (per-step counters of the Verlet loop), and with VerletInteractionLoop in one O.run (quiet
    steps): final bodies and contacts of each, the per-step counters and the collider's runs."""
    steps = p.get("steps", 300)
    out = {}
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "pair.yade.gz")
        build_pair(p)
        O.save(path)
        for spec, stepwise in (("plain", True), ("verlet", True), ("verlet", False)):
            O.load(path)
            loop = set_up(spec, count_every=0)
            collider = O.engines[collider_index()]
            per_step = []
            if stepwise:
                for _ in range(steps):
                    O.step()
                    if spec == "verlet":
                        per_step.append(dict(fused=loop.nFused, facets=loop.nFusedFacets, visited=loop.nVisited,
                                             checked=loop.nChecked, real=sum(1 for i in O.interactions if i.isReal)))
            else:
                O.run(steps, True)
            key = spec + ("" if stepwise else "+quiet")
            out[key] = dict(bodies=body_state(), contacts=contact_state()[0], collider_runs=collider.numAction,
                            per_step=per_step, reclassified=getattr(loop, "nReclassified", None),
                            rebuilds=getattr(loop, "nRebuilds", None), quiet=getattr(loop, "quietSteps", None),
                            cell_dists=[list(i.cellDist) for i in O.interactions.all(False)])
    return out


def case_pairs(p):
    """The drum after a short warm-up: interaction counts by shape pair, and the masks."""
    build_drum(p)
    O.run(p.get("warm", 50), True)
    collider = O.engines[collider_index()]
    masks = {}
    for b in O.bodies:
        masks.setdefault(b.shape.__class__.__name__, set()).add(b.mask)
    return dict(all=shape_pairs(False), real=shape_pairs(True), masks={k: sorted(v) for k, v in masks.items()},
                avoid=collider.avoidSelfInteractionMask, collider_runs=collider.numAction, n=len(O.interactions))


if __name__ == "__main__":
    from drummix.recorder import atomic_write_json
    atomic_write_json(sys.argv[2], globals()["case_" + sys.argv[1]](json.loads(sys.argv[3] if len(sys.argv) > 3 else "{}")))
