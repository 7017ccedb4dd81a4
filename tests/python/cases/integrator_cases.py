"""LeanNewtonIntegrator against NewtonIntegrator on one saved state; run as
``bin/yade -n -x integrator_cases.py CASE OUT.json '{"param": value}'``."""
import json
import os
import sys
import tempfile

from yade import Matrix3, O, Quaternion
from yade.wrapper import LeanNewtonIntegrator, NewtonIntegrator, State

from drummix import scene
from drummix.presets import paper_preset

def bodies():
    return [[b.id, *b.state.pos, *b.state.vel, *b.state.angVel, *b.state.ori] for b in O.bodies]


def case_compare(p):
    """From one state (a tiny periodic drum after a warm-up, optionally changed by p), run
    p["steps"] with NewtonIntegrator and with LeanNewtonIntegrator (attributes p["attrs"]);
    return both runs' bodies, collider runs and the lean engine's step counters."""
    # The paper preset shrunk (as in verlet_cases): the loose cloud falls into the turning drum.
    ds = scene.build(paper_preset(4500.0).with_overrides(drum_radius=0.07, drum_length=0.035, n_particles=p.get("n", 200)),
                     settle=False, collider=p.get("collider", "grid"))
    scene.start_rotation(ds)
    O.run(p.get("warm", 100), True)
    if p.get("blocked"):  # some particles with blocked DOFs, one spun up
        for b in list(O.bodies)[-5:]:
            b.state.blockedDOFs = p["blocked"]
            b.state.angVel = (3.0, -2.0, 1.0)
    if p.get("aspherical"):
        O.bodies[len(O.bodies) - 1].aspherical = True
    if p.get("velGrad"):  # the periodic cell deforming: the homogeneous-deformation terms are not zeros
        O.cell.velGrad = Matrix3(*p["velGrad"])
    O.trackEnergy = p.get("trackEnergy", False)
    path = os.path.join(tempfile.mkdtemp(), "state.yade.bz2")
    O.save(path)
    out = {}
    for name, cls in (("newton", NewtonIntegrator), ("lean", LeanNewtonIntegrator)):
        O.load(path)
        eng = scene.swap_integrator(cls, **p.get("attrs", {}))
        collider = next(e for e in O.engines if e.__class__.__name__ in scene.COLLIDER_CLASSES.values())
        runs0 = collider.numAction
        O.run(p.get("steps", 200), True)
        out[name] = dict(bodies=bodies(), collider_runs=collider.numAction - runs0, maxVelocitySq=eng.maxVelocitySq,
                         lean_steps=getattr(eng, "leanSteps", None), full_steps=getattr(eng, "fullSteps", None),
                         quiet_steps=getattr(eng, "quietSteps", None),
                         energy={k: O.energy[k] for k in O.energy.keys()})
    return out


def plain(v):
    """Attribute values as JSON: vectors, quaternions and tuples of them as (nested) lists."""
    return v if isinstance(v, (str, int, float, bool)) else [plain(x) for x in v]


def state_attrs(s):
    return {k: plain(v) for k, v in s.dict().items()}


def case_states(p):
    """The bodies' States moved into one block (LeanNewtonIntegrator.compactStates): a tiny drum
    as built, with States made in Python (p["python_states"]: held through their Python objects)
    or loaded from a file (p["load"]), run with O.run or, p["step"], O.step. A sphere with all DOFs blocked carries
    unusual values in every attribute; one State is held from Python during the run; p["off"]
    turns compaction off. Returns the held State's view against its body's, the marked sphere's
    attributes before and after, the counters and the bodies."""
    ds = scene.build(paper_preset(4500.0).with_overrides(drum_radius=0.07, drum_length=0.035, n_particles=120), settle=False)
    scene.start_rotation(ds)
    O.run(20, True)
    marked, heldId = O.bodies[ds.particle_ids[0]], ds.particle_ids[-1]
    s = marked.state
    s.blockedDOFs, s.vel, s.angVel, s.ori = "xyzXYZ", (0, 0, 0), (0, 0, 0), Quaternion(1, 0, 0, 0)
    s.angMom, s.refPos, s.refOri = (1.5, -2.5, 3.5), (0.125, 0.25, -0.5), Quaternion(0.6, 0.0, 0.8, 0.0)
    s.isDamped, s.densityScaling, s.mass, s.inertia = False, 2.5, 1.25e-3, (1e-7, 2e-7, 3e-7)
    del s
    if p.get("python_states"):  # States made in Python: each body holds its State's Python object
        for b in O.bodies:
            fresh = State()
            fresh.updateAttrs(b.state.dict())
            b.state = fresh
        del fresh
    if p.get("load"):
        path = os.path.join(tempfile.mkdtemp(), "state.yade.bz2")
        O.save(path)
        O.load(path)
        marked = O.bodies[marked.id]
    eng = scene.swap_integrator(LeanNewtonIntegrator)
    eng.compactStates = not p.get("off", False)
    before = state_attrs(marked.state)
    held = O.bodies[heldId].state
    heldPos0 = list(held.pos)
    if p.get("step"):
        for _ in range(30):
            O.step()
    else:
        O.run(30, True)
    body = O.bodies[heldId].state
    return dict(before=before, after=state_attrs(O.bodies[marked.id].state), compactions=eng.nStateCompactions,
                moved=eng.movedStates, n_bodies=len(O.bodies), held_pos=list(held.pos), body_pos=list(body.pos),
                held_pos0=heldPos0, same_object=held is body, bodies=bodies())


if __name__ == "__main__":
    from drummix.recorder import atomic_write_json
    atomic_write_json(sys.argv[2], globals()["case_" + sys.argv[1]](json.loads(sys.argv[3] if len(sys.argv) > 3 else "{}")))
