"""Tiny YADE scenes for the contact-law tests; run as
``bin/yade -n -x contact_cases.py CASE OUT.json '{"param": value}'``.
Each case measures and writes numbers; the pytest side compares them with physics."""
import json
import math
import sys

from yade import O, utils
from yade._minieigenHP import Vector3
from yade.wrapper import (ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Facet_Aabb, Bo1_Wall_Aabb,
                          NewtonIntegrator, PyRunner, CohHertzMindlinMat)

from drummix import materials
from drummix.presets import ParticleMaterial

R = 3.5e-3  # Table 1 particle radius [m]


def material(**kw):
    return materials.yade_material(ParticleMaterial(**kw))


def scene(gravity=(0, 0, 0), area_law="EdemV1", **law):
    O.reset()
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb(), Bo1_Wall_Aabb()], verletDist=0.2 * R),
        materials.interaction_loop(area_law, **law),
        NewtonIntegrator(gravity=gravity, damping=0),
    ]


def scene_kinetic(s):
    return 0.5 * s.mass * s.vel.squaredNorm() + 0.5 * sum(s.inertia[j] * s.angVel[j] ** 2 for j in range(3))


def big_facet(mat, z=0.0, down=False):
    # One large triangle: no seams under the sphere's path (a seam would give two contacts).
    v = [(-1, -1, z), (2, -1, z), (-1, 2, z)]
    if down:
        v = v[::-1]
    return O.bodies.append(utils.facet(v, material=mat, fixed=True))


def only_interaction():
    its = [i for i in O.interactions if i.isReal]
    assert len(its) == 1, f"expected one contact, found {len(its)}"
    return its[0]


def case_prescribed_overlap(p):
    """One step at a prescribed overlap and approach speed; report the law's forces."""
    scene(area_law=p["area_law"])
    mat = material(cohesion=p["k"], restitution=p["e"])
    O.materials.append(mat)
    d = p["delta"]
    if p["partner"] == "sphere":
        a = O.bodies.append(utils.sphere((0, 0, 0), R, material=mat))
        b = O.bodies.append(utils.sphere((2 * R - d, 0, 0), R, material=mat))
        O.bodies[b].state.vel = (-p["v"], 0, 0)
    else:
        if p["partner"] == "facet":
            a = big_facet(mat)
        else:
            a = O.bodies.append(utils.wall(0, axis=2, material=mat))
        b = O.bodies.append(utils.sphere((0, 0, R - d), R, material=mat))
        O.bodies[b].state.vel = (0, 0, -p["v"])
    O.dt = 1e-9
    O.step()
    i = only_interaction()
    ph = i.phys
    return dict(normal=list(i.geom.normal), normalForce=list(ph.normalForce), elastic=ph.elasticForce,
                damping=ph.dampingForce, cohesion=ph.cohesionForce, Rstar=ph.Rstar, Estar=ph.Estar,
                Gstar=ph.Gstar, mstar=ph.mstar, K=ph.K, kn=ph.kn, ks=ph.ks, beta=ph.beta,
                mass=O.bodies[b].state.mass, penetration=i.geom.penetrationDepth)


def case_pair_override(p):
    """Two materials; the Ip2 gets a MatchMaker for one pair and falls back to min otherwise."""
    from yade.wrapper import MatchMaker
    scene()
    m1, m2 = material(restitution=0.8, static_friction=0.4), material(restitution=0.6, static_friction=0.2)
    O.materials.append(m1)
    O.materials.append(m2)
    loop = [e for e in O.engines if e.__class__.__name__.endswith("InteractionLoop")][0]
    ip2 = loop.physDispatcher.functors[0]
    ip2.restitution = MatchMaker(matches=[(m1.id, m2.id, p["e12"])], algo="min")
    ip2.cohesionEnergyDensity = MatchMaker(matches=[(m1.id, m2.id, p["k12"])], algo="min")
    ids = [O.bodies.append(utils.sphere((x, 0, 0), R, material=m)) for x, m in ((0, m1), (2 * R - 1e-6, m2), (4 * R - 2e-6, m2))]
    O.dt = 1e-9
    O.step()
    out = {}
    for i in O.interactions:
        pair = "12" if {i.id1, i.id2} == {ids[0], ids[1]} else "22"
        out[pair] = dict(restitution=i.phys.restitution, mu=i.phys.tangensOfFrictionAngle, k=i.phys.cohesionEnergyDensity)
    return out


def case_paper_material(p):
    m = materials.paper_material()
    return dict(young=m.young, poisson=m.poisson, density=m.density, mu=math.tan(m.frictionAngle), e=m.restitution,
                mu_r=m.rollingFriction, k=m.cohesionEnergyDensity, shear=m.shear, t_r=m.rayleighTime(R),
                low=materials.paper_material(1500.0).cohesionEnergyDensity)


def case_restitution(p):
    """Head-on impact without gravity; e = separation speed / approach speed."""
    scene()
    mat = material(restitution=p["e"], cohesion=0.0, static_friction=0.0, rolling_friction=0.0)
    O.materials.append(mat)
    a = O.bodies.append(utils.sphere((0, 0, 0), R, material=mat))
    b = O.bodies.append(utils.sphere((2 * R + 1e-5, 0, 0), R, material=mat))
    O.bodies[a].state.vel = (p["v"] / 2, 0, 0)
    O.bodies[b].state.vel = (-p["v"] / 2, 0, 0)
    O.dt = p["dt_fraction"] * mat.rayleighTime(R)
    touched = False
    for _ in range(200000):
        O.step()
        real = any(i.isReal for i in O.interactions)
        touched = touched or real
        if touched and not real:
            break
    rel = O.bodies[b].state.vel[0] - O.bodies[a].state.vel[0]
    return dict(e=rel / p["v"], touched=touched, dt=O.dt)


def _track(every, fn):
    out = []
    O.engines = O.engines + [PyRunner(iterPeriod=every, command="_track_fn()")]
    import builtins
    builtins._track_fn = lambda: out.append(fn())
    return out


def case_plane_motion(p):
    """A sphere on one large facet under gravity tilted by theta (an incline), optionally given an
    initial rolling velocity; returns the time series of position, velocity and spin."""
    th = math.radians(p["theta_deg"])
    g = 9.81
    scene(gravity=(g * math.sin(th), 0, -g * math.cos(th)))
    mat = material(static_friction=p["mu_s"], rolling_friction=p["mu_r"], cohesion=0.0, restitution=0.5)
    O.materials.append(mat)
    big_facet(mat)
    # Start at the static overlap so the sphere does not bounce: K d^3/2 = m g cos(theta).
    b = O.bodies.append(utils.sphere((0, 0, R), R, material=mat))
    s = O.bodies[b].state
    E = mat.young / (1 - mat.poisson ** 2)
    K = 4 / 3 * E * math.sqrt(R)
    d0 = (s.mass * g * math.cos(th) / K) ** (2 / 3)
    s.pos = (0, 0, R - d0)
    s.vel = (p["v0"], 0, 0)
    s.angVel = (0, p["v0"] / R, 0)
    O.dt = 0.1 * mat.rayleighTime(R)
    series = _track(p.get("every", 20), lambda: (O.time, s.pos[0], s.vel[0], s.angVel[1], s.pos[2]))
    O.run(int(p["duration"] / O.dt), True)
    return dict(t=[r[0] for r in series], x=[r[1] for r in series], v=[r[2] for r in series],
                w=[r[3] for r in series], z=[r[4] for r in series], radius=R, d0=d0)


def case_cohesive_pair(p):
    """Two weightless cohesive spheres touching at rest; they settle at the equilibrium overlap."""
    scene(area_law=p["area_law"])
    mat = material(cohesion=p["k"], restitution=0.3, static_friction=0.5, rolling_friction=0.0)
    O.materials.append(mat)
    a = O.bodies.append(utils.sphere((0, 0, 0), R, material=mat))
    b = O.bodies.append(utils.sphere((2 * R - 1e-7, 0, 0), R, material=mat))
    O.dt = 0.1 * mat.rayleighTime(R)
    O.run(int(p["duration"] / O.dt), True)
    i = only_interaction()
    return dict(delta=i.geom.penetrationDepth, K=i.phys.K, force=i.phys.normalForce[0],
                speed=abs(O.bodies[b].state.vel[0] - O.bodies[a].state.vel[0]))


def case_pull_off(p):
    """Quasi-static separation: sphere 2 is pulled away at a small constant speed from sphere 1
    (dynamic but blocked) or from a facet; report the most attractive normal force seen."""
    scene(area_law=p["area_law"])
    mat = material(cohesion=p["k"], restitution=0.5, static_friction=0.5, rolling_friction=0.0)
    O.materials.append(mat)
    if p["partner"] == "sphere":
        a = O.bodies.append(utils.sphere((0, 0, 0), R, material=mat))
        O.bodies[a].state.blockedDOFs = "xyz"  # all six would make it non-dynamic (m* = 0)
        b = O.bodies.append(utils.sphere((2 * R - p["delta0"], 0, 0), R, material=mat, fixed=True))
        O.bodies[b].dynamic = False
        O.bodies[b].state.vel = (p["v"], 0, 0)
        axis = 0
    else:
        big_facet(mat)
        b = O.bodies.append(utils.sphere((0, 0, R - p["delta0"]), R, material=mat))
        O.bodies[b].state.blockedDOFs = "xyz"
        O.bodies[b].state.vel = (0, 0, p["v"])  # blocked DOFs keep this velocity
        axis = 2
    O.dt = 0.1 * mat.rayleighTime(R)
    series = _track(1, lambda: [(i.phys.normalForce[axis], i.geom.penetrationDepth) for i in O.interactions if i.isReal])
    O.run(int(1.2 * p["delta0"] / p["v"] / O.dt), True)
    forces = [f for row in series for f in row]
    fmin, dmin = min(forces)
    i_final = [i for i in O.interactions if i.isReal]
    return dict(fmin=fmin, delta_at_min=dmin, separated=not i_final, steps=len(series))


def case_ceiling(p):
    """A sphere hanging under a cohesive facet ceiling: stays if pull-off exceeds its weight."""
    scene(gravity=(0, 0, -9.81))
    mat = material(cohesion=p["k"], restitution=0.5, static_friction=0.5, rolling_friction=0.0)
    O.materials.append(mat)
    big_facet(mat, z=0.0, down=True)
    b = O.bodies.append(utils.sphere((0, 0, -(R - p["delta0"])), R, material=mat))
    O.dt = 0.1 * mat.rayleighTime(R)
    O.run(int(p["duration"] / O.dt), True)
    return dict(z=O.bodies[b].state.pos[2], contacts=sum(1 for i in O.interactions if i.isReal),
                weight=O.bodies[b].state.mass * 9.81)


def case_energy(p):
    """One contact with energy tracing on; report the ledger at the start and the end.
    mode 'normal': head-on pair, e < 1, no friction, no gravity (damping only);
    'cohesion': a weightless touching pair, e = 1 (undamped oscillation in the cohesive well);
    'friction': a sphere launched sliding on a facet (friction, until it rolls);
    'rolling': a sphere rolling on a facet with rolling friction, until it stops;
    'cohesive_rolling': a spinning sphere thrown at a cohesive facet (k = 4500 J/m^3, e = 0.5,
    mu_s = 0.3, mu_r = 0.05): impact, sticking, sliding and rolling to rest."""
    mode = p["mode"]
    g = 0.0 if mode in ("normal", "cohesion") else 9.81
    scene(gravity=(0, 0, -g))
    e = {"normal": 0.5, "cohesion": 1.0}.get(mode, 0.5)
    mu_s = p.get("mu_s", 0.0 if mode in ("normal", "cohesion") else 0.3)
    mu_r = p.get("mu_r", 0.05 if mode in ("rolling", "cohesive_rolling") else 0.0)
    k = p.get("k", 4500.0 if mode in ("cohesion", "cohesive_rolling") else 0.0)
    mat = material(restitution=e, static_friction=mu_s, rolling_friction=mu_r, cohesion=k)
    O.materials.append(mat)
    if mode in ("normal", "cohesion"):
        a = O.bodies.append(utils.sphere((0, 0, 0), R, material=mat))
        b = O.bodies.append(utils.sphere((2 * R - (1e-6 if mode == "cohesion" else -1e-5), 0, 0), R, material=mat))
        if mode == "normal":
            O.bodies[a].state.vel, O.bodies[b].state.vel = (0.25, 0, 0), (-0.25, 0, 0)
        moving = [a, b]
    elif mode == "cohesive_rolling":
        big_facet(mat)
        b = O.bodies.append(utils.sphere((0, 0, R + 1e-4), R, material=mat))
        s = O.bodies[b].state
        s.vel = (0.1, 0, -0.2)
        s.angVel = tuple(p.get("angVel", (0, 10.0, 3.0)))
        moving = [b]
    else:
        big_facet(mat)
        b = O.bodies.append(utils.sphere((0, 0, R), R, material=mat))
        s = O.bodies[b].state
        K = 4 / 3 * mat.young / (1 - mat.poisson ** 2) / 2 * math.sqrt(R)
        s.pos = (0, 0, R - (s.mass * g / K) ** (2 / 3))
        s.vel = (0.1, 0, 0)
        s.angVel = (0, 0.1 / R, 0) if mode == "rolling" else (0, 0, 0)
        moving = [b]
    O.trackEnergy = True
    O.dt = p.get("dt_fraction", 0.02) * mat.rayleighTime(R)

    prev = {}

    gvec = Vector3(0, 0, -g)

    def ledger():
        # Leapfrog: after step n the velocities are at n + 1/2, the positions at n + 1 and the
        # potentials were taken at n. Two conventions:
        # - on step (kinetic_exact): kinetic energy at the mean of the half-step velocities around
        #   n, with gravWork (gravity's potential at x_n); its fluctuation is second order in dt
        #   (for the conservation of an undamped oscillation);
        # - half step (kinetic_half, grav_half): kinetic energy at n + 1/2 and gravity's potential
        #   at the mid-point of the step, (x_n + x_n+1)/2. Its change is exactly the sum of every
        #   force's work at the step-mean velocity, the form the law books its dissipation in: the
        #   ledger to close (for a run from flight to rest, where the two agree).
        kin = kin_half = grav_half = 0.0
        for i in moving:
            st = O.bodies[i].state
            v0, w0 = prev.get(i, (st.vel, st.angVel))
            v, w = (v0 + st.vel) / 2, (w0 + st.angVel) / 2
            kin += 0.5 * st.mass * v.squaredNorm() + 0.5 * sum(st.inertia[j] * w[j] ** 2 for j in range(3))
            kin_half += scene_kinetic(st)
            grav_half -= 0.5 * st.mass * gvec.dot(st.vel) * O.dt
            prev[i] = (Vector3(st.vel), Vector3(st.angVel))
        terms = {k_: O.energy[k_] for k_ in O.energy.keys()}
        grav_half += terms.get("gravWork", 0.0)
        return dict(kinetic_exact=kin, kinetic_half=kin_half, grav_half=grav_half, z=O.bodies[b].state.pos[2], **terms)

    O.step()
    ledger()  # the first call only records the half-step velocities the on-step mean needs
    O.step()
    first = ledger()
    # the ledger every `series_every` steps (0: only the first and the last, for long runs)
    every = int(p.get("series_every", 1))
    series = _track(every, lambda: ledger()) if every > 0 else []
    O.run(int(p["duration"] / O.dt) - 1, True)
    if every == 0:
        ledger()  # the half-step velocities the last record's on-step mean needs
    O.step()
    return dict(first=first, last=ledger(), series=series, mass=O.bodies[b].state.mass)


def case_bad_input(p):
    """Try to build the objects named in p and report the error messages."""
    from yade.wrapper import Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin
    out = {}
    for name, kw in p["materials"].items():
        try:
            CohHertzMindlinMat(**kw)
            out[name] = None
        except Exception as exc:  # noqa: BLE001 (the message is what is tested)
            out[name] = f"{type(exc).__name__}: {exc}"
    for name, kw in p["laws"].items():
        try:
            Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin(**kw)
            out[name] = None
        except Exception as exc:  # noqa: BLE001
            out[name] = f"{type(exc).__name__}: {exc}"
    return out


def case_late_bad_material(p):
    """Corrupt a material after construction; the first step must stop with a clear message."""
    scene()
    mat = material()
    O.materials.append(mat)
    O.bodies.append(utils.sphere((0, 0, 0), R, material=mat))
    O.bodies.append(utils.sphere((2 * R - 1e-5, 0, 0), R, material=mat))
    setattr(mat, p["attr"], p["value"])
    O.dt = 1e-6
    O.step()
    return dict(stepped=True)


def case_docs(p):
    """Docstrings of every attribute of our classes, as help() shows them."""
    import yade.wrapper as w
    out = {}
    for cls in p["classes"]:
        c = getattr(w, cls)
        own = [k for k in c().dict().keys()]
        base = set(getattr(w, p["bases"][cls])().dict().keys())
        out[cls] = {k: getattr(c, k).__doc__ for k in own if k not in base}
    return out


def case_spin_down(p):
    """A sphere held at a fixed overlap (translation blocked, no gravity, mu_s = 0 so no
    tangential force) against a big facet or a fixed sphere, spinning about an axis in the
    tangent plane: rolling friction alone slows the spin. Reports the spin's time series."""
    scene(rollingModel=p["model"])
    mat = material(static_friction=0.0, rolling_friction=p["mu_r"], cohesion=0.0, restitution=0.5)
    O.materials.append(mat)
    d = p["delta"]
    if p["partner"] == "facet":
        big_facet(mat)
    else:
        O.bodies.append(utils.sphere((0, 0, -R), R, material=mat, fixed=True))
    b = O.bodies.append(utils.sphere((0, 0, R - d), R, material=mat))
    s = O.bodies[b].state
    s.blockedDOFs = "xyz"
    s.angVel = (0, p["w0"], 0)
    if p.get("partner_spin"):  # the partner sphere turns too (kinematic), about the same axis
        O.bodies[0].state.angVel = (0, p["partner_spin"], 0)
    O.dt = 0.1 * mat.rayleighTime(R)
    series = _track(1, lambda: (O.time, s.angVel[1], s.angVel[0], s.angVel[2]))
    O.run(int(p["duration"] / O.dt), True)
    i = only_interaction()
    return dict(t=[r[0] for r in series], w=[r[1] for r in series], wx=[r[2] for r in series],
                wz=[r[3] for r in series], inertia=s.inertia[1], fn=i.phys.elasticForce,
                penetration=i.geom.penetrationDepth, dt=O.dt)


def case_roll_with_spectators(p):
    """A sphere rolling on a big facet between two rows of fixed spheres that it never touches
    (a gap of 2 mm beside its path): with verletDist 0.5 d (3.5 mm) they are its potential
    interactions, with 0.05 d they are not. Reports the rolling sphere's trajectory."""
    g = 9.81
    scene(gravity=(0, 0, -g), rollingModel=p["model"])
    O.engines[1].verletDist = p["verlet_dist"]
    mat = material(static_friction=0.5, rolling_friction=0.05, cohesion=0.0, restitution=0.5)
    O.materials.append(mat)
    big_facet(mat)
    b = O.bodies.append(utils.sphere((0, 0, R), R, material=mat))
    for j in range(12):
        for side in (-1, 1):
            O.bodies.append(utils.sphere((j * 2.2 * R, side * (2 * R + 0.002), R), R, material=mat, fixed=True))
    s = O.bodies[b].state
    K = 4 / 3 * mat.young / (1 - mat.poisson ** 2) / 2 * math.sqrt(R)
    s.pos = (0, 0, R - (s.mass * g / K) ** (2 / 3))
    s.vel = (0.05, 0, 0)
    s.angVel = (0, 0.05 / R, 0)
    O.dt = 0.1 * mat.rayleighTime(R)
    series = _track(10, lambda: (O.time, s.pos[0], s.vel[0], s.angVel[1]))
    potential = []
    O.engines = O.engines + [PyRunner(iterPeriod=50, command="_count()")]
    import builtins
    builtins._count = lambda: potential.append(sum(1 for i in O.interactions.all(onlyReal=False) if b in (i.id1, i.id2) and not i.isReal))
    O.run(int(p["duration"] / O.dt), True)
    return dict(t=[r[0] for r in series], x=[r[1] for r in series], v=[r[2] for r in series],
                w=[r[3] for r in series], potential=max(potential))


def _floor(mat, layout, z=0.0):
    """A flat floor of facets whose seams meet under the origin: 'big' (one triangle, no seam
    near the origin), 'quad' (a square split by its diagonal, which passes through the origin)
    or 'fan' (six triangles around a vertex at the origin)."""
    L = 0.05
    if layout == "big":
        tris = [[(-1, -1, z), (2, -1, z), (-1, 2, z)]]
    elif layout == "quad":
        a, b, c, d = (-L, -L, z), (L, -L, z), (L, L, z), (-L, L, z)
        tris = [[a, b, c], [a, c, d]]
    elif layout == "fan":
        ring = [(L * math.cos(k * math.pi / 3), L * math.sin(k * math.pi / 3), z) for k in range(6)]
        tris = [[(0, 0, z), ring[k], ring[(k + 1) % 6]] for k in range(6)]
    else:
        raise ValueError(layout)
    return [O.bodies.append(utils.facet(t, material=mat, fixed=True)) for t in tris]


def case_seam_force(p):
    """A sphere held at overlap delta above a point of a floor (translation blocked, no gravity):
    one step; the total force on it and the contacts that carry it. ``where``: 'interior' (of a
    triangle), 'seam' (the origin: the quad's diagonal or the fan's centre vertex), or 'edge'
    (a convex edge: a second facet folded down at x = 0.02, the sphere beyond it)."""
    scene(facetPatches=p.get("patches", True))
    mat = material(cohesion=p["k"], restitution=0.5, static_friction=0.5, rolling_friction=0.0)
    O.materials.append(mat)
    d = p["delta"]
    if p["where"] == "edge":
        x0 = 0.02
        O.bodies.append(utils.facet([(-0.05, -0.05, 0), (x0, -0.05, 0), (x0, 0.05, 0)], material=mat, fixed=True))
        O.bodies.append(utils.facet([(-0.05, -0.05, 0), (x0, 0.05, 0), (-0.05, 0.05, 0)], material=mat, fixed=True))
        O.bodies.append(utils.facet([(x0, -0.05, 0), (x0, -0.05, -0.05), (x0, 0.05, 0)], material=mat, fixed=True))
        O.bodies.append(utils.facet([(x0, 0.05, 0), (x0, -0.05, -0.05), (x0, 0.05, -0.05)], material=mat, fixed=True))
        # Beyond the edge at 45 degrees: the closest point of the solid is the edge itself.
        h = (R - d) / math.sqrt(2)
        centre = (x0 + h, 0.0, h)
    else:
        _floor(mat, p["layout"])
        centre = (0.011, 0.004, R - d) if p["where"] == "interior" else (0.0, 0.0, R - d)
    b = O.bodies.append(utils.sphere(centre, R, material=mat))
    O.bodies[b].state.blockedDOFs = "xyz"
    O.dt = 1e-9
    O.step()
    real = [i for i in O.interactions if i.isReal]
    return dict(force=list(O.forces.f(b)), contacts=len(real), owners=sum(1 for i in real if i.phys.patchOwner),
                depths=[i.geom.penetrationDepth for i in real if i.phys.patchOwner])


def case_seam_pull_off(p):
    """Quasi-static pull-off of a sphere from the seam of a floor (see case_pull_off)."""
    scene(area_law="EdemV1", facetPatches=p.get("patches", True))
    mat = material(cohesion=p["k"], restitution=0.5, static_friction=0.5, rolling_friction=0.0)
    O.materials.append(mat)
    _floor(mat, p["layout"])
    b = O.bodies.append(utils.sphere((0, 0, R - p["delta0"]), R, material=mat))
    O.bodies[b].state.blockedDOFs = "xyz"
    O.bodies[b].state.vel = (0, 0, p["v"])
    O.dt = 0.1 * mat.rayleighTime(R)
    fz = []
    O.engines = O.engines + [PyRunner(iterPeriod=1, command="_fz()")]
    import builtins
    builtins._fz = lambda: fz.append(O.forces.f(b)[2])
    O.run(int(1.2 * p["delta0"] / p["v"] / O.dt), True)
    return dict(fmin=min(fz))


def case_resting_bed(p):
    """A few hundred cohesive spheres settled on a seamed facet floor (quads split by their
    diagonals) inside four walls, at dt = dt_fraction T_R, energy tracing on. Reports the
    kinetic energy per particle after settling and the rolling torques' work while at rest."""
    from yade import pack
    g = 9.81
    scene(gravity=(0, 0, -g), rollingModel=p["model"])
    O.engines[1].verletDist = p.get("verlet_dist", 0.2 * R)
    mat = material(cohesion=p["k"], restitution=0.5, static_friction=0.5, rolling_friction=p.get("mu_r", 0.01))
    O.materials.append(mat)
    side, n_q = 24 * R, 4
    h = side / n_q
    for i in range(n_q):
        for j in range(n_q):
            a, b, c, d = (i * h, j * h, 0), ((i + 1) * h, j * h, 0), ((i + 1) * h, (j + 1) * h, 0), (i * h, (j + 1) * h, 0)
            O.bodies.append(utils.facet([a, b, c], material=mat, fixed=True))
            O.bodies.append(utils.facet([a, c, d], material=mat, fixed=True))
    for axis, pos in ((0, 0.0), (0, side), (1, 0.0), (1, side)):
        O.bodies.append(utils.wall(pos, axis=axis, material=mat))
    sp = pack.SpherePack()
    sp.makeCloud((R, R, R), (side - R, side - R, 30 * R), rMean=R, rRelFuzz=0, num=p["n"], seed=p.get("seed", 1))
    ids = [O.bodies.append(utils.sphere(c, R, material=mat)) for c, _ in sp]
    O.dt = p["dt_fraction"] * mat.rayleighTime(R)
    O.run(int(p["settle"] / O.dt), True)
    O.trackEnergy = True
    O.run(int(p["rest"] / O.dt), True)
    rolling0 = O.energy["rollingDissip"] if "rollingDissip" in O.energy.keys() else 0.0
    ke = []
    O.engines = O.engines + [PyRunner(iterPeriod=max(1, int(0.01 / O.dt)), command="_ke()")]
    import builtins
    builtins._ke = lambda: ke.append(sum(scene_kinetic(O.bodies[i].state) for i in ids) / len(ids))
    O.run(int(p["window"] / O.dt), True)
    rolling1 = O.energy["rollingDissip"] if "rollingDissip" in O.energy.keys() else 0.0
    return dict(n=len(ids), ke_mean=sum(ke) / len(ke), ke_max=max(ke), ke_last=ke[-1],
                rolling_work=-(rolling1 - rolling0), mass=O.bodies[ids[0]].state.mass, dt=O.dt)


def case_unequal_pair(p):
    """Two spheres of radii R1 != R2 at a prescribed overlap, one 1 ns step; the law's forces."""
    scene(area_law=p["area_law"])
    mat = material(cohesion=p["k"], restitution=p["e"])
    O.materials.append(mat)
    r1, r2, d = p["r1"], p["r2"], p["delta"]
    a = O.bodies.append(utils.sphere((0, 0, 0), r1, material=mat))
    b = O.bodies.append(utils.sphere((r1 + r2 - d, 0, 0), r2, material=mat))
    O.dt = 1e-9
    O.step()
    i = only_interaction()
    ph = i.phys
    return dict(elastic=ph.elasticForce, cohesion=ph.cohesionForce, Rstar=ph.Rstar, mstar=ph.mstar,
                penetration=i.geom.penetrationDepth, m1=O.bodies[a].state.mass, m2=O.bodies[b].state.mass,
                fn=i.phys.normalForce.dot(i.geom.normal))


if __name__ == "__main__":
    from drummix.recorder import atomic_write_json
    atomic_write_json(sys.argv[2], globals()["case_" + sys.argv[1]](json.loads(sys.argv[3] if len(sys.argv) > 3 else "{}")))
