# A saved drum scene as the inputs LIGGGHTS needs to take up the same instant, for
# bench/count_vs_liggghts.py (run by bin/yade: `bin/yade -n -j 1 -x bench/export_scene.py STATE OUT`).
# Writes OUT/scene.npz (every sphere's radius, position, velocity and spin), OUT/scene.json (the
# time, time step, materials, rolling model, rotation speed and drum size) and OUT/drum.stl
# (ASCII: every facet where it is at that instant, so the baffles stand where they stood).
# Refuses a scene the deck cannot express (not periodic, several materials, no steady rotation
# about +y), naming what it found.
import json
import math
import sys
from pathlib import Path

import numpy as np
from yade import O

state, out = sys.argv[1], Path(sys.argv[2])
O.load(state)
out.mkdir(parents=True, exist_ok=True)
spheres = [b for b in O.bodies if b and type(b.shape).__name__ == "Sphere"]
facets = [b for b in O.bodies if b and type(b.shape).__name__ == "Facet"]
if not spheres or not facets:
    raise SystemExit(f"export_scene.py: {state}: {len(spheres)} spheres and {len(facets)} facets (needs both)")
drives = [e for e in O.engines if type(e).__name__ == "DrumRotationEngine"]
if len(drives) != 1 or tuple(drives[0].axis) != (0, 1, 0) or drives[0].rampTime > 0 and O.time - drives[0].startTime < drives[0].rampTime:
    raise SystemExit("export_scene.py: needs one DrumRotationEngine about +y at its full speed")
# LIGGGHTS' drum frame has the axis through x = z = 0; YADE's periodic cell starts at the origin,
# the drum about its centre.
shift = drives[0].center
shift = shift - shift.dot(drives[0].axis) * drives[0].axis


def drum_frame(v):
    return v - shift


cols = {k: [] for k in ("radius", "x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz")}
for b in spheres:
    s = b.state
    for k, v in zip(cols, (b.shape.radius, *drum_frame(s.pos), *s.vel, *s.angVel)):
        cols[k].append(v)


def material(m):
    """A CohHertzMindlinMat's values as drummix.presets.ParticleMaterial's fields."""
    if type(m).__name__ != "CohHertzMindlinMat":
        raise SystemExit(f"export_scene.py: material {type(m).__name__} (the LIGGGHTS deck needs CohHertzMindlinMat)")
    return dict(shear_modulus=m.young / (2 * (1 + m.poisson)), poisson=m.poisson, density=m.density,
                restitution=m.restitution, static_friction=math.tan(m.frictionAngle), rolling_friction=m.rollingFriction,
                cohesion=m.cohesionEnergyDensity)


if not O.periodic:
    raise SystemExit("export_scene.py: the scene is not periodic (the LIGGGHTS deck is the periodic drum)")
particle = material(spheres[0].material)
wall = material(facets[0].material)
if any(material(b.material) != particle for b in spheres) or any(material(b.material) != wall for b in facets):
    raise SystemExit("export_scene.py: more than one sphere or facet material (the LIGGGHTS deck has one of each)")
laws = [f for e in O.engines if type(e).__name__.endswith("InteractionLoop") for f in e.lawDispatcher.functors]
rolling = [f.rollingModel for f in laws if hasattr(f, "rollingModel")]
colliders = [e for e in O.engines if hasattr(e, "verletDist")]
if len(colliders) != 1:
    raise SystemExit(f"export_scene.py: {len(colliders)} colliders with a verletDist (needs one)")
verlet = colliders[0].verletDist  # < 0: that fraction of the smallest radius (YADE's convention)
verlet = -verlet * min(cols["radius"]) if verlet < 0 else verlet
corners = [drum_frame(b.state.pos + b.state.ori * w) for b in facets for w in b.shape.vertices]
radius = max(math.hypot(v[0], v[2]) for v in corners)
meta = dict(state=state, time=O.time, dt=O.dt, spheres=len(spheres), facets=len(facets), particle=particle, wall=wall,
            rolling_model=rolling[0] if rolling else None, rpm=drives[0].rpm, drum_length=O.cell.hSize[1, 1],
            drum_radius=radius, drum_centre=list(shift), verlet_dist=verlet, interactions=sum(1 for i in O.interactions if i.isReal))
np.savez(out / "scene.npz", **{k: np.array(v) for k, v in cols.items()})
lines = ["solid drum"]
for b in facets:
    p, q = b.state.pos, b.state.ori
    v = [drum_frame(p + q * w) for w in b.shape.vertices]
    n = (v[1] - v[0]).cross(v[2] - v[0])
    n = n / n.norm()
    lines += [f"facet normal {n[0]:.17g} {n[1]:.17g} {n[2]:.17g}", "outer loop"]
    lines += [f"vertex {w[0]:.17g} {w[1]:.17g} {w[2]:.17g}" for w in v]
    lines += ["endloop", "endfacet"]
lines.append("endsolid drum")
(out / "drum.stl").write_text("\n".join(lines) + "\n")
(out / "scene.json").write_text(json.dumps(meta, indent=1) + "\n")
print(json.dumps(meta), flush=True)
