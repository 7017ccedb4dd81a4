"""Assemble a runnable YADE drum scene from a preset (run inside ``bin/yade``).

One call, :func:`build`, turns a :class:`~drummix.presets.DrumPreset` into a scene: periodic
cell (or end walls), facet drum and baffles turned by ``DrumRotationEngine``, particles of the
cohesive Hertz-Mindlin material settled under gravity, coloured into two layers of equal count,
and t = 0 set when rotation starts.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from .geometry import DrumGeometry, Mesh, drum_mesh
from .materials import yade_material
from .presets import DrumPreset, ParameterError, check_range

LOWER, UPPER = 0, 1
LAYER_COLORS = {LOWER: (0.1, 0.1, 0.1), UPPER: (1.0, 0.85, 0.0)}  # black and yellow, as the paper's Fig. 2


@dataclass
class DrumScene:
    preset: DrumPreset
    geometry: DrumGeometry
    center: tuple[float, float, float]  # a point on the drum axis [m]
    particle_ids: list[int]
    facet_ids: list[int]
    baffle_ids: list[int]
    engine: object  # the DrumRotationEngine
    dt: float  # [s]
    t0: float = 0.0  # scene time at which rotation started [s]
    colors: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    settle_time: float = 0.0  # simulated settling time [s]
    settle_ke: float = float("nan")  # mean translational kinetic energy per particle when rotation started [J]
    settle_ke_total: float = float("nan")  # the same with the rotational kinetic energy [J]
    settled: bool = False  # whether settle_ke reached the settling criterion
    fill_fraction: float = float("nan")  # bed cross-section area / drum area [-]

    @property
    def radius(self) -> float:
        return self.geometry.radius

    def time(self) -> float:
        """Time since rotation started [s]."""
        from yade import O
        return O.time - self.t0

    def angle(self) -> float:
        """Drum angle at the current scene time [rad] (the engine's own attribute lags one step:
        it is set at the start of the step, before the integrator moves the facets)."""
        from yade import O
        return self.engine.angleAt(O.time)

    def revolutions(self) -> float:
        return self.angle() / (2 * math.pi)

    def state(self) -> dict[str, np.ndarray]:
        """Particle centres, velocities and colours, in the drum frame (x, z about the axis)."""
        m = particle_motions(self.particle_ids, ("pos", "vel"))
        return dict(x=m[:, 0] - self.center[0], y=m[:, 1], z=m[:, 2] - self.center[2],
                    vx=m[:, 3], vy=m[:, 4], vz=m[:, 5], color=self.colors.copy())

    def escaped(self, tolerance: float | None = None, state: dict[str, np.ndarray] | None = None) -> int:
        """Particles whose centre is farther from the axis than R - r + tolerance (default r/2),
        or, with end walls, outside [0, L]: they have left the drum. ``state``: this scene's
        ``state()`` of the current step, when the caller has it already."""
        s = self.state() if state is None else state
        r = 0.5 * self.preset.particle_diameter
        tol = 0.5 * r if tolerance is None else tolerance
        out = np.hypot(s["x"], s["z"]) > self.radius - r + tol
        if not self.preset.periodic:
            out |= (s["y"] < -tol) | (s["y"] > self.geometry.length + tol)
        return int(out.sum())


def time_step(preset: DrumPreset) -> float:
    """dt = dt_fraction x Rayleigh time of the particles (and of the wall material, if softer)."""
    r = 0.5 * preset.particle_diameter
    return preset.dt_fraction * min(preset.particle.rayleigh_time(r), preset.wall_material.rayleigh_time(r))


# The largest dt / T_R at which the paper drum ran stably, by cohesion k [J/m^3] (the value for
# the smallest listed k >= the scene's; above the largest listed k, its value): measured with
# `python3 -m drummix.timestep` (results/timestep.md).
MEASURED_DT_LIMITS = ((1500.0, 0.3), (4500.0, 0.2))
HARD_DT_LIMIT = 0.3  # EDEM practice: 0.1-0.3 T_R


def dt_limit_fraction(cohesion: float) -> float:
    """The measured stable limit of dt / T_R for a cohesion k [J/m^3]."""
    for k, f in MEASURED_DT_LIMITS:
        if cohesion <= k:
            return f
    return MEASURED_DT_LIMITS[-1][1]


def check_time_step(preset: DrumPreset, dt: float, measured_limit: bool = True) -> None:
    """Refuse a dt beyond the hard limit (0.3 T_R) or, unless ``measured_limit`` is False (a
    time-step study), beyond the limit measured for the preset's cohesion."""
    t_r = preset.particle.rayleigh_time(0.5 * preset.particle_diameter)
    k = max(preset.particle.cohesion, preset.wall_material.cohesion)
    fraction = dt_limit_fraction(k) if measured_limit else HARD_DT_LIMIT
    why = (f"the stable limit measured for cohesion k = {k:g} J/m^3 (results/timestep.md)" if measured_limit
           else "the hard limit")
    check_range("dt", dt, 0 < dt <= fraction * t_r * (1 + 1e-12),
                f"0 < dt <= {fraction * t_r:.4g} s = {fraction:g} Rayleigh times, {why}")


def geometry_of(preset: DrumPreset, **kw) -> DrumGeometry:
    g = DrumGeometry(radius=preset.drum_radius, length=preset.drum_length, baffle_count=preset.baffle_count,
                     baffle_ratio=preset.baffle_ratio, max_deviation=0.01 * preset.particle_diameter,
                     end_caps=not preset.periodic, **kw)
    g.validate()
    return g


def validate(preset: DrumPreset, dt: float | None = None, measured_dt_limit: bool = True) -> float:
    """Check everything before any simulation starts; returns the time step."""
    preset.validate()
    if preset.baffle_ratio > 0 and preset.baffle_count == 0:
        raise ParameterError(f"baffle_count=0 with baffle_ratio={preset.baffle_ratio} (baffles need baffle_count >= 1)")
    dt = time_step(preset) if dt is None else dt
    check_time_step(preset, dt, measured_dt_limit)
    # The particles must fit as a loose cloud in the lower 3/4 of the drum (solid fraction 0.3).
    r = 0.5 * preset.particle_diameter
    v_particles = preset.n_particles * 4 / 3 * math.pi * r**3
    v_drum = math.pi * preset.drum_radius**2 * preset.drum_length
    check_range("n_particles", preset.n_particles, v_particles < 0.75 * 0.3 * v_drum,
                f"a particle volume below 22 % of the drum volume (fill < 1); here {v_particles / v_drum:.1%}")
    return dt


# Collision masks: facets share bit 1 with the particles (mask 1) and carry bit 2, which the
# collider's avoidSelfInteractionMask excludes among equal masks, so no facet-facet pair (they never
# interact) is ever listed: 6.5 k of 47 k interactions in the paper drum.
PARTICLE_MASK, FACET_MASK, AVOID_SELF_MASK = 1, 3, 2


def _add_mesh(mesh: Mesh, material, center_offset) -> tuple[list[int], list[int]]:
    from yade import O, utils
    ids, baffles = [], []
    for tri, part in zip(mesh.triangles, mesh.parts):
        v = [tuple(p + center_offset) for p in tri]
        color = (0.6, 0.6, 0.6) if part == "shell" else (0.8, 0.2, 0.2)
        i = O.bodies.append(utils.facet(v, material=material, fixed=True, wire=False, color=color, mask=FACET_MASK))
        ids.append(i)
        if part.startswith("baffle"):
            baffles.append(i)
    return ids, baffles


def bed_height(preset: DrumPreset, packing: float = 0.6) -> float:
    """Height above the drum bottom [m] of a flat bed of all particles at solid fraction
    ``packing`` (the circular segment holding their volume)."""
    r = 0.5 * preset.particle_diameter
    R = preset.drum_radius
    area = preset.n_particles * 4 / 3 * math.pi * r**3 / packing / preset.drum_length
    lo, hi = 0.0, 2 * R
    for _ in range(60):
        h = 0.5 * (lo + hi)
        seg = R * R * math.acos((R - h) / R) - (R - h) * math.sqrt(max(2 * R * h - h * h, 0.0))
        lo, hi = (h, hi) if seg < area else (lo, h)
    return 0.5 * (lo + hi)


def _cloud(preset: DrumPreset, geometry: DrumGeometry, center) -> list[tuple[float, float, float]]:
    """Random non-overlapping centres in the drum, none of which can land on a baffle: a
    centre is kept if no baffle lies within a particle radius of its vertical fall line
    between it and the top of the settled bed (baffles below that are buried anyway)."""
    from yade import pack
    from .geometry import baffle_segments
    r = 0.5 * preset.particle_diameter
    R = geometry.radius - 1.05 * r
    y0, y1 = (r, geometry.length - r) if preset.periodic else (1.05 * r, geometry.length - 1.05 * r)
    z_bed = -geometry.radius + bed_height(preset)
    clearance = 1.05 * r + 0.5 * geometry.baffle_thickness
    # The cloud fills the drum up to 0.6 R above the axis. Short drums with long baffles need more
    # room (only then, so other scenes keep their packings): the upper part, and in a periodic
    # drum the whole period (a cloud periodic along the axis needs no margins at its ends; being
    # periodic across too only keeps points near the box sides apart, outside the drum anyway).
    for top, wrap in ((0.6, False), (0.95, preset.periodic)):
        lo, hi = (0.0, geometry.length) if wrap else (y0, y1)
        sp = pack.SpherePack()
        # num=-1: as many as fit (1000 failed tries end it). A count would make YADE warn that it
        # could not place them all, which says nothing about the user's request.
        sp.makeCloud((center[0] - R, lo, center[2] - R), (center[0] + R, hi, center[2] + top * R), rMean=r, rRelFuzz=0,
                     num=-1, periodic=wrap, seed=preset.seed)
        pts = np.array([c for c, _ in sp])
        x, z = pts[:, 0] - center[0], pts[:, 2] - center[2]
        keep = np.hypot(x, z) < R
        for a, b in baffle_segments(geometry):
            t = np.linspace(0.0, 1.0, max(2, int(math.dist(a, b) / (0.25 * r)) + 1))
            qx, qz = a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])
            exposed = qz > z_bed - r  # baffle parts above the bed top
            qx, qz = qx[exposed], qz[exposed]
            if len(qx):
                below = (qz[None, :] < z[:, None] + clearance) & (np.abs(qx[None, :] - x[:, None]) < clearance)
                keep &= ~below.any(axis=1)
        pts = pts[keep]
        if len(pts) >= preset.n_particles:
            break
    if len(pts) < preset.n_particles:
        raise ParameterError(f"n_particles={preset.n_particles}: only {len(pts)} fit as a loose cloud clear of the "
                             "baffles (lower n_particles or enlarge the drum)")
    pts = pts[np.argsort(pts[:, 2], kind="stable")][: preset.n_particles]  # the lowest, so the bed forms fast
    return [tuple(p) for p in pts]


def load_mesh(path: str, geometry: DrumGeometry, periodic: bool = False, scale: float = 1.0) -> Mesh:
    """A drum mesh from an STL file, binary or ASCII, coordinates times ``scale`` (parts named
    shell, baffle<i>, cap<i> as :func:`~drummix.geometry.write_stl` writes them; any other part is
    treated as wall). It must lie within the drum radius about the axis, or particles would
    escape unseen; in a periodic drum span the period [0, L] in rings shorter than L/2; with end
    walls have them (facets in the planes y = 0 and y = L)."""
    from .geometry import read_stl
    m = read_stl(path, scale)
    r = np.hypot(m.triangles[..., 0], m.triangles[..., 2])
    check_range(f"mesh {path}", float(r.max()), r.max() <= geometry.radius * (1 + 1e-6),
                f"vertices within the drum radius {geometry.radius} m of the y axis (the mesh frame has the axis at x = z = 0)")
    if periodic:
        span = float(np.ptp(m.triangles[..., 1], axis=1).max())
        check_range(f"mesh {path}: axial span of a facet", span, span < 0.45 * geometry.length,
                    f"< 0.45 L = {0.45 * geometry.length:.4g} m in an axially periodic drum; use meshes/periodic/ or split the "
                    "mesh into axial rings (bin/drummix geometry --axial-segments 3)")
    y = m.triangles[..., 1]
    tol = 1e-6 * geometry.length
    check_range(f"mesh {path}: axial extent", (float(y.min()), float(y.max())),
                y.min() > -tol and y.max() < geometry.length + tol and np.ptp(y) > geometry.length - tol,
                f"y from 0 to the drum length {geometry.length:g} m (the mesh frame has the drum's ends at y = 0 and y = L)")
    if not periodic:
        flat = np.ptp(y, axis=1) <= tol
        for end in (0.0, geometry.length):
            check_range(f"mesh {path}: end cap at y = {end:g} m", "none", bool((flat & (np.abs(y[:, 0] - end) <= tol)).any()),
                        "facets closing both ends for --end-walls (use meshes/capped/, or run periodic)")
    return m


# In an axially periodic cell no body's bounds may span half the period (both colliders).
# Facets spanning the whole period with allowBiggerThanPeriod lost contacts once particles
# crossed the period boundary (seen here: 3 of 120 particles fell out of a 50 mm drum within
# 0.3 s, though not in every run: the behaviour is undefined), so the shell and baffles are
# split into three rings of L/3.
PERIODIC_AXIAL_SEGMENTS = 3


# Drum scenes use drummix's GridCollider: the same potential contacts as YADE's
# InsertionSortCollider at a fraction of the cost in a flowing periodic bed (the sort pays for
# every bound passing another, serially); "insertion" gives YADE's own. Name -> YADE class.
COLLIDER_CLASSES = {"grid": "GridCollider", "insertion": "InsertionSortCollider"}
# The drum scenes' sweeps with GridCollider: bodies sized for 60 steps at their speed, the fastest
# (thrown off a baffle) up to 3 verletDist. Whole 10 s runs of the paper drum (k = 4500 J/m^3,
# L_b/R = 0.5): 1.12x (1.10-1.16) the speed of YADE's settings (100 steps, cap 1) in the same
# rounds (results/benchmarks.md, session 13). The slowest at least half a verletDist (YADE: a
# tenth): a kicked slow body then no longer runs the collider within a few steps (k = 0 bed:
# 34 runs in 1000 steps instead of 42; session 14, docs/fast-path.md). Physics unchanged: only
# which pairs are checked.
GRID_SWEEP = {"maxSweepFactor": 3.0, "targetInterv": 60, "minSweepDistFactor": 0.5}
# verletDist with GridCollider, in particle diameters (InsertionSortCollider keeps YADE's usual
# quarter radius, 0.125). Since the candidates are checked in a pass of their own (session 15) a
# potential pair costs less than a collider run saves: 0.1875 ran 1.02-1.03x the speed of 0.125 on
# 3000-step windows of the k = 4500 10 s and k = 0 6 s states (1.00-1.01x at 0.25; session 25,
# results/fast-path-history.md).
GRID_VERLET_DIAMETERS = 0.1875
VERLET_DIAMETERS = 0.125
COLLIDERS = tuple(COLLIDER_CLASSES)


def check_collider(kind: str) -> None:
    if kind not in COLLIDERS:
        raise ValueError(f"collider={kind!r} (allowed: {', '.join(COLLIDERS)})")


def build(preset: DrumPreset, dt: float | None = None, settle: bool = True, collider_options: dict | None = None,
          axial_segments: int | None = None, progress: Callable[[str], None] | None = None, mesh_file: str | None = None,
          collider: str = "grid", measured_dt_limit: bool = True, mesh_scale: float = 1.0) -> DrumScene:
    """Build the scene in YADE's current ``O`` (reset first); settle and colour unless ``settle``
    is False. ``mesh_file`` replaces the generated drum by an STL (axis along y through x = z = 0).
    ``collider`` is one of ``COLLIDERS``. Refuses bad parameters before anything runs."""
    check_collider(collider)
    from yade import O, utils
    import yade.wrapper
    from yade.wrapper import Bo1_Facet_Aabb, Bo1_Sphere_Aabb, DrumRotationEngine, ForceResetter, LeanNewtonIntegrator
    from .materials import interaction_loop
    from yade.wrapper import Ip2_CohHertzMindlinMat_CohHertzMindlinMat_CohHertzMindlinPhys, MatchMaker

    dt = validate(preset, dt, measured_dt_limit)
    if axial_segments is None:
        axial_segments = PERIODIC_AXIAL_SEGMENTS if preset.periodic else 1
    geometry = geometry_of(preset, axial_segments=axial_segments)
    mesh = load_mesh(mesh_file, geometry, preset.periodic, mesh_scale) if mesh_file else drum_mesh(geometry)
    R, L = geometry.radius, geometry.length
    O.reset()
    margin = 0.25 * R
    side = 2 * R + 2 * margin
    if preset.periodic:
        O.periodic = True
        O.cell.setBox(side, L, side)
    center = (0.5 * side, 0.0, 0.5 * side)
    pmat = yade_material(preset.particle, "particles")
    wmat = yade_material(preset.wall_material, "walls")
    O.materials.append(pmat)
    O.materials.append(wmat)
    facet_ids, baffle_ids = _add_mesh(mesh, wmat, np.array(center))
    particle_ids = [O.bodies.append(utils.sphere(c, 0.5 * preset.particle_diameter, material=pmat, mask=PARTICLE_MASK))
                    for c in _cloud(preset, geometry, center)]
    drum = DrumRotationEngine(ids=facet_ids, rpm=preset.rpm, rampTime=preset.ramp_time, axis=(0, 1, 0), center=center,
                              startTime=1e30, label="drum")
    loop = interaction_loop("EdemV1", rollingModel=preset.rolling_model)
    # Particle-wall pairs take the wall material's values exactly (EDEM sets them per pair).
    w = preset.wall_material
    pair = lambda a, b: MatchMaker(matches=[(pmat.id, wmat.id, b), (wmat.id, wmat.id, b)], algo="min")  # noqa: E731
    ip2 = Ip2_CohHertzMindlinMat_CohHertzMindlinMat_CohHertzMindlinPhys(
        restitution=pair(preset.particle.restitution, w.restitution),
        frictionCoefficient=pair(preset.particle.static_friction, w.static_friction),
        rollingFriction=pair(preset.particle.rolling_friction, w.rolling_friction),
        cohesionEnergyDensity=pair(preset.particle.cohesion, w.cohesion))
    loop.physDispatcher.functors = [ip2]
    opts = dict(verletDist=VERLET_DIAMETERS * preset.particle_diameter, avoidSelfInteractionMask=AVOID_SELF_MASK)
    if collider == "grid":
        opts.update(GRID_SWEEP, verletDist=GRID_VERLET_DIAMETERS * preset.particle_diameter)
    if preset.periodic and axial_segments == 1:
        opts["allowBiggerThanPeriod"] = True  # only on explicit request: see PERIODIC_AXIAL_SEGMENTS
    opts.update(collider_options or {})
    O.engines = [ForceResetter(), drum,
                 getattr(yade.wrapper, COLLIDER_CLASSES[collider])([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb()], **opts),
                 loop, LeanNewtonIntegrator(gravity=(0, 0, -9.81), damping=0.0, label="newton")]
    O.dt = dt
    ds = DrumScene(preset, geometry, center, particle_ids, facet_ids, baffle_ids, drum, dt)
    ds.colors = np.zeros(len(particle_ids), dtype=int)
    if settle:
        settle_bed(ds, progress=progress)
        color_layers(ds)
        start_rotation(ds)
    return ds


INTEGRATOR_ATTRIBUTES = ("gravity", "damping", "dampGravity", "exactAsphericalRot", "mask", "warnNoForceReset", "label")


def swap_integrator(cls, **attrs):
    """Replace the NewtonIntegrator (or subclass) in O.engines by a new ``cls`` with the same
    settings (``INTEGRATOR_ATTRIBUTES``, then ``attrs``); return it. The collider
    keeps (and saves) a reference to the integrator whose displacement flag it reads: it is
    handed the new one, else it would never be triggered again."""
    from yade import O
    from yade.wrapper import NewtonIntegrator
    engines = O.engines
    i = next(k for k, e in enumerate(engines) if isinstance(e, NewtonIntegrator))
    new = cls(**{a: getattr(engines[i], a) for a in INTEGRATOR_ATTRIBUTES})
    for a, v in attrs.items():
        setattr(new, a, v)
    engines[i] = new
    O.engines = engines
    for e in O.engines:
        if e.__class__.__name__ in COLLIDER_CLASSES.values():
            e.newton = new
    return new


# What both colliders take alike (GridCollider's strides and tolerances are InsertionSortCollider's).
COLLIDER_ATTRIBUTES = ("verletDist", "avoidSelfInteractionMask", "allowBiggerThanPeriod", "targetInterv",
                       "updatingDispFactor", "minSweepDistFactor", "overlapTolerance", "newton", "label")


# What --collider-option may set, with units; all numbers (targetInterv and sortInterval whole).
COLLIDER_OPTIONS = {"verletDist": "m", "targetInterv": "steps", "updatingDispFactor": "-", "minSweepDistFactor": "-",
                    "maxSweepFactor": "-", "overlapTolerance": "-", "sortInterval": "runs"}
WHOLE_COLLIDER_OPTIONS = ("targetInterv", "sortInterval")
# GridCollider's own settings (the options the two colliders do not share), carried when a grid replaces a grid.
GRID_ONLY_ATTRIBUTES = tuple(n for n in COLLIDER_OPTIONS if n not in COLLIDER_ATTRIBUTES)


def collider_options(values: list[str] | None) -> dict[str, float | int]:
    """--collider-option NAME=VALUE items as GridCollider attributes; a bad one is refused by name."""
    out: dict[str, float | int] = {}
    for item in values or []:
        name, sep, text = str(item).partition("=")
        if not sep or name not in COLLIDER_OPTIONS:
            raise ParameterError(f"collider_option={item!r} (allowed: NAME=VALUE with NAME one of {', '.join(COLLIDER_OPTIONS)})")
        whole = name in WHOLE_COLLIDER_OPTIONS
        try:
            value = int(text) if whole else float(text)
        except ValueError:
            raise ParameterError(f"collider_option={item!r} (allowed: a {'whole ' if whole else ''}number after '=')") from None
        check_range(f"collider_option {name}", value, math.isfinite(value), "a finite number")
        if name == "maxSweepFactor":
            check_range("collider_option maxSweepFactor", value, value >= 1, ">= 1")
        if name in ("verletDist", "sortInterval"):
            check_range(f"collider_option {name}", value, value >= 0, f">= 0 {COLLIDER_OPTIONS[name]}")
        out[name] = value
    return out


def _collider_index(engines) -> int:
    return next(k for k, e in enumerate(engines) if e.__class__.__name__ in COLLIDER_CLASSES.values())


def apply_collider_options(options: dict | None) -> None:
    """Set ``options`` (``collider_options``' result) on the scene's collider again after an
    O.load: settings that are not saved (GridCollider.sortInterval) come back as defaults."""
    from yade import O
    c = O.engines[_collider_index(O.engines)]
    for name, value in (options or {}).items():
        if hasattr(c, name):
            setattr(c, name, value)


def collider_settings(names) -> dict:
    """The scene's collider: its class and the named attributes it has (for a run's params.json)."""
    from yade import O
    c = O.engines[_collider_index(O.engines)]
    return {"class": c.__class__.__name__, **{n: getattr(c, n) for n in names if hasattr(c, n)}}


def swap_collider(kind: str):
    """Replace the scene's collider by a new one of ``kind`` (one of ``COLLIDERS``) with the same
    bound functors and settings (``COLLIDER_ATTRIBUTES``, and ``GRID_ONLY_ATTRIBUTES`` from a grid
    to a grid); return it. It finds every pair anew at its first run."""
    check_collider(kind)
    from yade import O
    import yade.wrapper
    engines = O.engines
    i = _collider_index(engines)
    old = engines[i]
    new = getattr(yade.wrapper, COLLIDER_CLASSES[kind])(list(old.boundDispatcher.functors),
                                                        **{a: getattr(old, a) for a in COLLIDER_ATTRIBUTES})
    engines[i] = new
    O.engines = engines
    apply_collider_options({a: getattr(old, a) for a in GRID_ONLY_ATTRIBUTES if hasattr(old, a)})  # (new may lack them)
    return new


def run_steps(steps: int, poll: float = 0.001) -> None:
    """O.run(steps, True) without its idle tail: YADE's O.wait() sleeps 40 ms at a time
    (pyOmega::wait), so each O.run(n, True) returns ~20 ms late on average (~0.5 % of a
    campaign job, one per record). Polls O.running every ``poll`` seconds instead. An error in
    the simulation thread stops it early; O.wait() no longer reports it once the thread has
    stopped (it returns at once when nothing runs), so the steps made are checked: RuntimeError
    if fewer than asked (the engine's own message is in the log, printed by YADE)."""
    import time as _time
    from yade import O
    if steps < 1:  # O.run(0) would run without end
        raise ValueError(f"run_steps: steps = {steps}; must be >= 1")
    target = O.iter + steps
    O.run(steps)
    while O.running:
        _time.sleep(poll)
    if O.iter != target:
        raise RuntimeError(f"the simulation stopped at iteration {O.iter}, {target - O.iter} step(s) short of {target}: "
                           "an engine raised an error (YADE printed it above) or the run was paused")


def engine_named(name: str):
    """The first engine of class ``name`` in O.engines (LookupError if there is none)."""
    from yade import O
    for e in O.engines:
        if type(e).__name__ == name:
            return e
    raise LookupError(f"no {name} in O.engines")


def particle_motions(ids: Sequence[int], fields: Sequence[str]) -> np.ndarray:
    """The bodies' State vectors ``fields`` (e.g. "pos", "vel") side by side, one row per id.
    Components are read by index into one flat list: converting each Vector3 whole (np.array of
    a list of them, positions and velocities) took ~4x as long: 109 ms a record for 5500
    particles against ~25 ms."""
    from yade import O
    states = [O.bodies[i].state for i in ids]
    flat = [c for s in states for name in fields for v in (getattr(s, name),) for c in (v[0], v[1], v[2])]
    return np.array(flat, dtype=float).reshape(len(states), 3 * len(fields))


def kinetic_energy(ds: DrumScene, rotational: bool = True) -> float:
    """Kinetic energy of the particles [J], translational and (by default) rotational."""
    from yade import O
    e = 0.0
    for i in ds.particle_ids:
        s = O.bodies[i].state
        e += 0.5 * s.mass * s.vel.squaredNorm()
        if rotational:
            e += 0.5 * sum(s.inertia[j] * s.angVel[j] ** 2 for j in range(3))
    return e


def settle_bed(ds: DrumScene, ke_per_particle: float | None = None, max_time: float = 3.0,
               progress: Callable[[str], None] | None = None) -> float:
    """Run until the mean translational kinetic energy per particle is below ``ke_per_particle``
    (default 1e-4 m g d_p, a speed of ~1 % of sqrt(g d_p)); returns the settling time [s].
    Spin is left out: a particle resting alone on a baffle can keep spinning about its contact
    normal, which the relative rolling model does not resist, without moving
    (``settle_ke_total`` records it)."""
    from yade import O
    m = O.bodies[ds.particle_ids[0]].state.mass
    limit = 1e-4 * m * 9.81 * ds.preset.particle_diameter if ke_per_particle is None else ke_per_particle
    chunk = max(1, int(0.05 / O.dt))
    t_start = O.time
    min_time = 0.2  # the cloud must first fall and touch down
    while True:
        run_steps(chunk)
        t = O.time - t_start
        ke = kinetic_energy(ds, rotational=False) / len(ds.particle_ids)
        if progress:
            progress(f"settling: t = {t:.2f} s, KE/particle = {ke:.3g} J (target {limit:.3g} J)")
        if t >= min_time and ke < limit:
            break
        if t >= max_time:
            # A few particles rolling on a baffle or rocking at the wall can outlast any fixed
            # budget; go on, but say so: params.json records the residual energy.
            print(f"warning: bed not settled within {max_time} s (KE/particle {ke:.3g} J > {limit:.3g} J); starting anyway",
                  flush=True)
            break
    ds.settle_time = O.time - t_start
    ds.settle_ke = ke
    ds.settle_ke_total = kinetic_energy(ds) / len(ds.particle_ids)
    ds.settled = ke < limit
    return ds.settle_time


def color_layers(ds: DrumScene) -> None:
    """Two horizontal layers of equal count: the lower half by height black, the upper yellow."""
    from yade import O
    z = np.array([O.bodies[i].state.pos[2] for i in ds.particle_ids])
    order = np.argsort(z, kind="stable")
    colors = np.zeros(len(z), dtype=int)
    colors[order[len(z) // 2:]] = UPPER
    ds.colors = colors
    for i, c in zip(ds.particle_ids, colors):
        O.bodies[i].shape.color = LAYER_COLORS[int(c)]
    ds.fill_fraction = bed_fill_fraction(ds)


def bed_fill_fraction(ds: DrumScene) -> float:
    """Area fraction of the drum cross-section below the bed's free surface [-], from the
    height of the bed's top layer of particles (the paper's filling degree f)."""
    s = ds.state()
    R = ds.radius
    top = np.quantile(s["z"], 0.995) + 0.5 * ds.preset.particle_diameter
    h = min(max(top + R, 0.0), 2 * R)  # bed depth from the drum bottom
    segment = R * R * math.acos((R - h) / R) - (R - h) * math.sqrt(max(2 * R * h - h * h, 0.0))
    return segment / (math.pi * R * R)


def start_rotation(ds: DrumScene) -> None:
    """t = 0: the drum starts turning now."""
    from yade import O
    ds.t0 = O.time
    ds.engine.startTime = O.time
