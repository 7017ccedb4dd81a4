"""Bounded rolling friction, one contact per flat facet patch, and unequal spheres, checked
against closed forms (docs/reference/contact-model.md). Each expected value is computed here."""
from __future__ import annotations

import math

import numpy as np
import pytest

R = 3.5e-3
G, NU, RHO = 1e5, 0.25, 90.0
E = 2 * G * (1 + NU)
E_STAR = E / (2 * (1 - NU**2))
MASS = RHO * 4 / 3 * math.pi * R**3
INERTIA = 0.4 * MASS * R**2


def K_of(Rstar):
    return 4 / 3 * E_STAR * math.sqrt(Rstar)


# --- spin-down: the deceleration of the spin to the closed form ----------------------------------
@pytest.mark.parametrize("partner", ["facet", "sphere"])
@pytest.mark.parametrize("model", ["standard", "relative"])
def test_spin_decelerates_at_mu_r_Fn_arm_over_I_then_stops(yade_case, partner, model):
    """A sphere at a fixed overlap (no tangential force: mu_s = 0) spinning in the tangent plane
    slows at mu_r F_n arm / I: standard arm R - delta/2 (its centre to the contact point),
    relative arm R* (R on a facet, R/2 on an equal sphere: the two models differ by 2x there).
    The torque is constant until the step that stops the spin, which ends at zero (to the
    rounding of I w / dt / I: 1e-12 of w0 here) and stays there (no chatter). Tolerance 1e-9 on
    the slope: the torque is the same number every step, so only the fit's rounding remains."""
    mu_r, delta, w0 = 0.05, 2e-5, 20.0
    r = yade_case("contact_cases", "spin_down", partner=partner, model=model, mu_r=mu_r, delta=delta, w0=w0, duration=0.1)
    d = r["penetration"]
    Rstar = R if partner == "facet" else R / 2
    Fn = K_of(Rstar) * d**1.5
    assert r["fn"] == pytest.approx(Fn, rel=1e-9)
    arm = R - d / 2 if model == "standard" else Rstar
    decel = mu_r * Fn * arm / INERTIA
    assert r["inertia"] == pytest.approx(INERTIA, rel=1e-12)
    t, w = np.array(r["t"]), np.array(r["w"])
    t_stop = w0 / decel
    assert t_stop < 0.5 * t[-1]  # it stops within the run
    spinning = w > 0.05 * w0
    slope = np.polyfit(t[spinning], w[spinning], 1)[0]
    assert -slope == pytest.approx(decel, rel=1e-9)
    rest = t > t_stop + 2 * r["dt"]
    assert rest.sum() > 100
    for comp in (w, np.array(r["wx"]), np.array(r["wz"])):
        assert np.abs(comp[rest]).max() < 1e-12 * w0
    assert np.all(np.diff(w) <= 1e-12 * w0)  # never turned back


def test_relative_model_brings_spin_to_the_partners_standard_to_zero(yade_case):
    """On a kinematic sphere turning at w_p, the relative model resists the spin relative to it
    (the sphere ends at w_p), EDEM's standard model the sphere's own spin (it ends at 0)."""
    common = dict(partner="sphere", mu_r=0.05, delta=2e-5, w0=20.0, duration=0.1, partner_spin=-5.0)
    rel = yade_case("contact_cases", "spin_down", model="relative", **common)
    std = yade_case("contact_cases", "spin_down", model="standard", **common)
    assert rel["w"][-1] == pytest.approx(-5.0, rel=1e-12)
    assert abs(std["w"][-1]) < 1e-12


@pytest.mark.parametrize("model", ["standard", "relative"])
def test_rolling_does_not_depend_on_verlet_dist(yade_case, model):
    """The same rolling-to-rest trajectory with verletDist 0.05 d and 0.5 d, although with the
    larger one the rolling sphere has potential interactions with the spectator spheres it never
    touches (the old per-contact cap divided by the interaction count, so it moved with them).
    Identical to rounding (1e-12): the real contact and its forces are the same."""
    kw = dict(model=model, duration=0.35)
    small = yade_case("contact_cases", "roll_with_spectators", verlet_dist=0.05 * 2 * R, **kw)
    large = yade_case("contact_cases", "roll_with_spectators", verlet_dist=0.5 * 2 * R, **kw)
    assert small["potential"] == 0 and large["potential"] >= 2
    for key in ("x", "v", "w"):
        np.testing.assert_allclose(large[key], small[key], rtol=1e-12, atol=1e-15)
    v = np.array(small["v"])
    assert v[0] > 0.04 and abs(v[-1]) < 1e-6  # it rolled, then stopped


# --- resting cohesive bed ------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["standard", "relative"])
def test_resting_cohesive_bed_settles_and_rolling_does_no_positive_work(yade_case, model):
    """300 spheres with the paper's cohesion (k = 4500 J/m^3) and mu_r = 0.01 on a seamed facet
    floor at the default dt = 0.2 T_R: after 1 s the mean kinetic energy per particle stays
    below 1e-15 J (1e-9 of m g d, a speed of ~1e-5 m/s; issue 17 reports 5e-11 J with the old
    per-contact cap; measured now: ~1e-35 J, the bed is still), and the rolling torques do no
    net positive work over the last 0.3 s beyond rounding (1e-12 of the bed's n m g d; measured
    5e-22 J with the standard model)."""
    r = yade_case("contact_cases", "resting_bed", model=model, k=4500.0, n=300, dt_fraction=0.2, settle=0.7, rest=0.3,
                  window=0.3)
    assert r["n"] == 300
    m_g_d = r["mass"] * 9.81 * 2 * R
    assert r["ke_max"] < 1e-9 * m_g_d, r
    assert r["rolling_work"] <= 1e-12 * r["n"] * m_g_d, r


# --- one contact per flat patch ------------------------------------------------------------------
def _normal_force(r):
    return np.linalg.norm(r["force"])


@pytest.mark.parametrize("k", [0.0, 4500.0])
def test_seams_carry_the_force_of_one_contact(yade_case, k):
    """A sphere at overlap delta feels the same force (1e-9) on a quad's diagonal, on a vertex
    shared by six triangles and at a convex edge as inside one facet, cohesion included; with
    facetPatches off it feels 2x, 6x and 2x (YADE's one contact per facet)."""
    delta = 2e-5
    ref = _normal_force(yade_case("contact_cases", "seam_force", layout="big", where="interior", k=k, delta=delta))
    Fe = K_of(R) * delta**1.5 - k * 2 * math.pi * R * delta
    assert ref == pytest.approx(abs(Fe), rel=1e-6)
    for layout, where, multiple in (("quad", "interior", 1), ("fan", "interior", 1), ("quad", "seam", 2), ("fan", "seam", 6),
                                    (None, "edge", 2)):
        on = yade_case("contact_cases", "seam_force", layout=layout, where=where, k=k, delta=delta)
        off = yade_case("contact_cases", "seam_force", layout=layout, where=where, k=k, delta=delta, patches=False)
        assert on["owners"] == 1, (layout, where, on)
        assert on["contacts"] == multiple and off["contacts"] == multiple, (layout, where)
        assert _normal_force(on) == pytest.approx(ref, rel=1e-9), (layout, where)
        assert _normal_force(off) == pytest.approx(multiple * ref, rel=1e-9), (layout, where)


@pytest.mark.parametrize("layout", ["quad", "fan"])
def test_seam_pull_off_equals_a_facets(yade_case, layout):
    """Quasi-static pull-off from a quad's diagonal and from a six-triangle vertex is the single
    facet's 4 C^3 / (27 K^2) (C = 2 pi R k, EdemV1 against geometry); tolerance 0.5 % as for the
    facet's own pull-off test (pulling speed 1e-4 m/s)."""
    k = 4500.0
    K, C = K_of(R), k * 2 * math.pi * R
    fmin = -4 * C**3 / (27 * K**2)
    delta0 = (C / K) ** 2
    r = yade_case("contact_cases", "seam_pull_off", layout=layout, k=k, v=1e-4, delta0=delta0)
    assert r["fmin"] == pytest.approx(fmin, rel=5e-3)


# --- unequal spheres -----------------------------------------------------------------------------
def _area_unequal(law, r1, r2, delta):
    Rs = r1 * r2 / (r1 + r2)
    if law == "EdemV1":
        return 2 * math.pi * (2 * Rs) * delta
    if law == "EdemV2":
        return math.pi * Rs * delta
    d = r1 + r2 - delta  # the intersection disc of two spheres at centre distance d
    a2 = (-d + r1 + r2) * (d - r1 + r2) * (d + r1 - r2) * (d + r1 + r2) / (4 * d * d)
    return math.pi * a2


@pytest.mark.parametrize("law", ["EdemV1", "EdemV2", "ExactDisc"])
def test_unequal_spheres_every_area_law(yade_case, law):
    """R1 = 3.5 mm, R2 = 2 mm: R* = R1 R2 / (R1 + R2), m* = m1 m2 / (m1 + m2), Hertz with R* and
    each area law's cohesion, to rounding (1e-9; the overlap is recomputed from positions)."""
    r1, r2, delta, k = 3.5e-3, 2.0e-3, 3e-5, 4500.0
    r = yade_case("contact_cases", "unequal_pair", area_law=law, r1=r1, r2=r2, delta=delta, k=k, e=0.5)
    Rs = r1 * r2 / (r1 + r2)
    m1, m2 = RHO * 4 / 3 * math.pi * r1**3, RHO * 4 / 3 * math.pi * r2**3
    assert r["Rstar"] == pytest.approx(Rs, rel=1e-12)
    assert r["mstar"] == pytest.approx(m1 * m2 / (m1 + m2), rel=1e-12)
    d = r["penetration"]
    assert d == pytest.approx(delta, rel=1e-6)
    assert r["elastic"] == pytest.approx(K_of(Rs) * d**1.5, rel=1e-9)
    assert r["cohesion"] == pytest.approx(k * _area_unequal(law, r1, r2, d), rel=1e-9)
