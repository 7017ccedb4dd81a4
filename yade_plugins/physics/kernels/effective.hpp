// Effective (pair) properties of a Hertz–Mindlin contact.
// Sources: LIGGGHTS global_properties.cpp, YADE HertzMindlin.cpp, EDEM help
// (see docs/reference/contact-model.md). Header-only, no YADE dependency.
#pragma once
#include <cmath>
#include <limits>

namespace drummix::kernels {

template <typename Real> Real shearModulus(Real young, Real poisson) { return young / (Real(2) * (Real(1) + poisson)); }

template <typename Real> Real youngFromShear(Real shear, Real poisson) { return Real(2) * shear * (Real(1) + poisson); }

// 1/E* = (1-v1^2)/E1 + (1-v2^2)/E2   [Pa]
template <typename Real> Real effectiveYoung(Real E1, Real nu1, Real E2, Real nu2)
{
	return Real(1) / ((Real(1) - nu1 * nu1) / E1 + (Real(1) - nu2 * nu2) / E2);
}

// 1/G* = (2-v1)/G1 + (2-v2)/G2, G = E/(2(1+v))   [Pa]
template <typename Real> Real effectiveShear(Real E1, Real nu1, Real E2, Real nu2)
{
	return Real(1) / ((Real(2) - nu1) / shearModulus(E1, nu1) + (Real(2) - nu2) / shearModulus(E2, nu2));
}

// Harmonic pair value; a non-positive or infinite partner (geometry) leaves the other one:
// R* = R for a particle against a facet or wall, m* = m against a kinematic body.
template <typename Real> Real effectivePair(Real a, Real b)
{
	const bool aOk = a > 0 && std::isfinite(a), bOk = b > 0 && std::isfinite(b);
	if (aOk && bOk) return a * b / (a + b);
	if (aOk) return a;
	if (bOk) return b;
	return std::numeric_limits<Real>::quiet_NaN();
}

// Rayleigh critical time step of a sphere: T_R = pi R sqrt(rho/G) / (0.1631 v + 0.8766)   [s]
template <typename Real> Real rayleighTime(Real radius, Real density, Real shear, Real poisson)
{
	return Real(M_PI) * radius * std::sqrt(density / shear) / (Real(0.1631) * poisson + Real(0.8766));
}

} // namespace drummix::kernels
