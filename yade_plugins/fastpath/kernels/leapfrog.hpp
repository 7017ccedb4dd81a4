// Leapfrog steps of a rigid body as YADE's NewtonIntegrator takes them for a spherical body
// (same expressions, same order, so an integrator calling these moves bodies bit-identically).
#pragma once
#include "common/hot_inline.hpp"
#include <Eigen/Geometry>
#include <cmath>

namespace drummix::kernels {

template <typename Real> int sign(Real v) { return (Real(0) < v) - (v < Real(0)); }

// Cundall's non-viscous damping of an acceleration [m/s^2 or rad/s^2] (damping in [0, 1)): each
// component is scaled by 1 - damping sign(a (v + a dt/2)), i.e. reduced where it speeds the
// body up and increased where it slows it down.
template <typename Vec, typename Real> void cundallDamp2nd(Real damping, Real dt, const Vec& vel, Vec& accel)
{
	for (int i = 0; i < 3; i++)
		accel[i] *= 1 - damping * sign(accel[i] * (vel[i] + 0.5 * dt * accel[i]));
}

// Rotation of a spherical body by its angular velocity w over dt: ori <- q(|w| dt, w/|w|) ori,
// then normalised (also when w = 0, as NewtonIntegrator does).
template <typename Real> DRUMMIX_HOT_INLINE void rotateSpherical(Eigen::Quaternion<Real>& ori, const Eigen::Matrix<Real, 3, 1>& angVel, Real dt)
{
	const Real angle2 = angVel.squaredNorm();
	if (angle2 != 0) {
		const Real                    angle = std::sqrt(angle2);
		const Eigen::Quaternion<Real> q(Eigen::AngleAxis<Real>(angle * dt, angVel / angle));
		ori = q * ori;
	}
	ori.normalize();
}

} // namespace drummix::kernels
