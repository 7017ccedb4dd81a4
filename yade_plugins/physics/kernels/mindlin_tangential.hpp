// Mindlin (no-slip) tangential force, incremental, with viscous damping and a Coulomb limit
// (EDEM Hertz-Mindlin no slip; LIGGGHTS tangential_model_history.h). The spring stores the
// accumulated tangential displacement xi (as LIGGGHTS does) and the force is -S_t xi with the
// current stiffness; the caller rotates xi into the current tangent plane first.
// Vec is any Eigen-like 3-vector.
#pragma once
#include <cmath>

namespace drummix::kernels {

template <typename Vec, typename Real> struct TangentialResult {
	Vec  force;        // on body 2 (body 1 gets -force)   [N]
	bool sliding;      // the Coulomb limit was reached this step
	Real dampingPower; // c_t |v_t|^2, energy per time dissipated by damping (0 while sliding)   [W]
};

// xi:         accumulated tangential displacement of body 2 relative to 1, already in the
//             current tangent plane; updated in place   [m]
// dxi:        this step's tangential displacement increment   [m]
// vt:         relative tangential velocity of 2 with respect to 1   [m/s]
// St, ct:     tangential stiffness [N/m] and damping coefficient [N s/m]
// maxForce:   Coulomb limit mu_s |F_n|   [N]
template <typename Vec, typename Real>
TangentialResult<Vec, Real> mindlinTangential(Vec& xi, const Vec& dxi, const Vec& vt, Real St, Real ct, Real maxForce)
{
	TangentialResult<Vec, Real> r;
	xi += dxi;
	const Real elastic2 = St * St * xi.squaredNorm();
	if (elastic2 > maxForce * maxForce) {
		// Rescale the spring to the limit; no damping while sliding (LIGGGHTS).
		const Real ratio = maxForce / std::sqrt(elastic2);
		xi *= ratio;
		r.force        = -St * xi;
		r.sliding      = true;
		r.dampingPower = Real(0);
	} else {
		r.force        = -St * xi - ct * vt;
		r.sliding      = false;
		r.dampingPower = ct * vt.squaredNorm();
	}
	return r;
}

// The tangential work of one step split as the leapfrog does it: the force of steps n and n+1
// act, half each, on the displacement between them (the trapezoid; it sums to the exact kinetic
// energy change). With the spring x0 (stiffness S0, rotated into the current plane) moved by dxi
// to x1 (S1, after any Coulomb rescale):
//   slip      = 1/2 (S0 x0 + S1 x1) . (x0 + dxi - x1)   energy dissipated by sliding   [J]
//   stiffness = -1/2 (S1 - S0) x0 . x1                   energy the spring gains from S_t changing
//                                                        at fixed displacement, booked as dissipation   [J]
// so that 1/2 S1|x1|^2 - 1/2 S0|x0|^2 = (spring work on dxi) - slip - stiffness holds exactly.
template <typename Real> struct TangentialWork {
	Real slip;
	Real stiffness;
};
template <typename Vec, typename Real> TangentialWork<Real> tangentialWorkSplit(const Vec& x0, const Vec& x1, const Vec& dxi, Real S0, Real S1)
{
	const Vec slipDisp = x0 + dxi - x1;
	return { Real(0.5) * (S0 * x0 + S1 * x1).dot(slipDisp), -Real(0.5) * (S1 - S0) * x0.dot(x1) };
}

// Elastic energy of the tangential spring 1/2 S_t |xi|^2   [J]
template <typename Vec, typename Real> Real tangentialElasticEnergy(const Vec& xi, Real St) { return Real(0.5) * St * xi.squaredNorm(); }

} // namespace drummix::kernels
