// Unit tests of the collider's overlap kernels against brute force over periodic images.
#include "fastpath/kernels/aabb_overlap.hpp"
#include <gtest/gtest.h>
#include <cmath>
#include <random>

namespace k = drummix::kernels;

TEST(AabbOverlap, AperiodicIntervalsTouchingCount)
{
	EXPECT_TRUE(k::intervalsOverlap(0.0, 1.0, 1.0, 2.0));  // touching
	EXPECT_TRUE(k::intervalsOverlap(0.0, 1.0, 0.2, 0.3));  // inside
	EXPECT_FALSE(k::intervalsOverlap(0.0, 1.0, 1.0 + 1e-15, 2.0));
	EXPECT_FALSE(k::intervalsOverlap(2.0, 3.0, 0.0, 1.999));
}

// The periodic test against every image of interval 2 (shifts of -4..4 periods, far more than
// random positions within +-2 periods can need): it reports an overlap exactly when some image
// overlaps, and the period it returns is one of those images. Intervals of up to 0.49 periods
// (the test's precondition: at most half a period). Tolerance 0: the decision is then exact, so
// the brute force and the kernel must agree on every sample.
TEST(AabbOverlap, PeriodicMatchesBruteForceOverImages)
{
	const double     L = 0.06, inv = 1 / L;
	std::mt19937_64  rng(7);
	std::uniform_real_distribution<double> pos(-2 * L, 2 * L), len(0, 0.49 * L);
	int overlaps = 0, apart = 0;
	for (int n = 0; n < 200000; n++) {
		const double a0 = pos(rng), a1 = a0 + len(rng), b0 = pos(rng), b1 = b0 + len(rng);
		int          p  = 99;
		const auto   r  = k::periodicIntervalsOverlap(a0, a1, b0, b1, inv, 0.0, p);
		ASSERT_NE(r, k::PeriodicOverlap::TooLarge);
		bool any = false;
		for (int m = -4; m <= 4; m++)
			any = any || k::intervalsOverlap(a0, a1, b0 + m * L, b1 + m * L);
		// Samples within rounding of touching could go either way: skip them (a few in 1e5).
		const double gap = std::min(std::abs(std::remainder(b0 - a1, L)), std::abs(std::remainder(a0 - b1, L)));
		if (gap < 1e-12) continue;
		ASSERT_EQ(r == k::PeriodicOverlap::Overlap, any) << a0 << " " << a1 << " " << b0 << " " << b1;
		if (any) {
			ASSERT_TRUE(k::intervalsOverlap(a0, a1, b0 + p * L, b1 + p * L)) << "period " << p;
			overlaps++;
		} else
			apart++;
	}
	EXPECT_GT(overlaps, 10000); // both outcomes well sampled
	EXPECT_GT(apart, 10000);
}

// The plain test first, then the periodic one: the same decision as the periodic test alone on
// every sample, exactly, with and without tolerance; the samples include intervals that touch
// or nearly touch as they lie and across a period (bounds built from each other, where rounding
// in the periodic arithmetic would show), and intervals up to 0.49 periods long.
TEST(AabbOverlap, PlainFirstDecidesAsThePeriodicTest)
{
	const double     L = 0.06, inv = 1 / L;
	std::mt19937_64  rng(11);
	std::uniform_real_distribution<double> pos(-2 * L, 2 * L), len(0, 0.49 * L), tiny(-1e-15, 1e-15);
	std::uniform_int_distribution<int>     kind(0, 3), periods(-2, 2);
	long plainDecided = 0;
	for (int n = 0; n < 400000; n++) {
		const double a0 = pos(rng), a1 = a0 + len(rng);
		double       b0 = 0, b1 = 0;
		switch (kind(rng)) {
			case 0: b0 = pos(rng), b1 = b0 + len(rng); break;                           // anywhere
			case 1: b0 = a1 + tiny(rng), b1 = b0 + len(rng); break;                     // touching a1 as they lie
			case 2: b1 = a0 + tiny(rng), b0 = b1 - len(rng); break;                     // touching a0 from below
			default: b0 = a1 + periods(rng) * L + tiny(rng), b1 = b0 + len(rng); break; // touching across periods
		}
		for (const double tol : { 0.0, 1e-7 }) {
			int        p        = 0;
			const bool periodic = k::periodicIntervalsOverlap(a0, a1, b0, b1, inv, tol, p) == k::PeriodicOverlap::Apart;
			ASSERT_EQ(k::periodicIntervalsApart(a0, a1, b0, b1, inv, tol), periodic) << a0 << " " << a1 << " " << b0 << " " << b1 << " " << tol;
			plainDecided += k::intervalsOverlap(a0, a1, b0, b1);
		}
	}
	EXPECT_GT(plainDecided, 100000); // the shortcut was taken on a good share of the samples
}

TEST(AabbOverlap, PeriodicToleranceAcceptsNearMisses)
{
	const double L = 1.0;
	int          p = 0;
	// A gap of 1e-8 periods: apart without tolerance, overlapping with InsertionSortCollider's 1e-7.
	EXPECT_EQ(k::periodicIntervalsOverlap(0.0, 0.1, 0.1 + 1e-8, 0.2, 1 / L, 0.0, p), k::PeriodicOverlap::Apart);
	EXPECT_EQ(k::periodicIntervalsOverlap(0.0, 0.1, 0.1 + 1e-8, 0.2, 1 / L, 1e-7, p), k::PeriodicOverlap::Overlap);
	// Across the boundary: interval 2 near 1 overlaps interval 1 near 0 one period down.
	ASSERT_EQ(k::periodicIntervalsOverlap(0.0, 0.1, 0.95, 1.05, 1 / L, 0.0, p), k::PeriodicOverlap::Overlap);
	EXPECT_EQ(p, -1);
}

TEST(AabbOverlap, PeriodicRefusesIntervalsOverHalfAPeriod)
{
	int p = 0;
	EXPECT_EQ(k::periodicIntervalsOverlap(0.0, 0.1, 0.0, 0.51, 1.0, 1e-7, p), k::PeriodicOverlap::TooLarge);
}

TEST(AabbOverlap, GridCellClampsAndWrapKeepsThePeriod)
{
	EXPECT_EQ(k::gridCell(0.25, 0.0, 10.0, 10), 2);
	EXPECT_EQ(k::gridCell(-0.5, 0.0, 10.0, 10), 0);
	EXPECT_EQ(k::gridCell(1.0, 0.0, 10.0, 10), 9);
	EXPECT_EQ(k::gridCell(std::nan(""), 0.0, 10.0, 10), 0);
	const double L = 0.06;
	std::mt19937_64                        rng(3);
	std::uniform_real_distribution<double> pos(-5 * L, 5 * L);
	for (int n = 0; n < 10000; n++) {
		const double x = pos(rng);
		int          p = 0;
		const double w = k::wrapPeriodic(x, L, 1 / L, p);
		ASSERT_GE(w, 0.0);
		ASSERT_LT(w, L);
		ASSERT_NEAR(w + p * L, x, 1e-15); // the period taken off, to rounding of x
	}
	// Just below 0: x + L rounds to L, which is wrapped to 0 with the period put back.
	int          p = 7;
	const double w = k::wrapPeriodic(-1e-18, L, 1 / L, p);
	EXPECT_EQ(w, 0.0);
	EXPECT_EQ(p, 0);
}
