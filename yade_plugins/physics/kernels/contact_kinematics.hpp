// Kinematics of a sphere contact from the two bodies' rigid motions: the relative velocity at
// the contact point and the incremental update of the tangent plane. The expressions and their
// order of operations are those of YADE's ScGeom (getIncidentVel, precompute), so a fused loop
// calling these gives bit-identical results to YADE's functor path.
#pragma once
#include "common/hot_inline.hpp"

namespace drummix::kernels {

// Rigid motion of one body as a contact reads it.
template <typename Vec, typename Real> struct BodyMotion {
	Vec  pos;     // centre [m]
	Vec  vel;     // velocity [m/s]
	Vec  angVel;  // angular velocity [rad/s]
	Real inertia; // smallest principal moment of inertia [kg m^2]
};

// Velocity of body 2 relative to body 1 at the contact point [m/s] (body 2 seen through its
// periodic image: shift2 [m], shiftVel [m/s]).
template <typename Vec, typename Real>
DRUMMIX_HOT_INLINE Vec incidentVelocity(const Vec& contactPoint, const BodyMotion<Vec, Real>& b1, const BodyMotion<Vec, Real>& b2, const Vec& shift2, const Vec& shiftVel)
{
	const Vec c1x = contactPoint - b1.pos;
	const Vec c2x = contactPoint - (b2.pos + shift2);
	Vec       rel = (b2.vel + b2.angVel.cross(c2x)) - (b1.vel + b1.angVel.cross(c1x));
	rel += shiftVel;
	return rel;
}

// The same with the branch vectors taken as the radii along the normal and the translation scaled
// by alpha = (r1 + r2) / (r1 + r2 - delta) (McNamara's remedy for granular ratcheting).
template <typename Vec, typename Real>
DRUMMIX_HOT_INLINE Vec incidentVelocityNoRatcheting(
        Real radius1, Real radius2, Real overlap, const Vec& normal, const BodyMotion<Vec, Real>& b1, const BodyMotion<Vec, Real>& b2, const Vec& shiftVel)
{
	const Real alpha = (radius1 + radius2) / (radius1 + radius2 - overlap);
	Vec        rel   = (b2.vel - b1.vel) * alpha + b2.angVel.cross(-radius2 * normal) - b1.angVel.cross(radius1 * normal);
	rel += alpha * shiftVel;
	return rel;
}

// One step's change of the contact frame, from the previous normal to the new one.
template <typename Vec> struct TangentUpdate {
	Vec orthonormalAxis; // prevNormal x newNormal: rotates the tangential spring with the normal
	Vec twistAxis;       // dt/2 (prevNormal . (w1 + w2)) prevNormal: twists it about the normal
	Vec shearIncrement;  // tangential relative displacement this step [m]
};

template <typename Vec, typename Real>
DRUMMIX_HOT_INLINE TangentUpdate<Vec> tangentUpdate(const Vec& prevNormal, const Vec& newNormal, const Vec& angVel1, const Vec& angVel2, const Vec& incidentVel, Real dt)
{
	TangentUpdate<Vec> u;
	u.orthonormalAxis = prevNormal.cross(newNormal);
	const Real angle  = dt * 0.5 * prevNormal.dot(angVel1 + angVel2);
	u.twistAxis       = angle * prevNormal;
	const Vec tangent = incidentVel - newNormal.dot(incidentVel) * newNormal;
	u.shearIncrement  = tangent * dt;
	return u;
}

// Carries a tangential vector (the spring's displacement) along with the contact frame: as
// ScGeom::rotate, first with the normal's rotation, then with the twist.
template <typename Vec> DRUMMIX_HOT_INLINE Vec& rotateWithFrame(Vec& v, const TangentUpdate<Vec>& u)
{
	v -= v.cross(u.orthonormalAxis);
	v -= v.cross(u.twistAxis);
	return v;
}

} // namespace drummix::kernels
