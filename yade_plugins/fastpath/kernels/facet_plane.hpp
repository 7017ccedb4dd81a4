// The first test of Ig2_Facet_Sphere_ScGeom (YADE pkg/dem/Ig2_Facet_Sphere_ScGeom.cpp): a sphere
// farther from the facet's plane than its radius is apart, unless the contact is real. The
// functor measures that distance in the facet's frame; here it is measured on the plane in global
// coordinates, computed once a step per facet, so that the many potential contacts of a facet
// need neither the facet nor its state. Header-only, no YADE dependency.
#pragma once
#include <cmath>

namespace drummix::kernels {

// Whether a sphere (centre, radius) is certainly farther from the plane through planePoint with
// the given normal than its radius, as the functor's own arithmetic would find it. The two
// distances differ by rounding only (~1e-16 of |centre - planePoint|): the margin, 1e-9 of the
// radius plus the largest term of the dot product, is far above that, so a sphere called apart here
// is apart for the functor too; one within the margin is left to the functor. normalL1 is the
// normal's 1-norm. NaN anywhere: never apart.
template <class Vector3, class Real>
bool certainlyBeyondPlane(const Vector3& normal, Real normalL1, const Vector3& planePoint, const Vector3& centre, Real radius)
{
	const Vector3 d = centre - planePoint;
	return std::abs(normal.dot(d)) - radius > Real(1e-9) * (radius + normalL1 * d.cwiseAbs().maxCoeff());
}

} // namespace drummix::kernels
