// Hertz normal force with EDEM / LIGGGHTS viscous damping.
// F_e = 4/3 E* sqrt(R*) d^3/2, S_n = 2 E* sqrt(R* d),
// F_d = -2 sqrt(5/6) beta sqrt(S_n m*) v_n, beta = ln e / sqrt(ln^2 e + pi^2).
// Sign convention here: positive force is repulsive; ddot > 0 means approaching.
#pragma once
#include <cmath>

namespace drummix::kernels {

// Damping ratio beta(e) <= 0 for 0 < e <= 1 (EDEM, LIGGGHTS).
template <typename Real> Real dampingBeta(Real restitution)
{
	const Real l = std::log(restitution);
	return l / std::sqrt(l * l + Real(M_PI * M_PI));
}

// K in F_e = K d^3/2   [N/m^1.5]
template <typename Real> Real hertzK(Real Estar, Real Rstar) { return Real(4) / Real(3) * Estar * std::sqrt(Rstar); }

template <typename Real> Real hertzElasticForce(Real K, Real overlap) { return K * overlap * std::sqrt(overlap); }

// Elastic energy stored in the normal spring: 2/5 K d^5/2   [J]
template <typename Real> Real hertzElasticEnergy(Real K, Real overlap) { return Real(0.4) * K * overlap * overlap * std::sqrt(overlap); }

// Tangent normal stiffness S_n = 2 E* sqrt(R* d)   [N/m]
template <typename Real> Real normalStiffness(Real Estar, Real Rstar, Real overlap) { return Real(2) * Estar * std::sqrt(Rstar * overlap); }

// Tangential stiffness S_t = 8 G* sqrt(R* d)   [N/m]
template <typename Real> Real tangentialStiffness(Real Gstar, Real Rstar, Real overlap) { return Real(8) * Gstar * std::sqrt(Rstar * overlap); }

// Viscous coefficient c = -2 sqrt(5/6) beta sqrt(S m*) >= 0   [N s/m]; the force is -c v.
template <typename Real> Real dampingCoefficient(Real beta, Real stiffness, Real mstar)
{
	return Real(-2) * std::sqrt(Real(5) / Real(6)) * beta * std::sqrt(stiffness * mstar);
}

template <typename Real> struct NormalForce {
	Real elastic; // F_e >= 0   [N]
	Real damping; // c * ddot, > 0 while approaching   [N]
	Real total() const { return elastic + damping; }
};

// overlapRate = d(overlap)/dt: positive while the bodies approach.
// clipRepulsive: never let elastic + damping pull (YADE's choice; LIGGGHTS does not clip).
template <typename Real>
NormalForce<Real> hertzNormal(Real K, Real Estar, Real Rstar, Real mstar, Real beta, Real overlap, Real overlapRate, bool clipRepulsive)
{
	NormalForce<Real> f;
	f.elastic = hertzElasticForce(K, overlap);
	f.damping = dampingCoefficient(beta, normalStiffness(Estar, Rstar, overlap), mstar) * overlapRate;
	if (clipRepulsive && f.elastic + f.damping < 0) f.damping = -f.elastic;
	return f;
}

} // namespace drummix::kernels
