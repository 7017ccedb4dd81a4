// Unit tests of the facet-plane prefilter against the functor's own measure of the distance (in
// the facet's frame, Ig2_Facet_Sphere_ScGeom's arithmetic) over random facets and spheres.
#include "fastpath/kernels/facet_plane.hpp"
#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <cmath>
#include <limits>
#include <random>

namespace k = drummix::kernels;
using V = Eigen::Vector3d;

namespace {
// The functor's distance to the plane: the centre in the facet's frame, dotted with the local normal.
double functorDistance(const Eigen::Quaterniond& ori, const V& facetPos, const V& localNormal, const V& centre)
{
	const Eigen::Matrix3d facetAxisT = ori.toRotationMatrix();
	const V               cl         = facetAxisT.transpose() * (centre - facetPos);
	return std::abs(localNormal.dot(cl));
}
}

// Safety, the property the loop's bit-identity rests on: whatever the kernel calls apart, the
// functor finds farther from the plane than the radius. Spheres are placed within a few
// rounding units to 1 mm of touching (|distance - r| from 1e-17 m up), facets up to 2 m from the
// origin. Usefulness: every sphere more than 2e-9 m beyond touching is called apart (the margin
// here is at most ~1.6e-9 m, 1e-9 of the radius plus |normal|_1 |d|_inf < 1.6 m: a kernel that
// never decides, or with a margin ten times as wide, fails this).
TEST(FacetPlane, ApartOnlyWhereTheFunctorFindsApart)
{
	std::mt19937_64                        rng(11);
	std::uniform_real_distribution<double> u(-1, 1), expo(-17, -3);
	std::normal_distribution<double>       g;
	int                                    decided = 0, near = 0;
	for (int n = 0; n < 200000; n++) {
		const Eigen::Quaterniond ori = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized();
		const V                  pos(2 * u(rng), 2 * u(rng), 2 * u(rng));
		const V                  localNormal = V(g(rng), g(rng), g(rng)).normalized();
		const V                  normal      = ori.toRotationMatrix() * localNormal; // as the loop prepares it
		const double             r           = 0.001 + 0.01 * std::abs(u(rng));
		// A point of the plane within 0.5 m of the facet, then off it by r + offset on either side.
		V inPlane(u(rng), u(rng), u(rng));
		inPlane -= normal * normal.dot(inPlane);
		const double offset = (u(rng) < 0 ? -1 : 1) * std::pow(10.0, expo(rng));
		const V      centre = pos + 0.5 * inPlane + (u(rng) < 0 ? -1 : 1) * (r + offset) * normal;
		const bool   apart  = k::certainlyBeyondPlane(normal, normal.cwiseAbs().sum(), pos, centre, r);
		if (apart) {
			ASSERT_GT(functorDistance(ori, pos, localNormal, centre), r) << "offset " << offset;
			decided++;
		}
		if (offset > 2e-9) {
			ASSERT_TRUE(apart) << "offset " << offset << " radius " << r;
			near++;
		}
	}
	// Both kinds well sampled: half the spheres lie beyond touching, 5.7 of the offsets' 14 decades
	// above 2e-9 m (~40 000 of 200 000 expected), a few more decided below that.
	EXPECT_GT(near, 30000);
	EXPECT_GT(decided, near);
}

TEST(FacetPlane, TouchingOrNanIsNeverApart)
{
	const V      n(0, 0, 1), p(0.1, -0.2, 0.3);
	const double r = 0.0035;
	EXPECT_FALSE(k::certainlyBeyondPlane(n, 1.0, p, V(p + V(0.01, 0.02, r)), r));        // touching
	EXPECT_FALSE(k::certainlyBeyondPlane(n, 1.0, p, V(p + V(0, 0, r * (1 + 1e-12))), r)); // within the margin
	EXPECT_TRUE(k::certainlyBeyondPlane(n, 1.0, p, V(p - V(0, 0, r * (1 + 1e-6))), r));   // beyond, below the plane
	const double nan = std::numeric_limits<double>::quiet_NaN();
	EXPECT_FALSE(k::certainlyBeyondPlane(n, 1.0, p, V(nan, 0, 1), r));
	EXPECT_FALSE(k::certainlyBeyondPlane(n, 1.0, p, V(0, 0, 1), nan));
	EXPECT_FALSE(k::certainlyBeyondPlane(V::Zero().eval(), 0.0, p, V(0, 0, 1), r)); // the loop's "no plane"
}
