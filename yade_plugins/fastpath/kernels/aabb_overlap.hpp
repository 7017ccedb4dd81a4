// Overlap of two axis-aligned bounds along one axis, plain or periodic. The periodic test is
// InsertionSortCollider::spatialOverlapPeri's arithmetic for one axis (YADE
// pkg/common/InsertionSortCollider.cpp), so GridCollider decides every pair as that collider
// does. Header-only, no YADE dependency.
#pragma once
#include <cmath>

namespace drummix::kernels {

// [min1, max1] and [min2, max2] overlap (touching counts) on an aperiodic axis.
template <typename Real> bool intervalsOverlap(Real min1, Real max1, Real min2, Real max2) { return min1 <= max2 && max1 >= min2; }

enum class PeriodicOverlap { Apart, Overlap, TooLarge };

// On a periodic axis of length 1/invSize: do the intervals overlap for some image of interval 2,
// and which? On Overlap, *period* is the number of periods to add to body 2 to bring it next to
// body 1 (Interaction::cellDist's component). TooLarge: an interval spans more than half the
// period, so the image is not unique. tolerance is relative to the period [-]: a pair within it
// counts as overlapping (a false positive only costs a potential contact).
template <typename Real>
PeriodicOverlap periodicIntervalsOverlap(Real min1, Real max1, Real min2, Real max2, Real invSize, Real tolerance, int& period)
{
	// Positions relative to max1, in periods; body 1 covers [shiftedMin, 1] of a body-1-centred period.
	const Real lmin       = (min2 - max1) * invSize;
	const Real lmax       = (max2 - max1) * invSize;
	const Real shiftedMin = (min1 - max1) * invSize + Real(1);
	if ((lmax - lmin) > Real(0.5) || shiftedMin < 0) return PeriodicOverlap::TooLarge;
	const int p = int(std::floor(lmax));
	if ((lmin - p) <= tolerance) { // around 0, on the + side
		period = -p;
		return PeriodicOverlap::Overlap;
	}
	if ((lmax - p + tolerance) >= shiftedMin) { // around 1, on the - side
		period = -p - 1;
		return PeriodicOverlap::Overlap;
	}
	return PeriodicOverlap::Apart;
}

// Whether periodicIntervalsOverlap would say Apart (TooLarge counts as not apart), deciding
// first with the plain test: intervals that overlap as they lie overlap for the period 0 image,
// and the periodic arithmetic agrees to the last bit (its differences and scalings are monotonic
// in the bounds). Most pairs a collider keeps still overlap as they lie: one comparison each.
template <typename Real> bool periodicIntervalsApart(Real min1, Real max1, Real min2, Real max2, Real invSize, Real tolerance)
{
	if (intervalsOverlap(min1, max1, min2, max2)) return false;
	int period = 0;
	return periodicIntervalsOverlap(min1, max1, min2, max2, invSize, tolerance, period) == PeriodicOverlap::Apart;
}

// The grid cell (0..n-1) of coordinate x on an axis starting at lo with cells of width w; values
// outside are clamped (rounding at the top edge, or a body outside an aperiodic grid's range).
template <typename Real> int gridCell(Real x, Real lo, Real invWidth, int n)
{
	const Real c = std::floor((x - lo) * invWidth);
	if (!(c >= 0)) return 0;
	if (c >= Real(n - 1)) return n - 1;
	return int(c);
}

// x wrapped into [0, size) on a periodic axis, and the number of periods taken off.
template <typename Real> Real wrapPeriodic(Real x, Real size, Real invSize, int& period)
{
	const Real k = std::floor(x * invSize);
	period       = int(k);
	Real w       = x - k * size;
	if (w >= size) { // rounding just below a period boundary
		w -= size;
		period++;
	}
	if (w < 0) {
		w += size;
		period--;
	}
	return w;
}

} // namespace drummix::kernels
