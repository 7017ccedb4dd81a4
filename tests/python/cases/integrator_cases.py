"""LeanNewtonIntegrator against NewtonIntegrator on one saved state; run as
``bin/yade -n -x integrator_cases.py CASE OUT.json '{"param": value}'``."""
import json
import os
import sys
import tempfile

from yade import O
from yade.wrapper import LeanNewtonIntegrator, NewtonIntegrator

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
                     settle=False)
    scene.start_rotation(ds)
    O.run(p.get("warm", 100), True)
    if p.get("blocked"):  # some particles with blocked DOFs, one spun up
        for b in list(O.bodies)[-5:]:
            b.state.blockedDOFs = p["blocked"]
            b.state.angVel = (3.0, -2.0, 1.0)
    if p.get("aspherical"):
        O.bodies[len(O.bodies) - 1].aspherical = True
    O.trackEnergy = p.get("trackEnergy", False)
    path = os.path.join(tempfile.mkdtemp(), "state.yade.bz2")
    O.save(path)
    out = {}
    for name, cls in (("newton", NewtonIntegrator), ("lean", LeanNewtonIntegrator)):
        O.load(path)
        eng = scene.swap_integrator(cls, **p.get("attrs", {}))
        collider = next(e for e in O.engines if e.__class__.__name__ == "InsertionSortCollider")
        runs0 = collider.numAction
        O.run(p.get("steps", 200), True)
        out[name] = dict(bodies=bodies(), collider_runs=collider.numAction - runs0, maxVelocitySq=eng.maxVelocitySq,
                         lean_steps=getattr(eng, "leanSteps", None), full_steps=getattr(eng, "fullSteps", None),
                         quiet_steps=getattr(eng, "quietSteps", None),
                         energy={k: O.energy[k] for k in O.energy.keys()})
    return out


if __name__ == "__main__":
    from drummix.recorder import atomic_write_json
    atomic_write_json(sys.argv[2], globals()["case_" + sys.argv[1]](json.loads(sys.argv[3] if len(sys.argv) > 3 else "{}")))
