// Linear cohesion F = k A(d): attractive, only while d > 0, a function of d alone.
// The contact-area law decides the pull-off force (it scales with (k dA/dd)^3).
// Sources: EDEM Linear Cohesion (V1, V2) pages, LIGGGHTS cohesion_model_sjkr(2).h;
// see docs/reference/contact-model.md for which parts are inferred.
#pragma once
#include <cmath>
#include <optional>
#include <string>

namespace drummix::kernels {

enum class AreaLaw {
	EdemV1,   // A = 2 pi (2R*) d particle-particle, 2 pi R d against geometry (= LIGGGHTS sjkr2)
	EdemV2,   // A = pi R* d, pi R d against geometry
	ExactDisc // exact intersection disc of two spheres / sphere and plane (LIGGGHTS sjkr)
};

inline std::optional<AreaLaw> areaLawFromName(const std::string& name)
{
	if (name == "EdemV1") return AreaLaw::EdemV1;
	if (name == "EdemV2") return AreaLaw::EdemV2;
	if (name == "ExactDisc") return AreaLaw::ExactDisc;
	return std::nullopt;
}

inline const char* areaLawNames() { return "'EdemV1', 'EdemV2', 'ExactDisc'"; }

// Geometry of one contact as the area laws need it: radii R1, R2 [m]; R2 <= 0 means body 2 is
// geometry (facet, wall) and R1 the particle. Rstar is R1 R2/(R1+R2), or R1 against geometry.
template <typename Real> struct CohesionPair {
	Real R1, R2, Rstar;
	bool againstGeometry() const { return !(R2 > 0); }
};

// dA/dd of the linear laws   [m]
template <typename Real> Real linearAreaSlope(AreaLaw law, const CohesionPair<Real>& p)
{
	const Real twoPi = Real(2 * M_PI);
	if (law == AreaLaw::EdemV1) return p.againstGeometry() ? twoPi * p.Rstar : twoPi * Real(2) * p.Rstar;
	return Real(M_PI) * p.Rstar; // EdemV2
}

// Contact area A(d)   [m^2]
template <typename Real> Real contactArea(AreaLaw law, const CohesionPair<Real>& p, Real overlap)
{
	if (!(overlap > 0)) return Real(0);
	if (law != AreaLaw::ExactDisc) return linearAreaSlope(law, p) * overlap;
	if (p.againstGeometry()) {
		const Real h = p.R1 - overlap; // centre-plane distance
		return h > 0 ? Real(M_PI) * (p.R1 * p.R1 - h * h) : Real(M_PI) * p.R1 * p.R1;
	}
	const Real d = p.R1 + p.R2 - overlap; // centre distance
	const Real a2 = overlap * (d + p.R1 - p.R2) * (d - p.R1 + p.R2) * (d + p.R1 + p.R2) / (Real(4) * d * d);
	return Real(M_PI) * (a2 > 0 ? a2 : Real(0));
}

// Cohesive force magnitude k A(d) (attractive)   [N]
template <typename Real> Real cohesionForce(AreaLaw law, const CohesionPair<Real>& p, Real k, Real overlap)
{
	return k * contactArea(law, p, overlap);
}

// Potential of the cohesive force, U(d) = -int_0^d k A(s) ds <= 0   [J].
// Exact for the linear laws; 8-point Gauss-Legendre (A is smooth and low-order) for the disc.
template <typename Real> Real cohesionEnergy(AreaLaw law, const CohesionPair<Real>& p, Real k, Real overlap)
{
	if (!(overlap > 0)) return Real(0);
	if (law != AreaLaw::ExactDisc) return -k * linearAreaSlope(law, p) * overlap * overlap / Real(2);
	static const double x[4] = { 0.1834346424956498, 0.5255324099163290, 0.7966664774136267, 0.9602898564975363 };
	static const double w[4] = { 0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763 };
	Real       sum = 0;
	const Real h   = overlap / Real(2);
	for (int i = 0; i < 4; ++i) {
		sum += Real(w[i]) * (contactArea(law, p, h * (Real(1) - Real(x[i]))) + contactArea(law, p, h * (Real(1) + Real(x[i]))));
	}
	return -k * h * sum;
}

} // namespace drummix::kernels
