"""Tiny drum scenes for the drum tests; run as
``bin/yade -n -x drum_cases.py CASE OUT.json '{"param": value}'``."""
import json
import math
import sys

import numpy as np
from yade import O, utils
from yade.wrapper import DrumRotationEngine, ForceResetter, NewtonIntegrator

from drummix import scene
from drummix.geometry import DrumGeometry, drum_mesh
from drummix.presets import DrumPreset, ParticleMaterial


def facet_vertices(i):
    b = O.bodies[i]
    return [b.state.pos + b.state.ori * v for v in b.shape.vertices]


def case_kinematics(p):
    """A bare facet drum turned for one revolution (ramp included). A PyRunner right after the
    engine (before Newton moves anything) checks every 7th facet's vertex velocities against
    omega x r and, at the time of one full revolution, the pose against the start."""
    import builtins
    from yade.wrapper import PyRunner
    O.reset()
    g = DrumGeometry(radius=0.2, length=0.06, baffle_count=4, baffle_ratio=0.5, center_x=0.3, center_z=0.3)
    ids = [O.bodies.append(utils.facet([tuple(v) for v in t], fixed=True)) for t in drum_mesh(g).triangles]
    center = np.array([0.3, 0.0, 0.3])
    eng = DrumRotationEngine(ids=ids, rpm=p["rpm"], center=tuple(center), axis=(0, 1, 0), rampTime=p["ramp"])
    O.dt = p["dt"]
    t_rev = 60.0 / p["rpm"] + p["ramp"] / 2  # time of one full revolution
    n = int(round(t_rev / O.dt))
    out = dict(worst_velocity_error=0.0, max_speed=0.0)
    start = [np.array(facet_vertices(i)) for i in ids]

    def check():
        if O.iter % 25 and O.iter != n:
            return
        w = np.array([0.0, eng.omega, 0.0])
        for i in ids[::7]:
            b = O.bodies[i]
            for v in facet_vertices(i):
                vv = np.array(b.state.vel + b.state.angVel.cross(v - b.state.pos))
                out["worst_velocity_error"] = max(out["worst_velocity_error"], float(np.linalg.norm(vv - np.cross(w, np.array(v) - center))))
                out["max_speed"] = max(out["max_speed"], float(np.linalg.norm(vv)))
        if O.iter == n:
            out["pose_error"] = max(float(np.abs(np.array(facet_vertices(i)) - s0).max()) for i, s0 in zip(ids, start))
            out["revolutions"] = eng.revolutions

    builtins._kin_check = check
    O.engines = [ForceResetter(), eng, PyRunner(iterPeriod=1, command="_kin_check()"), NewtonIntegrator(gravity=(0, 0, 0))]
    O.run(n + 1, True)
    out["steps"] = n
    return out


def small_preset(p):
    mat = ParticleMaterial(cohesion=p.get("cohesion", 0.0), rolling_friction=p.get("mu_r", 0.01))
    return DrumPreset(drum_radius=p.get("radius", 0.05), drum_length=p.get("length", 0.03), particle_diameter=0.007,
                      n_particles=p["n"], rpm=p.get("rpm", 20.0), baffle_count=p.get("baffles", 0),
                      baffle_ratio=p.get("ratio", 0.0), particle=mat, periodic=p.get("periodic", True),
                      dt_fraction=0.25, seed=p.get("seed", 1))


def case_short_run(p):
    """Build, settle and turn a tiny drum; sample escaped particles, lifting and the surface."""
    from drummix.mixing import angle_of_repose
    pr = small_preset(p)
    ds = scene.build(pr, axial_segments=p.get("axial_segments"), settle=p.get("settle", True))
    if not p.get("settle", True):
        scene.color_layers(ds)
        scene.start_rotation(ds)
    R, L = pr.drum_radius, pr.drum_length
    z_top0 = float(ds.state()["z"].max())  # highest particle when rotation starts
    z_bed = -R + scene.bed_height(pr)
    r_zone = R * (1 - p.get("zone_ratio", 0.5))  # the sweep of a baffle of L_b/R = zone_ratio
    escaped, lifted, angles, fills = 0, 0, [], []
    chunk = max(1, int(0.05 / O.dt))
    n_chunks = int(p["duration"] / 0.05)
    for k in range(n_chunks):
        O.run(chunk, True)
        escaped = max(escaped, ds.escaped())
        s = ds.state()
        rr = np.hypot(s["x"], s["z"])
        # "lifted": a quarter radius above the axis level, within the baffles' sweep
        lifted = max(lifted, int(((s["z"] > 0.25 * R) & (rr > r_zone)).sum()))
        if ds.time() > p.get("settle_window", 0.5):
            angles.append(angle_of_repose(s["x"], s["z"], 0.0, R, 0.007, span=0.5))
    s = ds.state()
    # state() reads components one by one (scene.particle_motions): the same numbers as the
    # bodies' vectors taken whole, in the drum frame; escaped() counts from a state it is given
    pos = np.array([tuple(O.bodies[i].state.pos) for i in ds.particle_ids])
    vel = np.array([tuple(O.bodies[i].state.vel) for i in ds.particle_ids])
    expected = dict(x=pos[:, 0] - ds.center[0], y=pos[:, 1], z=pos[:, 2] - ds.center[2], vx=vel[:, 0], vy=vel[:, 1], vz=vel[:, 2])
    state_exact = all(np.array_equal(s[k], v) for k, v in expected.items())
    thrown = {k: v.copy() for k, v in s.items()}
    thrown["x"][0] = 10 * R  # one particle far outside the drum, in the given state only
    return dict(escaped=escaped, lifted=lifted, state_exact=state_exact, escaped_given=ds.escaped(state=thrown),
                escaped_now=ds.escaped(), time=ds.time(), z_top0=z_top0, z_bed=z_bed, angle=float(np.nanmedian(angles)) if angles else None,
                angles=angles, fill=ds.fill_fraction, n=len(ds.particle_ids), revolutions=ds.revolutions(),
                y_min=float(s["y"].min()), y_max=float(s["y"].max()), settle_time=ds.settle_time,
                interactions=len([i for i in O.interactions if i.isReal]))


def case_validate(p):
    """Ask scene.validate about one preset; report the message."""
    from drummix.presets import ParameterError
    kw = dict(p["preset"])
    try:
        pr = small_preset(dict(n=100, **kw.pop("small", {})))
        pr = pr.with_overrides(**kw)
        scene.validate(pr, p.get("dt"))
        return dict(error=None)
    except ParameterError as exc:
        return dict(error=str(exc))


def case_run_steps(p):
    """scene.run_steps against O.run(n, True) on a one-sphere scene whose steps take microseconds:
    the iterations each makes, their wall times for p["calls"] calls of one step, and the
    refusal of 0 steps."""
    import time
    O.reset()
    O.bodies.append(utils.sphere((0, 0, 0), 0.01))
    O.engines = [ForceResetter(), NewtonIntegrator(gravity=(0, 0, -9.81))]
    O.dt = 1e-5
    out = {}
    for name, run in (("run_steps", lambda: scene.run_steps(1)), ("o_run_wait", lambda: O.run(1, True))):
        it0, t0 = O.iter, time.time()
        for _ in range(p["calls"]):
            run()
        out[name] = dict(iterations=O.iter - it0, wall=time.time() - t0)
    try:
        scene.run_steps(0)
        out["zero"] = None
    except ValueError as exc:
        out["zero"] = str(exc)
    # an engine that raises at its third step: the error is reported, not lost
    from yade.wrapper import PyRunner
    O.engines = O.engines + [PyRunner(iterPeriod=1, command="if O.iter >= %d: raise ValueError('boom')" % (O.iter + 2))]
    try:
        scene.run_steps(10)
        out["failed"] = None
    except RuntimeError as exc:
        out["failed"] = str(exc)
    return out


def case_cloud(p):
    """Build (no settling) a paper drum with overrides; report the particles placed and how
    many overlap (periodic images included), or the refusal."""
    from drummix.presets import ParameterError, paper_preset
    try:
        ds = scene.build(paper_preset(p["cohesion"]).with_overrides(**p["overrides"]), settle=False)
    except ParameterError as exc:
        return dict(error=str(exc))
    O.dt = 1e-12  # one step only creates the contacts
    O.step()
    overlaps = sum(1 for i in O.interactions if i.geom.penetrationDepth > 1e-9 and O.bodies[i.id1].shape.__class__.__name__ == "Sphere"
                   and O.bodies[i.id2].shape.__class__.__name__ == "Sphere")
    return dict(error=None, particles=len(ds.particle_ids), overlaps=overlaps)


if __name__ == "__main__":
    from drummix.recorder import atomic_write_json
    atomic_write_json(sys.argv[2], globals()["case_" + sys.argv[1]](json.loads(sys.argv[3] if len(sys.argv) > 3 else "{}")))
