// Unit tests of the contact kernels against closed forms. Tolerances: "to rounding" means a
// relative 1e-12 (a handful of double operations); quadrature and numeric integrals state theirs.
#include "physics/kernels/cohesion.hpp"
#include "physics/kernels/contact_kinematics.hpp"
#include "physics/kernels/effective.hpp"
#include "physics/kernels/hertz_normal.hpp"
#include "fastpath/kernels/leapfrog.hpp"
#include "physics/kernels/mindlin_tangential.hpp"
#include "drum/kernels/rigid_rotation.hpp"
#include "physics/kernels/facet_patch.hpp"
#include "physics/kernels/rolling_friction.hpp"
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <cmath>

namespace k = drummix::kernels;
using Vec = Eigen::Vector3d;

constexpr double kRound = 1e-12;
#define EXPECT_REL(a, b, tol) EXPECT_NEAR((a), (b), (tol) * std::abs(b))

// Table 1 of the paper: G = 1e5 Pa, nu = 0.25, rho = 90 kg/m^3, d = 7 mm.
constexpr double G = 1e5, NU = 0.25, RHO = 90, R = 3.5e-3;
const double     E = k::youngFromShear(G, NU);

TEST(Effective, IdenticalMaterials)
{
	EXPECT_REL(E, 2.5e5, kRound);
	EXPECT_REL(k::effectiveYoung(E, NU, E, NU), E / (2 * (1 - NU * NU)), kRound);
	EXPECT_REL(k::effectiveShear(E, NU, E, NU), G / (2 * (2 - NU)), kRound);
}

TEST(Effective, GeometryPartnerKeepsParticleValue)
{
	EXPECT_REL(k::effectivePair(R, R), R / 2, kRound);
	EXPECT_EQ(k::effectivePair(R, 0.0), R);
	EXPECT_EQ(k::effectivePair(0.0, 2e-5), 2e-5);
	EXPECT_TRUE(std::isnan(k::effectivePair(0.0, 0.0)));
}

TEST(Effective, RayleighTimeOfTable1)
{
	// pi R sqrt(rho/G)/(0.1631 nu + 0.8766), worked by hand: 3.5958e-4 s.
	EXPECT_NEAR(k::rayleighTime(R, RHO, G, NU), 3.5958e-4, 1e-8);
}

TEST(HertzNormal, ForceStiffnessDampingAtPrescribedOverlap)
{
	const double Es = 1.3e5, Rs = 1.75e-3, m = 1.6e-5, d = 2e-5, e = 0.5;
	const double K = k::hertzK(Es, Rs);
	EXPECT_REL(K, 4.0 / 3.0 * Es * std::sqrt(Rs), kRound);
	EXPECT_REL(k::hertzElasticForce(K, d), K * std::pow(d, 1.5), kRound);
	EXPECT_REL(k::normalStiffness(Es, Rs, d), 2 * Es * std::sqrt(Rs * d), kRound);
	// S_n is the derivative of F_e: central difference, error O(h^2) ~ 1e-10 relative.
	const double h = d * 1e-5;
	EXPECT_REL((k::hertzElasticForce(K, d + h) - k::hertzElasticForce(K, d - h)) / (2 * h), k::normalStiffness(Es, Rs, d), 1e-8);
	EXPECT_REL(k::tangentialStiffness(2e4, Rs, d), 8 * 2e4 * std::sqrt(Rs * d), kRound);
	const double beta = k::dampingBeta(e);
	EXPECT_NEAR(beta, -0.2154537, 1e-7); // ln 0.5 / sqrt(ln^2 0.5 + pi^2), by hand
	EXPECT_EQ(k::dampingBeta(1.0), 0.0);
	const double c = k::dampingCoefficient(beta, k::normalStiffness(Es, Rs, d), m);
	EXPECT_REL(c, 2 * std::sqrt(5.0 / 6.0) * 0.2154537 * std::sqrt(2 * Es * std::sqrt(Rs * d) * m), 1e-6);
	const auto f = k::hertzNormal(K, Es, Rs, m, beta, d, 0.1, false);
	EXPECT_REL(f.damping, c * 0.1, kRound);
	EXPECT_REL(f.total(), K * std::pow(d, 1.5) + c * 0.1, kRound);
	// Elastic energy is the integral of the force: d/dd (2/5 K d^5/2) = K d^3/2.
	EXPECT_REL((k::hertzElasticEnergy(K, d + h) - k::hertzElasticEnergy(K, d - h)) / (2 * h), k::hertzElasticForce(K, d), 1e-8);
}

TEST(HertzNormal, ClippingOnlyRemovesPull)
{
	const double K = k::hertzK(1e5, 1e-3), beta = k::dampingBeta(0.2);
	const auto   unclipped = k::hertzNormal(K, 1e5, 1e-3, 1e-5, beta, 1e-7, -10.0, false);
	ASSERT_LT(unclipped.total(), 0); // fast separation: damping pulls harder than the spring pushes
	EXPECT_EQ(k::hertzNormal(K, 1e5, 1e-3, 1e-5, beta, 1e-7, -10.0, true).total(), 0.0);
	const auto approaching = k::hertzNormal(K, 1e5, 1e-3, 1e-5, beta, 1e-7, 10.0, true);
	EXPECT_REL(approaching.total(), k::hertzNormal(K, 1e5, 1e-3, 1e-5, beta, 1e-7, 10.0, false).total(), kRound);
}

TEST(Cohesion, LinearAreaLaws)
{
	const k::CohesionPair<double> pp { R, R, R / 2 }, pg { R, 0, R };
	const double                  d = 1e-5;
	// V1: 2 pi (2R*) d = 2 pi R d for equal spheres; 2 pi R d against geometry.
	EXPECT_REL(k::contactArea(k::AreaLaw::EdemV1, pp, d), 2 * M_PI * R * d, kRound);
	EXPECT_REL(k::contactArea(k::AreaLaw::EdemV1, pg, d), 2 * M_PI * R * d, kRound);
	// V2 is 4x smaller than V1 for equal spheres and 2x against geometry (EDEM V2 page).
	EXPECT_REL(k::contactArea(k::AreaLaw::EdemV2, pp, d) * 4, k::contactArea(k::AreaLaw::EdemV1, pp, d), kRound);
	EXPECT_REL(k::contactArea(k::AreaLaw::EdemV2, pg, d) * 2, k::contactArea(k::AreaLaw::EdemV1, pg, d), kRound);
	EXPECT_EQ(k::cohesionForce(k::AreaLaw::EdemV1, pp, 4500.0, -1e-6), 0.0); // only in contact
	EXPECT_REL(k::cohesionForce(k::AreaLaw::EdemV1, pp, 4500.0, d), 4500 * 2 * M_PI * R * d, kRound);
}

TEST(Cohesion, ExactDiscMatchesGeometry)
{
	const double d = 2e-4;
	// Equal spheres: a^2 = R d - d^2/4. Sphere-plane: a^2 = 2 R d - d^2.
	EXPECT_REL(k::contactArea(k::AreaLaw::ExactDisc, k::CohesionPair<double> { R, R, R / 2 }, d), M_PI * (R * d - d * d / 4), kRound);
	EXPECT_REL(k::contactArea(k::AreaLaw::ExactDisc, k::CohesionPair<double> { R, 0, R }, d), M_PI * (2 * R * d - d * d), kRound);
	// Unequal spheres: the disc lies where both spheres' surfaces meet: x from centre 1 with
	// R1^2 - x^2 = R2^2 - (c - x)^2.
	const double R1 = 3e-3, R2 = 1e-3, c = R1 + R2 - d, x = (c * c + R1 * R1 - R2 * R2) / (2 * c);
	EXPECT_REL(
	        k::contactArea(k::AreaLaw::ExactDisc, k::CohesionPair<double> { R1, R2, R1 * R2 / (R1 + R2) }, d), M_PI * (R1 * R1 - x * x), 1e-10);
}

TEST(Cohesion, EnergyIsMinusIntegralOfForce)
{
	const double                  kc = 4500, d = 3e-4;
	const k::CohesionPair<double> pp { R, R, R / 2 };
	EXPECT_REL(k::cohesionEnergy(k::AreaLaw::EdemV1, pp, kc, d), -kc * 2 * M_PI * R * d * d / 2, kRound);
	// Exact disc, equal spheres: -k pi (R d^2/2 - d^3/12); 8-point Gauss is exact for this cubic.
	EXPECT_REL(k::cohesionEnergy(k::AreaLaw::ExactDisc, pp, kc, d), -kc * M_PI * (R * d * d / 2 - d * d * d / 12), 1e-12);
}

TEST(Cohesion, ClosedFormsOfHertzMinusLinear)
{
	// F(d) = K d^3/2 - C d: zero at (C/K)^2, minimum -4C^3/(27K^2) at (2C/3K)^2.
	const double                  Es = k::effectiveYoung(E, NU, E, NU), Rs = R / 2, K = k::hertzK(Es, Rs);
	const k::CohesionPair<double> pp { R, R, Rs };
	const double                  kc = 4500, C = kc * k::linearAreaSlope(k::AreaLaw::EdemV1, pp);
	auto F = [&](double d) { return k::hertzElasticForce(K, d) - k::cohesionForce(k::AreaLaw::EdemV1, pp, kc, d); };
	const double deq = (C / K) * (C / K), dmin = (2 * C / (3 * K)) * (2 * C / (3 * K));
	EXPECT_NEAR(F(deq), 0.0, 1e-12 * C * deq);
	EXPECT_REL(F(dmin), -4 * C * C * C / (27 * K * K), 1e-12);
	EXPECT_GT(F(dmin * 0.99), F(dmin));
	EXPECT_GT(F(dmin * 1.01), F(dmin));
	// The paper's "high" cohesion with V1 pulls off about 16 particle weights (reference doc).
	const double weight = RHO * 4.0 / 3.0 * M_PI * R * R * R * 9.81;
	EXPECT_NEAR(4 * C * C * C / (27 * K * K) / weight, 16, 1.5);
}

TEST(Cohesion, AreaLawNames)
{
	EXPECT_EQ(*k::areaLawFromName("EdemV1"), k::AreaLaw::EdemV1);
	EXPECT_EQ(*k::areaLawFromName("ExactDisc"), k::AreaLaw::ExactDisc);
	EXPECT_FALSE(k::areaLawFromName("edemv1").has_value());
}

TEST(Tangential, StickAddsSpringAndDamping)
{
	Vec        xi(1e-6, 0, 0);
	const Vec  dxi(0, 2e-7, 0), vt(0, 0.01, 0);
	const auto r = k::mindlinTangential(xi, dxi, vt, 100.0, 0.5, 1.0);
	EXPECT_FALSE(r.sliding);
	EXPECT_TRUE(xi.isApprox(Vec(1e-6, 2e-7, 0), kRound));
	EXPECT_TRUE(r.force.isApprox(-100.0 * Vec(1e-6, 2e-7, 0) - 0.5 * vt, kRound));
	EXPECT_REL(r.dampingPower, 0.5 * 1e-4, kRound);
}

TEST(Tangential, CoulombLimitRescalesSpring)
{
	Vec        xi(0, 0, 0);
	const Vec  dxi(3e-3, 4e-3, 0), vt(0.3, 0.4, 0);
	const double mu_Fn = 0.2, St = 100;
	const auto r = k::mindlinTangential(xi, dxi, vt, St, 0.5, mu_Fn);
	EXPECT_TRUE(r.sliding);
	EXPECT_REL(r.force.norm(), mu_Fn, kRound);
	EXPECT_TRUE(r.force.normalized().isApprox(-dxi.normalized(), kRound));
	EXPECT_REL(St * xi.norm(), mu_Fn, kRound);
	EXPECT_EQ(r.dampingPower, 0.0);
	// From a relaxed spring the slipped part of the increment is |dxi| - mu_Fn/St; the trapezoid
	// gives it half the limit force (the previous step's force, zero, carries the other half).
	const auto w = k::tangentialWorkSplit(Vec(0, 0, 0), xi, dxi, St, St);
	EXPECT_REL(w.slip, 0.5 * mu_Fn * (dxi.norm() - mu_Fn / St), kRound);
	EXPECT_EQ(w.stiffness, 0.0);
}

TEST(Tangential, WorkSplitClosesTheSpringEnergyExactly)
{
	// Any step: spring energy change = trapezoid work on dxi - slip - stiffness term, to rounding.
	const Vec    x0(2e-6, -1e-6, 0), dxi(5e-6, 3e-6, 0);
	const double S0 = 150, S1 = 180, lim = 4e-4;
	Vec          x1 = x0;
	const auto   r  = k::mindlinTangential(x1, dxi, Vec(0, 0, 0), S1, 0.0, lim);
	ASSERT_TRUE(r.sliding); // the case that matters: spring rescaled, stiffness changed
	const auto   w     = k::tangentialWorkSplit(x0, x1, dxi, S0, S1);
	const double dE    = k::tangentialElasticEnergy(x1, S1) - k::tangentialElasticEnergy(x0, S0);
	const double trapW = 0.5 * (S0 * x0 + S1 * x1).dot(dxi);
	EXPECT_NEAR(dE, trapW - w.slip - w.stiffness, 1e-12 * trapW);
	EXPECT_GT(w.slip, 0.0);
	EXPECT_REL(w.stiffness, -0.5 * (S1 - S0) * x0.dot(x1), kRound);
}

TEST(Rolling, LimitIsMuRTimesNormalForceTimesArm)
{
	EXPECT_REL(k::rollingLimit(0.01, -2.0, 1e-3), 0.01 * 2.0 * 1e-3, kRound); // |F_n|: a pulling net force counts too
	EXPECT_EQ(k::rollingLimit(0.0, 2.0, 1e-3), 0.0);
}

TEST(Rolling, TrialStopsTheSpinInOneStepGivenOtherTorques)
{
	const Vec    I(2e-9, 2e-9, 2e-9), w(1e-3, -2e-3, 0.5e-3), other(3e-9, 0, -1e-9);
	const double dt    = 1e-4;
	const Vec    trial = k::rollingTrialTorque(I, w, Vec::Zero().eval(), other, dt);
	const Vec    wNext = w + (other + trial).cwiseQuotient(I) * dt; // the leapfrog update
	EXPECT_LT(wNext.norm(), 1e-15);
	// Relative model: the spin is brought to the target, not to zero.
	const Vec target(0, 0, 4e-3);
	const Vec wRel = w + (other + k::rollingTrialTorque(I, w, target, other, dt)).cwiseQuotient(I) * dt;
	EXPECT_LT((wRel - target).norm(), 1e-15);
}

TEST(Rolling, BoundedTorqueIsTrialWithinLimitElseLimitAlongIt)
{
	const Vec trial(3e-6, -4e-6, 0); // |trial| = 5e-6
	EXPECT_TRUE(k::boundedRollingTorque(trial, 6e-6) == trial);
	EXPECT_TRUE(k::boundedRollingTorque(trial, 5e-6) == trial); // at the limit: still the trial
	const Vec t = k::boundedRollingTorque(trial, 1e-6);
	EXPECT_REL(t.norm(), 1e-6, kRound);
	EXPECT_TRUE(t.normalized().isApprox(trial.normalized(), kRound));
	EXPECT_TRUE(k::boundedRollingTorque(trial, 0.0).isZero());
}

TEST(Rolling, NeverReversesASpinAtRestWhateverTheContacts)
{
	// A resting sphere (no other torque) with any limit: the bounded torque stops it or slows it,
	// never reverses it, so a constant torque cannot pump energy into a packing.
	const Vec    I(1e-9, 1e-9, 1e-9), w(0, 2e-3, 1e-3);
	const double dt = 1e-4;
	for (double limit : { 1e-12, 1e-9, 1e-6, 1.0 }) {
		const Vec t     = k::boundedRollingTorque(k::rollingTrialTorque(I, w, Vec::Zero().eval(), Vec::Zero().eval(), dt), limit);
		const Vec wNext = w + t.cwiseQuotient(I) * dt;
		// A stopped spin is zero to rounding (|w_next| ~ 1e-16 |w|): never against w beyond that.
		EXPECT_GE(wNext.dot(w), -1e-15 * w.squaredNorm()) << limit;
		EXPECT_LE(wNext.norm(), w.norm() * (1 + 1e-15)) << limit;
	}
}

TEST(Rolling, StepWorkIsTheTorquesShareOfTheKineticEnergyChange)
{
	const Vec    I(2e-9, 3e-9, 4e-9), w(1.0, -2.0, 0.5), other(1e-8, 2e-8, -1e-8), roll(-3e-8, 1e-8, 2e-8);
	const double dt    = 1e-4;
	const Vec    total = other + roll;
	const Vec    wNext = w + total.cwiseQuotient(I) * dt;
	auto         ke    = [&](const Vec& s) { return 0.5 * s.dot(I.cwiseProduct(s)); };
	// The two torques' shares add up to the change, exactly (linear in the torque).
	const double sum = k::rollingStepWork(roll, w, total, I, dt) + k::rollingStepWork(other, w, total, I, dt);
	EXPECT_NEAR(sum, ke(wNext) - ke(w), 1e-12 * ke(w));
	// Stopping a free spin in one step takes all of its energy, not twice it (tau . w_old dt).
	const Vec stop = k::rollingTrialTorque(I, w, Vec::Zero().eval(), Vec::Zero().eval(), dt);
	EXPECT_REL(-k::rollingStepWork(stop, w, stop, I, dt), ke(w), 1e-12);
}

TEST(FacetPatch, ClosestPointOnTriangleRegions)
{
	const Vec a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
	auto      cp = k::closestPointOnTriangle(Vec(0.2, 0.3, 0.5), a, b, c);
	EXPECT_TRUE(cp.interior);
	EXPECT_TRUE(cp.point.isApprox(Vec(0.2, 0.3, 0), kRound));
	cp = k::closestPointOnTriangle(Vec(0.5, -0.2, 0.1), a, b, c); // edge a-b
	EXPECT_FALSE(cp.interior);
	EXPECT_TRUE(cp.point.isApprox(Vec(0.5, 0, 0), kRound));
	cp = k::closestPointOnTriangle(Vec(1, 1, 0.3), a, b, c); // edge b-c
	EXPECT_TRUE(cp.point.isApprox(Vec(0.5, 0.5, 0), kRound));
	cp = k::closestPointOnTriangle(Vec(-1, -1, 2), a, b, c); // vertex a
	EXPECT_TRUE(cp.point.isApprox(a, kRound) || cp.point.isZero());
	cp = k::closestPointOnTriangle(Vec(2, -0.5, 0), a, b, c); // vertex b
	EXPECT_TRUE(cp.point.isApprox(b, kRound));
	// Against brute force over a fine barycentric grid.
	const Vec a3(0.1, -0.2, 0.3), b3(1.2, 0.4, -0.1), c3(-0.3, 0.9, 0.6);
	for (const Vec& p : { Vec(0.5, 0.5, 1.0), Vec(2, 2, 2), Vec(-1, 0.2, 0.4), Vec(0.4, -1, -1) }) {
		double best = 1e9;
		for (int i = 0; i <= 400; i++)
			for (int j = 0; i + j <= 400; j++)
				best = std::min(best, (p - (a3 + (b3 - a3) * (i / 400.0) + (c3 - a3) * (j / 400.0))).norm());
		const double d = (p - k::closestPointOnTriangle(p, a3, b3, c3).point).norm();
		EXPECT_LE(d, best + 1e-12);
		EXPECT_GT(d, best - 5e-3); // the grid's spacing bounds how much closer the true point is
	}
}

TEST(FacetPatch, YieldsToCloserNeighbourOrSmallerIdAtATie)
{
	EXPECT_TRUE(k::yieldsTo(1.0, 5, 0.9, 7));
	EXPECT_FALSE(k::yieldsTo(0.9, 7, 1.0, 5));
	EXPECT_TRUE(k::yieldsTo(1.0, 7, 1.0, 5)); // a tie: exactly one of the two yields
	EXPECT_FALSE(k::yieldsTo(1.0, 5, 1.0, 7));
	EXPECT_TRUE(k::nearBoundary(Vec(0.5, 1e-10, 0), Vec(0, 0, 0), Vec(1, 0, 0), Vec(0, 1, 0), 1e-9));
	EXPECT_FALSE(k::nearBoundary(Vec(0.3, 0.3, 0), Vec(0, 0, 0), Vec(1, 0, 0), Vec(0, 1, 0), 1e-9));
}

TEST(Rotation, AngleIsIntegralOfSpeed)
{
	const double w = k::rpmToRadPerSec(10), ramp = 0.5;
	EXPECT_REL(w, 2 * M_PI / 6, kRound);
	// Midpoint rule on a piecewise-linear speed: exact except in the cell holding the kink at
	// t = ramp, which errs by at most (w/ramp) h^2/8 < 6e-9 rad for h = 3/20000 s.
	for (double t : { 0.2, 0.5, 3.0 }) {
		const int n = 20000;
		double    s = 0;
		for (int i = 0; i < n; ++i) s += k::rampedSpeed(w, ramp, (i + 0.5) * t / n) * t / n;
		EXPECT_NEAR(k::rampedAngle(w, ramp, t), s, 1e-8);
	}
	EXPECT_EQ(k::rampedAngle(w, ramp, -1.0), 0.0);
	EXPECT_REL(k::rampedAngle(w, 0.0, 6.0), 2 * M_PI, kRound);
}

using Motion = k::BodyMotion<Vec, double>;
const Vec Z = Vec::Zero();

TEST(Kinematics, RigidMotionOfThePairHasNoRelativeVelocity)
{
	// Both bodies on one rigid body turning at w about the origin and translating at v0: every
	// material point moves at v0 + w x x, so body 2 relative to body 1 at any contact point is 0.
	const Vec    w(0.3, -1.2, 2.0), v0(0.1, 0.2, -0.3), x1(0.01, 0.02, 0.0), x2(0.017, 0.021, 0.001);
	const Motion b1 { x1, v0 + w.cross(x1), w, 1.0 }, b2 { x2, v0 + w.cross(x2), w, 1.0 };
	const Vec    rel = k::incidentVelocity(Vec(0.013, 0.0205, 0.0004), b1, b2, Z, Z);
	EXPECT_LT(rel.norm(), kRound * (v0.norm() + w.norm() * x2.norm()));
	// The same through a periodic image: body 2 stored at x2 - s, its image (shift s, the cell
	// moving the image at u relative to the stored body) being the rigid body's point x2.
	const Vec    s(0, 0.5, 0), u(0, 0.04, 0);
	const Motion b2img { x2 - s, v0 + w.cross(x2) - u, w, 1.0 };
	EXPECT_LT(k::incidentVelocity(Vec(0.013, 0.0205, 0.0004), b1, b2img, s, u).norm(), kRound * (v0.norm() + w.norm() * x2.norm() + u.norm()));
}

TEST(Kinematics, SpinAndSlideAtTheContactPoint)
{
	// Sphere 1 (radius r) spins at w about z, sphere 2 slides at v along y; normal +x from 1 to 2.
	const double r = 2e-3, w = 10, v = 0.05;
	const Vec    n(1, 0, 0), cp = r * n;
	const Motion b1 { Vec::Zero(), Vec::Zero(), Vec(0, 0, w), 1.0 }, b2 { 2 * r * n, Vec(0, v, 0), Vec::Zero(), 1.0 };
	// The surface of 1 at cp moves at w r along +y: 2 relative to 1 is v - w r along y.
	EXPECT_TRUE(k::incidentVelocity(cp, b1, b2, Z, Z).isApprox(Vec(0, v - w * r, 0), kRound));
	// Without overlap alpha = 1 and the branch vectors are the radii: the same velocity.
	EXPECT_TRUE(k::incidentVelocityNoRatcheting(r, r, 0.0, n, b1, b2, Z).isApprox(Vec(0, v - w * r, 0), kRound));
	// With overlap delta the translation is scaled by (2r) / (2r - delta).
	const double delta = 1e-4;
	EXPECT_TRUE(k::incidentVelocityNoRatcheting(r, r, delta, n, b1, b2, Z)
	                    .isApprox(Vec(0, v * 2 * r / (2 * r - delta) - w * r, 0), kRound));
}

TEST(Kinematics, FrameUpdateFollowsTheNormalAndTheTwist)
{
	// The normal turns by a small angle a about z and the pair twists about it at rate s.
	const double a = 1e-3, s = 4.0, dt = 1e-5;
	const Vec    n0(1, 0, 0), n1(std::cos(a), std::sin(a), 0);
	const Vec    wTwist = Vec(s, 0, 0), vRel(0.2, 0.03, -0.01);
	const auto   u      = k::tangentUpdate(n0, n1, wTwist, wTwist, vRel, dt);
	EXPECT_TRUE(u.orthonormalAxis.isApprox(Vec(0, 0, std::sin(a)), kRound));
	EXPECT_TRUE(u.twistAxis.isApprox(Vec(dt * s, 0, 0), kRound));           // dt/2 (w1 + w2).n0 along n0
	EXPECT_NEAR(u.shearIncrement.dot(n1), 0.0, kRound * vRel.norm() * dt); // in the new tangent plane
	EXPECT_TRUE(u.shearIncrement.isApprox((vRel - n1.dot(vRel) * n1) * dt, kRound));
	// A spring in the old tangent plane is carried along: the rotation about z by a takes y to
	// (-sin a, cos a); the first-order update matches it to O(a^2), and the twist turns it about
	// x by dt s, again to first order.
	Vec xi(0, 1e-4, 0);
	k::rotateWithFrame(xi, k::TangentUpdate<Vec> { u.orthonormalAxis, Vec::Zero(), Vec::Zero() });
	EXPECT_LT((xi - 1e-4 * Vec(-std::sin(a), std::cos(a), 0)).norm(), 1e-4 * a * a);
	Vec xz(0, 0, 1e-4);
	k::rotateWithFrame(xz, k::TangentUpdate<Vec> { Vec::Zero(), Vec(dt * s, 0, 0), Vec::Zero() });
	EXPECT_LT((xz - 1e-4 * Vec(0, -std::sin(dt * s), std::cos(dt * s))).norm(), 1e-4 * dt * s * dt * s);
}

TEST(Leapfrog, SpinAtConstantRateTurnsByRateTimesTime)
{
	// n steps at constant w compose to one rotation by |w| n dt about w (rotations about one axis
	// commute); each step's quaternion is exact up to rounding, so n = 1000 steps stay within
	// 1e-12 of the closed form.
	const Eigen::Vector3d  w(0.3, -1.1, 2.0);
	const double           dt = 1e-4;
	const int              n  = 1000;
	const Eigen::Quaterniond start(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 1, 0).normalized()));
	Eigen::Quaterniond     q = start;
	for (int i = 0; i < n; ++i) k::rotateSpherical(q, w, dt);
	const Eigen::Quaterniond exact = Eigen::Quaterniond(Eigen::AngleAxisd(w.norm() * n * dt, w.normalized())) * start;
	EXPECT_NEAR(q.angularDistance(exact), 0.0, 1e-12);
	// Without spin only the normalisation acts.
	Eigen::Quaterniond s(2, 0, 0, 0);
	k::rotateSpherical(s, Z, dt);
	EXPECT_TRUE(s.coeffs().isApprox(Eigen::Vector4d(0, 0, 0, 1), kRound));
}

TEST(Leapfrog, CundallDampingOpposesTheChangeOfSpeed)
{
	// Per component: an acceleration that speeds the body up is scaled by 1 - d, one that slows
	// it down by 1 + d; d = 0 leaves it unchanged.
	const double dt = 1e-4, d = 0.3;
	const Vec    v(1.0, -1.0, 0.0);
	Vec          a(2.0, 2.0, -5.0);
	k::cundallDamp2nd(d, dt, v, a);
	EXPECT_TRUE(a.isApprox(Vec(2.0 * (1 - d), 2.0 * (1 + d), -5.0 * (1 - d)), kRound));
	Vec b(2.0, 2.0, -5.0);
	k::cundallDamp2nd(0.0, dt, v, b);
	EXPECT_EQ(b, Vec(2.0, 2.0, -5.0));
}
