// One contact per flat patch of a facet mesh.
//
// YADE's facet-sphere geometry gives a sphere a contact with every facet it overlaps. Where the
// closest point of a facet to the sphere's centre lies on an edge or vertex that a neighbouring
// facet shares, the sphere touches the same place of the surface twice (the diagonal of a quad:
// 2x the stiffness and the cohesion; a vertex of six triangles: 6x), or touches a neighbour's
// edge while resting on a face (a convex edge). The rule here keeps one: a facet contact carries
// force unless a neighbour that contains its closest point (within tol) is strictly closer to
// the centre, or as close and of smaller id. The neighbour then owns that point of the surface.
// A closest point inside the facet (farther than tol from every edge) is owned by its facet.
// Concave corners (a sphere on two faces) keep both contacts; convex edges (baffle tips) one.
// Vec is any Eigen-like 3-vector.
#pragma once
#include <cmath>

namespace drummix::kernels {

template <typename Vec> struct ClosestPoint {
	Vec  point;
	bool interior; // strictly inside the triangle, not on an edge or vertex (barycentrics > 0)
};

// Closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5).
template <typename Vec> ClosestPoint<Vec> closestPointOnTriangle(const Vec& p, const Vec& a, const Vec& b, const Vec& c)
{
	using Real    = decltype(a.dot(b));
	const Vec  ab = b - a, ac = c - a, ap = p - a;
	const Real d1 = ab.dot(ap), d2 = ac.dot(ap);
	if (d1 <= 0 && d2 <= 0) return { a, false };
	const Vec  bp = p - b;
	const Real d3 = ab.dot(bp), d4 = ac.dot(bp);
	if (d3 >= 0 && d4 <= d3) return { b, false };
	const Real vc = d1 * d4 - d3 * d2;
	if (vc <= 0 && d1 >= 0 && d3 <= 0) return { Vec(a + (d1 / (d1 - d3)) * ab), false };
	const Vec  cp = p - c;
	const Real d5 = ab.dot(cp), d6 = ac.dot(cp);
	if (d6 >= 0 && d5 <= d6) return { c, false };
	const Real vb = d5 * d2 - d1 * d6;
	if (vb <= 0 && d2 >= 0 && d6 <= 0) return { Vec(a + (d2 / (d2 - d6)) * ac), false };
	const Real va = d3 * d6 - d5 * d4;
	if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return { Vec(b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b)), false };
	const Real den = 1 / (va + vb + vc);
	return { Vec(a + ab * (vb * den) + ac * (vc * den)), true };
}

// Distance from p to the segment a-b.
template <typename Vec> auto distanceToSegment(const Vec& p, const Vec& a, const Vec& b)
{
	using Real    = decltype(a.dot(b));
	const Vec  ab = b - a;
	const Real l2 = ab.squaredNorm();
	Real       t  = l2 > 0 ? (p - a).dot(ab) / l2 : Real(0);
	t             = t < 0 ? Real(0) : (t > 1 ? Real(1) : t);
	return (p - (a + t * ab)).norm();
}

// Whether the point q of triangle (a, b, c) lies within tol of one of its edges.
template <typename Vec, typename Real> bool nearBoundary(const Vec& q, const Vec& a, const Vec& b, const Vec& c, Real tol)
{
	return distanceToSegment(q, a, b) <= tol || distanceToSegment(q, b, c) <= tol || distanceToSegment(q, c, a) <= tol;
}

// Whether the contact of facet `id` (its closest point at distance `distance` from the centre)
// yields to a neighbour `otherId` that contains that point and is at `otherDistance`.
template <typename Real, typename Id> bool yieldsTo(Real distance, Id id, Real otherDistance, Id otherId)
{
	return otherDistance < distance || (otherDistance == distance && otherId < id);
}

} // namespace drummix::kernels
