"""The cohesive Hertz-Mindlin law in YADE, checked against analytic physics
(docs/reference/contact-model.md, last section). Every expected value is computed here
from the formulas, independently of the C++ kernels."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from conftest import YadeFailed

R = 3.5e-3
G, NU, RHO = 1e5, 0.25, 90.0
E = 2 * G * (1 + NU)
MASS = RHO * 4 / 3 * math.pi * R**3
g = 9.81
E_PP = E / (2 * (1 - NU**2))  # E* of two identical particles
E_PG = E / (2 * (1 - NU**2))  # particle against a wall of the same material
BETA = lambda e: math.log(e) / math.sqrt(math.log(e) ** 2 + math.pi**2)  # noqa: E731


def K_of(Estar, Rstar):
    return 4 / 3 * Estar * math.sqrt(Rstar)


def area(law, delta, geometry):
    """Contact area of the three laws; R* = R/2 between equal spheres, R against geometry."""
    Rs = R if geometry else R / 2
    if law == "EdemV1":
        return (2 * math.pi * R if geometry else 4 * math.pi * Rs) * delta
    if law == "EdemV2":
        return math.pi * Rs * delta
    if geometry:
        return math.pi * (R**2 - (R - delta) ** 2)
    return math.pi * (R**2 - (R - delta / 2) ** 2)


# --- forces at a prescribed overlap ----------------------------------------------------------
@pytest.mark.parametrize("partner", ["sphere", "facet", "wall"])
@pytest.mark.parametrize("law", ["EdemV1", "EdemV2", "ExactDisc"])
def test_forces_at_prescribed_overlap(yade_case, partner, law):
    """Every normal term equals its formula to rounding (1e-9 relative: the geometry functor
    recomputes the overlap from positions, which costs a few ulps of 7e-3 m)."""
    delta, v, k, e = 2e-5, 0.05, 4500.0, 0.5
    r = yade_case("contact_cases", "prescribed_overlap", partner=partner, area_law=law, delta=delta, v=v, k=k, e=e)
    geometry = partner != "sphere"
    Rs = R if geometry else R / 2
    ms = MASS if geometry else MASS / 2
    assert r["Rstar"] == pytest.approx(Rs, rel=1e-12)  # particle-geometry uses R* = R
    assert r["mstar"] == pytest.approx(ms, rel=1e-12)
    assert r["Estar"] == pytest.approx(E_PP, rel=1e-12)
    assert r["Gstar"] == pytest.approx(G / (2 * (2 - NU)), rel=1e-12)
    d = r["penetration"]
    assert d == pytest.approx(delta, rel=1e-6)
    Fe = K_of(E_PP, Rs) * d**1.5
    Sn = 2 * E_PP * math.sqrt(Rs * d)
    Fd = -2 * math.sqrt(5 / 6) * BETA(e) * math.sqrt(Sn * ms) * v
    Fc = k * area(law, d, geometry)
    assert r["elastic"] == pytest.approx(Fe, rel=1e-9)
    assert r["kn"] == pytest.approx(Sn, rel=1e-9)
    assert r["ks"] == pytest.approx(8 * G / (2 * (2 - NU)) * math.sqrt(Rs * d), rel=1e-9)
    assert r["damping"] == pytest.approx(Fd, rel=1e-6)  # v is the body's speed after one 1 ns step
    assert r["cohesion"] == pytest.approx(Fc, rel=1e-9)
    fn = np.dot(r["normalForce"], r["normal"])
    assert fn == pytest.approx(Fe + Fd - Fc, rel=1e-6)


def test_pair_values_from_matchmaker_and_min_fallback(yade_case):
    """EDEM sets pair properties: a MatchMaker match wins for its pair; other pairs take the
    smaller material value."""
    r = yade_case("contact_cases", "pair_override", e12=0.3, k12=1234.0)
    assert r["12"]["restitution"] == pytest.approx(0.3) and r["12"]["k"] == pytest.approx(1234.0)
    assert r["12"]["mu"] == pytest.approx(0.2, rel=1e-12)  # min(0.4, 0.2), no match given
    assert r["22"]["restitution"] == pytest.approx(0.6) and r["22"]["k"] == pytest.approx(4500.0)


def test_paper_material_is_table_1(yade_case):
    r = yade_case("contact_cases", "paper_material")
    assert r["shear"] == pytest.approx(1e5, rel=1e-12) and r["poisson"] == 0.25 and r["density"] == 90.0
    assert r["young"] == pytest.approx(2.5e5, rel=1e-12)
    assert r["e"] == 0.5 and r["mu"] == pytest.approx(0.5, rel=1e-12) and r["mu_r"] == 0.01
    assert r["k"] == 4500.0 and r["low"] == 1500.0
    assert r["t_r"] == pytest.approx(3.5958e-4, rel=1e-4)  # the reference's T_R ~ 3.6e-4 s


# --- restitution ------------------------------------------------------------------------------
@pytest.mark.parametrize("e", [0.2, 0.5, 0.9])
@pytest.mark.parametrize("v", [0.05, 0.5])
def test_head_on_restitution(yade_case, e, v):
    """Unclipped EDEM damping reproduces the input e exactly for Hertz (an ODE solve of the
    continuous model gives e to 1e-9 for e in 0.1..1). The remaining error is the time
    step's; measured here over these e and v: at most 0.0083 at dt = 0.1 T_R, 0.0022 at
    0.05 T_R and 0.0020 at 0.025 T_R. Tolerance 0.005 at dt = 0.05 T_R (clipping the
    repulsive force would be off by 0.05 at e = 0.5)."""
    r = yade_case("contact_cases", "restitution", e=e, v=v, dt_fraction=0.05)
    assert r["touched"]
    assert r["e"] == pytest.approx(e, abs=0.005)


# --- incline: roll or slip -----------------------------------------------------------------------
def _fit_acceleration(t, x, t0):
    t, x = np.asarray(t), np.asarray(x)
    m = t >= t0
    return 2 * np.polyfit(t[m], x[m], 2)[0]


@pytest.mark.parametrize("theta_deg,mu_s,mode", [(10.0, 0.1, "roll"), (30.0, 0.1, "slip"), (15.0, 0.1, "roll"), (25.0, 0.1, "slip")])
def test_incline_roll_or_slip(yade_case, theta_deg, mu_s, mode):
    """tan(theta) < 7/2 mu_s rolls at 5/7 g sin(theta); above it slips at g (sin - mu_s cos).
    The boundary is tan(theta) = 0.35 (19.3 deg) for mu_s = 0.1. Tolerance 1 %: the fit starts
    after 0.05 s, when the bounce of the soft contact has died out (e = 0.5)."""
    th = math.radians(theta_deg)
    assert (math.tan(th) < 3.5 * mu_s) == (mode == "roll")
    r = yade_case("contact_cases", "plane_motion", theta_deg=theta_deg, mu_s=mu_s, mu_r=0.0, v0=0.0, duration=0.25)
    a = _fit_acceleration(r["t"], r["x"], 0.05)
    expected = 5 / 7 * g * math.sin(th) if mode == "roll" else g * (math.sin(th) - mu_s * math.cos(th))
    assert a == pytest.approx(expected, rel=0.01)
    # Rolling means the contact point is at rest: v = w R (arm R - d, d/R ~ 1e-3).
    t, v, w = np.array(r["t"]), np.array(r["v"]), np.array(r["w"])
    late = t > 0.1
    slip_ratio = np.abs(v[late] - w[late] * R) / np.abs(v[late])
    if mode == "roll":
        assert slip_ratio.max() < 0.01
    else:
        assert slip_ratio.min() > 0.1


# --- rolling friction ---------------------------------------------------------------------------
def test_rolling_friction_deceleration_and_rest(yade_case):
    """A sphere rolling on a plane decelerates at 5/7 mu_r g (EDEM standard model) and then
    stays at rest: no chatter of the constant torque. Tolerance 2 % on the deceleration
    (the lever arm is R - d/2, not R, and the fit window is finite)."""
    mu_r, v0 = 0.05, 0.05
    r = yade_case("contact_cases", "plane_motion", theta_deg=0.0, mu_s=0.5, mu_r=mu_r, v0=v0, duration=0.4, every=10)
    t, v, w = np.array(r["t"]), np.array(r["v"]), np.array(r["w"])
    decel = 5 / 7 * mu_r * g
    t_stop = v0 / decel
    m = (t > 0.02) & (t < 0.8 * t_stop)
    slope = np.polyfit(t[m], v[m], 1)[0]
    assert -slope == pytest.approx(decel, rel=0.02)
    rest = t > t_stop + 0.05
    assert rest.sum() > 10
    assert np.abs(v[rest]).max() < 1e-4  # m/s: at rest, < 0.2 % of v0
    assert np.abs(w[rest]).max() * R < 1e-4
    x = np.array(r["x"])
    assert np.ptp(x[rest]) < 1e-6  # m: no creeping back and forth


# --- cohesion: equilibrium and pull-off --------------------------------------------------------
def _net_force(law, geometry, k):
    Rs = R if geometry else R / 2
    K = K_of(E_PP, Rs)
    return lambda d: K * d**1.5 - k * area(law, d, geometry)


@pytest.mark.parametrize("law", ["EdemV1", "EdemV2", "ExactDisc"])
def test_weightless_pair_settles_at_equilibrium(yade_case, law):
    """delta_eq = (C/K)^2 for the linear laws, the root of K d^3/2 = k A(d) for the disc.
    Tolerance 0.1 %: after 0.3 s the damped oscillation (e = 0.3) has decayed far below it."""
    k = 4500.0
    r = yade_case("contact_cases", "cohesive_pair", area_law=law, k=k, duration=0.3)
    f = _net_force(law, False, k)
    if law == "ExactDisc":
        expected = brentq(f, 1e-9, R)
    else:
        C = k * area(law, 1.0, False)
        expected = (C / K_of(E_PP, R / 2)) ** 2
    assert r["delta"] == pytest.approx(expected, rel=1e-3)
    assert r["speed"] < 1e-6


@pytest.mark.parametrize("partner", ["sphere", "facet"])
@pytest.mark.parametrize("law", ["EdemV1", "EdemV2", "ExactDisc"])
def test_quasi_static_pull_off(yade_case, law, partner):
    """Pulled apart quasi-statically, the most attractive force is -4C^3/(27K^2) for the
    linear laws (minimum of K d^3/2 - k A(d) for the disc). Tolerance 0.5 %: the pulling speed
    (1e-4 m/s; 1e-5 m/s for EdemV2, whose well is 16x shallower in overlap) keeps the
    attractive damping force below 0.1 % of the pull-off force, and one step moves the
    overlap by at most 4 nm."""
    k = 4500.0
    geometry = partner == "facet"
    f = _net_force(law, geometry, k)
    res = minimize_scalar(f, bounds=(1e-9, 0.5 * R), method="bounded", options={"xatol": 1e-12})
    fmin = res.fun
    if law != "ExactDisc":
        C = k * area(law, 1.0, geometry)
        K = K_of(E_PP, R if geometry else R / 2)
        assert fmin == pytest.approx(-4 * C**3 / (27 * K**2), rel=1e-6)
    delta0 = brentq(f, 1e-9, R)  # start from the equilibrium overlap
    v = 1e-5 if law == "EdemV2" else 1e-4
    r = yade_case("contact_cases", "pull_off", area_law=law, partner=partner, k=k, v=v, delta0=delta0)
    assert r["separated"]
    assert r["fmin"] == pytest.approx(fmin, rel=5e-3)


@pytest.mark.parametrize("ratio,stays", [(2.0, True), (0.5, False)])
def test_cohesive_ceiling(yade_case, ratio, stays):
    """Under a cohesive facet ceiling a particle stays when the pull-off force 4C^3/(27K^2)
    (C = 2 pi R k against geometry, EdemV1) exceeds its weight, and falls otherwise. k is
    chosen so pull-off = ratio x weight; 'stays' means it is still in contact after 0.3 s,
    'falls' that it has dropped by more than a radius."""
    K = K_of(E_PG, R)
    weight = MASS * g
    C = (27 * K**2 * ratio * weight / 4) ** (1 / 3)
    k = C / (2 * math.pi * R)
    delta0 = (2 * C / (3 * K)) ** 2  # start at the overlap of maximum attraction
    r = yade_case("contact_cases", "ceiling", k=k, delta0=delta0, duration=0.3)
    assert r["weight"] == pytest.approx(weight, rel=1e-12)
    if stays:
        assert r["contacts"] == 1
        assert r["z"] > -R
    else:
        assert r["contacts"] == 0
        assert r["z"] < -2 * R


# --- energy ------------------------------------------------------------------------------------
def _dissipated(e):
    return sum(e.get(k, 0.0) for k in ("normDampDissip", "tangDampDissip", "frictionDissip", "rollingDissip", "shearStiffnessWork"))


def _mechanical(e):
    """Kinetic at the half step + elastic + cohesive potential + gravity's potential at the step's
    mid-point: the ledger whose change is exactly the forces' work at the step-mean velocity."""
    return e["kinetic_half"] + e.get("elastPotential", 0.0) + e.get("cohesionPotential", 0.0) + e.get("grav_half", 0.0)


def _mechanical_on_step(e):
    """Kinetic at the step (mean of the half-step velocities) + potentials at the step."""
    return e["kinetic_exact"] + e.get("elastPotential", 0.0) + e.get("cohesionPotential", 0.0) + e.get("gravWork", 0.0)


@pytest.mark.parametrize("mode,tol", [("normal", 2e-4), ("friction", 5e-4), ("rolling", 1e-8)])
def test_energy_ledger_closes(yade_case, mode, tol):
    """Every joule of mechanical energy lost must appear in the law's dissipation terms:
    mechanical(first) - mechanical(last) = dissipated(last) - dissipated(first), to ``tol`` of
    the initial kinetic energy at dt = 0.02 T_R. Measured: impact 6.1e-5 and sliding to rolling
    2.1e-4 (both end in motion: what is left is the leapfrog's conservative error and the last
    step's not yet booked half), rolling to rest with rolling friction 3.5e-10 (the rolling
    torque's exact share of the leapfrog's kinetic energy change)."""
    r = yade_case("contact_cases", "energy", mode=mode, duration={"normal": 0.01, "friction": 0.1, "rolling": 0.3}[mode])
    a, b = r["first"], r["last"]
    lost = _mechanical(a) - _mechanical(b)
    booked = _dissipated(b) - _dissipated(a)
    assert lost > 0.2 * a["kinetic_half"]  # something really was dissipated (sliding to rolling: 2/7)
    assert booked == pytest.approx(lost, abs=tol * a["kinetic_half"])
    names = {"normal": "normDampDissip", "friction": "frictionDissip", "rolling": "rollingDissip"}
    assert b[names[mode]] > 0.5 * booked  # and by the term that should


# Of the input kinetic energy, for the spinning cohesive bounce that ends at rest. What stays
# is not a booking error but the leapfrog's own energy error on the conservative forces (the
# test below shows it to the last digits for the normal force): Hertz's and cohesion's work at
# the step-mean velocity, sum f(d_n) (d_n+1 - d_n-1)/2, against the potential's change. It is
# second order in dt, from two parts of opposite sign (the step in which contact starts, whose
# error depends on where in that step the sphere arrives, and the rest of the contact), so
# its value jumps about with dt: measured 5.2e-6 (0.02 T_R), 4.2e-6 (0.01), 1.4e-6 (0.005),
# 1.1e-6 (0.0025), 3.8e-7 (0.00125).
COHESIVE_BOUNCE_RESIDUAL = {0.02: 1e-5, 0.00125: 1e-6}


def _ledger_residual(r):
    a, b = r["first"], r["last"]
    lost = _mechanical(a) - _mechanical(b)
    return (_dissipated(b) - _dissipated(a) - lost) / a["kinetic_half"], lost / a["kinetic_half"]


def test_cohesive_rolling_bounce_ledger_closes(yade_case):
    """A spinning sphere thrown at a cohesive facet (impact, sticking, rolling to rest): the
    booked terms (damping, friction, rolling, shearStiffnessWork) account for the mechanical
    energy lost to COHESIVE_BOUNCE_RESIDUAL of the input: 1e-6 at dt = 0.00125 T_R, 1e-5 at the
    0.02 T_R of the other tests. Before the tangential work was split by the trapezoid (and the
    test compared an on-step kinetic energy with half-step bookings) it was 1.7e-4 at 0.02 T_R;
    without the shearStiffnessWork term it would be 1e-2."""
    for f, tol in COHESIVE_BOUNCE_RESIDUAL.items():
        r = yade_case("contact_cases", "energy", mode="cohesive_rolling", duration=0.04, dt_fraction=f, series_every=0)
        res, lost = _ledger_residual(r)
        assert r["last"]["kinetic_half"] < 1e-6 * r["first"]["kinetic_half"]  # it came to rest
        assert r["last"]["rollingDissip"] > 0 and r["last"]["normDampDissip"] > 0 and r["last"]["shearStiffnessWork"] < 0
        assert lost > 1.0  # the cohesive well holds more than the input
        assert abs(res) < tol, (f, res)


def test_cohesive_bounce_ledger_residual_is_the_leapfrogs_own_error(yade_case):
    """Without friction the cohesive bounce's residual must be exactly the integrator's error on
    the conservative normal force: f(d) = K d^1.5 - C d (K = 4/3 E* sqrt(R), C = 2 pi R k), its
    work at the step-mean velocity along the recorded trajectory, sum f(d_n) (z_n+1 - z_n-1)/2,
    plus the change of 0.4 K d^2.5 - C d^2/2. Both sides are computed independently (here from
    positions, there from the law's booked terms); measured agreement 2e-14 of the input, the
    bound 1e-9 is roundoff's margin. Any wrong damping, gravity or potential booking breaks it:
    the residual itself is 3.5e-6."""
    k = 4500.0
    r = yade_case("contact_cases", "energy", mode="cohesive_rolling", mu_s=0.0, mu_r=0.0, k=k, angVel=(0, 0, 0),
                  duration=0.03, dt_fraction=0.02)
    res, _ = _ledger_residual(r)
    K, C = K_of(E_PG, R), 2 * math.pi * R * k
    z = [r["first"]["z"]] + [x["z"] for x in r["series"]]  # z[j]: after step j + 2
    f = lambda d: K * d**1.5 - C * d if d > 0 else 0.0  # noqa: E731
    U = lambda d: 0.4 * K * d**2.5 - C * d**2 / 2 if d > 0 else 0.0  # noqa: E731
    assert f(R - z[0]) == 0.0 and z[-1] == r["last"]["z"]  # starts in flight
    # step j + 2 (j >= 1) sees the overlap R - z[j - 1] and moves from z[j - 2]... to z[j]
    work = sum(f(R - z[j - 1]) * (z[j] - z[j - 2]) / 2 for j in range(2, len(z)))
    expected = (work + U(R - z[-2]) - U(R - z[0])) / r["first"]["kinetic_half"]
    assert abs(res) > 1e-7  # there is an error to explain
    assert res == pytest.approx(expected, abs=1e-9), (res, expected)


def test_cohesive_well_conserves_energy_without_damping(yade_case):
    """With e = 1 (no damping) a touching cohesive pair oscillates in the well of
    K d^3/2 - C d: kinetic (on-step velocities) + elastic + cohesion potential stays constant
    to 0.5 % of the kinetic swing (leapfrog's bounded energy error at dt = 0.02 T_R)."""
    r = yade_case("contact_cases", "energy", mode="cohesion", duration=0.05, dt_fraction=0.02)
    tot = [_mechanical_on_step(x) for x in r["series"]]
    swing = max(x["kinetic_exact"] for x in r["series"])
    assert swing > 0
    assert max(tot) - min(tot) < 0.005 * swing
    assert all(x.get("cohesionPotential", 0.0) <= 0 for x in r["series"])


# --- bad input -----------------------------------------------------------------------------------
BAD_MATERIALS = {
    "young": dict(young=-1.0), "poisson_high": dict(poisson=0.5), "poisson_low": dict(poisson=-1.0),
    "restitution_zero": dict(restitution=0.0), "restitution_high": dict(restitution=1.5),
    "frictionAngle": dict(frictionAngle=-0.1), "rollingFriction": dict(rollingFriction=-0.01),
    "cohesionEnergyDensity": dict(cohesionEnergyDensity=-1.0), "nan": dict(young=float("nan")),
    "density": dict(density=0.0),
}


def test_bad_input_is_refused_with_its_name(yade_case):
    laws = {"areaLaw": dict(areaLaw="EdemV3"), "rollingModel": dict(rollingModel="sideways"),
            "rollingNormalForce": dict(rollingNormalForce="half")}
    r = yade_case("contact_cases", "bad_input", materials={**BAD_MATERIALS, "good": dict(young=1e6)}, laws=laws)
    assert r["good"] is None
    for name, kw in {**BAD_MATERIALS, **laws}.items():
        msg = r[name]
        assert msg is not None and msg.startswith("ValueError"), (name, msg)
        attr = next(iter(kw))
        assert f"{attr}=" in msg and "allowed" in msg, (name, msg)
    assert "'EdemV1', 'EdemV2', 'ExactDisc'" in r["areaLaw"]


@pytest.mark.parametrize("attr,value", [("young", -5.0), ("poisson", 0.7)])
def test_material_corrupted_after_construction_stops_first_step(yade_case, attr, value):
    """Setting an inherited attribute bypasses the constructor check; the first contact then
    stops the run with a message naming it (never a silent NaN)."""
    with pytest.raises(YadeFailed) as exc:
        yade_case("contact_cases", "late_bad_material", attr=attr, value=value)
    assert exc.value.proc.returncode != 0
    assert f"{attr}={value:g}" in exc.value.proc.stderr


def test_every_attribute_documents_its_unit(yade_case):
    classes = {"CohHertzMindlinMat": "FrictMat", "CohHertzMindlinPhys": "FrictPhys",
               "Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin": "LawFunctor",
               "Ip2_CohHertzMindlinMat_CohHertzMindlinMat_CohHertzMindlinPhys": "IPhysFunctor",
               "DrumRotationEngine": "PartialEngine", "GridCollider": "Collider",
               "VerletInteractionLoop": "InteractionLoop", "LeanNewtonIntegrator": "NewtonIntegrator"}
    references = {("GridCollider", "newton")}  # another engine, not a quantity
    r = yade_case("contact_cases", "docs", classes=list(classes), bases=classes)
    for cls, attrs in r.items():
        assert attrs, cls
        for name, doc in attrs.items():
            assert doc and len(doc) > 20, (cls, name)
            if cls.startswith("Law2") or (cls, name) in references:
                continue  # options are names or switches, not quantities
            assert "[" in doc and "]" in doc, f"{cls}.{name}: no unit in {doc!r}"
