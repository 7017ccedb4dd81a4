#include "fastpath/GridCollider.hpp"
#include "fastpath/kernels/aabb_overlap.hpp"
#include <core/BodyContainer.hpp>
#include <core/InteractionContainer.hpp>
#include <core/Scene.hpp>
#include <core/Dispatching.hpp>
#include <pkg/common/Sphere.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <omp.h>
#include <sstream>
#include <stdexcept>
#include <string>

namespace yade {

YADE_PLUGIN((GridCollider));
CREATE_LOGGER(GridCollider);

namespace k = drummix::kernels;

namespace {
	// More cells than this per binned body only cost memory and empty scans (a periodic box
	// around a drum is mostly empty: the cap must not widen the cells of a packed bed).
	constexpr double maxCellsPerBody = 32;
	// Bodies at most this many times the lower-quartile extent are binned (spheres up to a size
	// ratio of 2); larger ones (facets, walls: 13 % of the paper drum's bodies, more than half of a
	// short test drum's) are tested against the cells they cover.
	constexpr double binnedExtentFactor = 2;
}

namespace {
	// Counting sort: the items with a key in [0, nKeys) grouped by key, stably; out's items of key
	// k are [start[k], start[k+1]).
	template <class T>
	void bucket(const std::vector<int>& key, const std::vector<T>& items, int nKeys, std::vector<int>& start, std::vector<T>& out)
	{
		start.assign(static_cast<size_t>(nKeys) + 1, 0);
		for (const int k : key)
			if (k >= 0 && k < nKeys) start[k + 1]++;
		for (int k = 0; k < nKeys; k++)
			start[k + 1] += start[k];
		out.resize(start[nKeys]);
		std::vector<int> next(start.begin(), start.end() - 1);
		for (size_t i = 0; i < items.size(); i++)
			if (key[i] >= 0 && key[i] < nKeys) out[next[key[i]]++] = items[i];
	}
}

void GridCollider::postLoad(GridCollider&)
{
	if (sortInterval < 0) throw std::invalid_argument("GridCollider: sortInterval=" + std::to_string(sortInterval) + " (allowed: >= 0 runs; 0: never)");
}

// As InsertionSortCollider::isActivated; the bodies' count at the last run is bounded_'s size.
bool GridCollider::isActivated()
{
	// verletDist set to 0 after a strided run: no strides from now on.
	if (!strideActive_ || !(verletDist > 0) || !newton) return true;
	fastestBodyMaxDist = newton->maxVelocitySq;
	if (fastestBodyMaxDist >= 1 || fastestBodyMaxDist == 0) return true;
	if (scene->bodies->size() != bounded_.size()) return true;
	if (scene->interactions->dirty || scene->doSort || doSort) return true;
	return false;
}

// cellDist null: the decision only, without the periods (the plain test first: see periodicIntervalsApart).
bool GridCollider::overlap(Body::id_t id1, Body::id_t id2, Vector3i* cellDist) const
{
	const Real* a0 = &minima_[3 * id1];
	const Real* a1 = &maxima_[3 * id1];
	const Real* b0 = &minima_[3 * id2];
	const Real* b1 = &maxima_[3 * id2];
	for (int ax = 0; ax < 3; ax++) {
		if (!periodic_) {
			if (!k::intervalsOverlap(a0[ax], a1[ax], b0[ax], b1[ax])) return false;
			if (cellDist) (*cellDist)[ax] = 0;
			continue;
		}
		if (!cellDist) {
			if (k::periodicIntervalsApart(a0[ax], a1[ax], b0[ax], b1[ax], invSize_[ax], overlapTolerance)) return false;
			continue;
		}
		int p = 0;
		switch (k::periodicIntervalsOverlap(a0[ax], a1[ax], b0[ax], b1[ax], invSize_[ax], overlapTolerance, p)) {
			case k::PeriodicOverlap::Apart: return false;
			case k::PeriodicOverlap::Overlap: (*cellDist)[ax] = p; break;
			case k::PeriodicOverlap::TooLarge: (*cellDist)[ax] = 0; break; // allowBiggerThanPeriod (checked at gathering)
		}
	}
	return true;
}

bool GridCollider::shouldBeErased(Body::id_t id1, Body::id_t id2, Scene*) const
{
	const Body::id_t n = static_cast<Body::id_t>(bounded_.size());
	if (id1 < 0 || id2 < 0 || id1 >= n || id2 >= n || !bounded_[id1] || !bounded_[id2]) return true;
	return !overlap(id1, id2, nullptr);
}

void GridCollider::gatherBounds()
{
	const auto&  bodies = *scene->bodies;
	const size_t nb     = bodies.size();
	minima_.assign(3 * nb, 0);
	maxima_.assign(3 * nb, 0);
	bounded_.assign(nb, 0);
	mask_.assign(nb, 0);
	standalone_.assign(nb, 0);
	periodic_ = scene->isPeriodic;
	if (periodic_) {
		if (scene->cell->hasShear())
			throw std::invalid_argument("GridCollider: the periodic cell is sheared (allowed: an orthogonal cell; use InsertionSortCollider)");
		size_ = scene->cell->getSize();
		for (int ax = 0; ax < 3; ax++)
			invSize_[ax] = 1 / size_[ax];
	}
	for (size_t id = 0; id < nb; id++) {
		const shared_ptr<Body>& b = bodies[id];
		if (!b || !b->bound) continue;
		mask_[id]          = b->groupMask;
		standalone_[id]    = b->isStandalone();
		const Vector3r& lo = b->bound->min;
		const Vector3r& hi = b->bound->max;
		for (int ax = 0; ax < 3; ax++) {
			minima_[3 * id + ax] = lo[ax];
			maxima_[3 * id + ax] = hi[ax];
			if (periodic_ && !allowBiggerThanPeriod && (hi[ax] - lo[ax]) * invSize_[ax] > Real(0.5)) {
				std::ostringstream msg;
				msg << "GridCollider: body " << id << " has bounds " << hi[ax] - lo[ax] << " m long on axis " << ax
				    << " (allowed: at most half the periodic cell, " << 0.5 * size_[ax] << " m; or set allowBiggerThanPeriod)";
				throw std::invalid_argument(msg.str());
			}
		}
		bounded_[id] = lo.allFinite() && hi.allFinite();
	}
}

void GridCollider::buildGrid()
{
	const size_t nb = bounded_.size();
	// Cell width: the extents of the binned bodies (all but the few much larger ones).
	std::vector<Real> extent(nb, 0), sorted;
	sorted.reserve(nb);
	for (size_t id = 0; id < nb; id++)
		if (bounded_[id]) sorted.push_back(extent[id] = (Vector3r::Map(&maxima_[3 * id]) - Vector3r::Map(&minima_[3 * id])).maxCoeff());
	large_.clear();
	boxes_.clear();
	if (sorted.empty()) {
		bodyCell_.assign(nb, -1);
		gridSize = Vector3i::Ones();
		cellStart_.assign(2, 0);
		return;
	}
	auto q = sorted.begin() + static_cast<long>(sorted.size() / 4);
	std::nth_element(sorted.begin(), q, sorted.end());
	const Real limit = binnedExtentFactor * *q;
	Real       h     = 0;
	for (const Real e : sorted)
		if (e <= limit) h = std::max(h, e);
	// Box lows in range for the aperiodic axes.
	Vector3r lo = Vector3r::Constant(std::numeric_limits<Real>::infinity()), hi = -lo;
	size_t   binned = 0;
	for (size_t id = 0; id < nb; id++) {
		if (!bounded_[id]) continue;
		const Vector3r mn = Vector3r::Map(&minima_[3 * id]);
		if (extent[id] > h) {
			large_.push_back(static_cast<Body::id_t>(id));
			continue;
		}
		lo = lo.cwiseMin(mn);
		hi = hi.cwiseMax(mn);
		binned++;
	}
	// Two bodies whose bounds overlap (within the tolerance on periodic axes) have lows in
	// neighbouring cells when a cell is wider than h and the tolerance; rounding is covered by the margins.
	Vector3r span;
	for (int ax = 0; ax < 3; ax++) {
		span[ax] = periodic_ ? size_[ax] : std::max(hi[ax] - lo[ax], Real(0));
		if (periodic_) lo[ax] = 0;
	}
	Real w = h * (1 + 1e-9) + (periodic_ ? 4 * overlapTolerance * span.maxCoeff() : 0) + 1e-12 * span.maxCoeff();
	if (!(w > 0)) w = 1; // every body a point at one place: a single cell
	auto cells = [&](Real width, Vector3i& n) {
		double total = 1;
		for (int ax = 0; ax < 3; ax++) {
			const double c = std::floor(span[ax] / width);
			n[ax]          = static_cast<int>(std::clamp(periodic_ ? c : c + 1, 1.0, 1e6));
			total *= n[ax];
		}
		return total;
	};
	const double maxCells = maxCellsPerBody * static_cast<double>(binned) + 64;
	double       total    = cells(w, gridSize);
	while (total > maxCells) { // sparse bodies: wider cells
		w *= std::max(1.01, std::cbrt(total / maxCells));
		total = cells(w, gridSize);
	}
	for (int ax = 0; ax < 3; ax++) {
		cellSize[ax]    = periodic_ ? size_[ax] / gridSize[ax] : w;
		invWidth_[ax] = 1 / cellSize[ax];
	}
	lo_ = lo;
	// Bin by the low corner (wrapped into the cell on periodic axes), stably by id.
	std::vector<int> cellOf;
	std::vector<Box> unsorted;
	bodyCell_.assign(nb, -1);
	cellOf.reserve(binned);
	unsorted.reserve(binned);
	for (size_t id = 0; id < nb; id++) {
		if (!bounded_[id] || extent[id] > h) continue;
		Box b { Vector3r::Map(&minima_[3 * id]), Vector3r::Map(&maxima_[3 * id]), static_cast<Body::id_t>(id) };
		int c[3];
		for (int ax = 0; ax < 3; ax++) {
			if (periodic_) {
				int        p  = 0;
				const Real wl = k::wrapPeriodic(b.lo[ax], size_[ax], invSize_[ax], p);
				b.hi[ax] -= p * size_[ax];
				b.lo[ax] = wl;
			}
			c[ax] = k::gridCell(b.lo[ax], lo_[ax], invWidth_[ax], gridSize[ax]);
		}
		cellOf.push_back((c[2] * gridSize[1] + c[1]) * gridSize[0] + c[0]);
		bodyCell_[id] = cellOf.back();
		unsorted.push_back(b);
	}
	bucket(cellOf, unsorted, gridSize[0] * gridSize[1] * gridSize[2], cellStart_, boxes_);
	nLarge = static_cast<long>(large_.size());
}

int GridCollider::wrapCell(int axis, int c) const
{
	const int n = gridSize[axis];
	return ((c % n) + n) % n;
}

void GridCollider::cellRange(int axis, Real lo, Real hi, int& first, int& count) const
{
	// A binned body that overlaps [lo, hi] has its low within a cell width below lo.
	const Real f = std::floor((lo - lo_[axis]) * invWidth_[axis]) - 1;
	const Real l = std::floor((hi - lo_[axis]) * invWidth_[axis]) + 1;
	if (periodic_) {
		if (!(l - f + 1 < gridSize[axis])) {
			first = 0, count = gridSize[axis];
			return;
		}
		first = static_cast<int>(f);
		count = static_cast<int>(l - f + 1);
		return;
	}
	const Real f0 = std::max(f, Real(0)), l0 = std::min(l, Real(gridSize[axis] - 1));
	first         = static_cast<int>(f0);
	count         = l0 >= f0 ? static_cast<int>(l0 - f0 + 1) : 0;
}

// Erase the potential interactions whose bounds parted and list the others' pairs by the smaller
// id: one pass over the container (its objects' ids side by side, loads that overlap) instead of
// a lookup in a body's map of interactions (a chain of dependent loads) for every pair found.
void GridCollider::scanInteractions(int threads)
{
	InteractionContainer& ic = *scene->interactions;
	const long            n  = static_cast<long>(ic.size());
	const Body::id_t      nb = static_cast<Body::id_t>(bounded_.size());
	pairIds_.resize(n);
	seen_.resize(n);
	seenIds_.resize(n);
#pragma omp parallel for schedule(static) num_threads(threads)
	for (long pos = 0; pos < n; pos++) {
		const shared_ptr<Interaction>& I = ic[pos];
		if (seen_[pos].get() != I.get()) { // changed since the last run (Python, a cleared container)
			seen_[pos]       = I;
			Body::id_t a = I->getId1(), b = I->getId2();
			seenIds_[pos]    = a < b ? std::make_pair(a, b) : std::make_pair(b, a);
		}
		const auto [a, b] = seenIds_[pos];
		// Out-of-range ids are InteractionContainer::erase's to reject, as in conditionalyEraseNonReal.
		// The same test as !isReal() && shouldBeErased(), the object read only for parted bounds.
		const bool erase = shouldBeErased(a, b, scene) && !I->isReal();
		pairIds_[pos]    = { a, b, erase };
	}
	// Key: the smaller id, or -1 for a pair to erase (out-of-range ids fall out of the buckets too).
	std::vector<int>        key(n);
	std::vector<Body::id_t> larger(n);
	long                    erased = 0;
	for (long pos = 0; pos < n; pos++) {
		const PairIds& p = pairIds_[pos];
		erased += p.erase;
		key[pos]    = p.erase ? -1 : p.id1;
		larger[pos] = p.id2;
	}
	bucket(key, larger, nb, partnerStart_, partners_);
	// From the last position down: the one moved into an erased place is never to be erased.
	// The list follows the container: its last moves into the erased place.
	for (long pos = n - 1; pos >= 0; pos--) {
		if (!pairIds_[pos].erase || !ic.erase(pairIds_[pos].id1, pairIds_[pos].id2, static_cast<int>(pos))) continue;
		if (pos + 1 < static_cast<long>(seen_.size())) {
			seen_[pos]    = std::move(seen_.back());
			seenIds_[pos] = seenIds_.back();
		}
		seen_.pop_back();
		seenIds_.pop_back();
	}
	nErased = erased;
}

bool GridCollider::exists(Body::id_t id1, Body::id_t id2) const
{
	for (int k = partnerStart_[id1], e = partnerStart_[id1 + 1]; k < e; k++)
		if (partners_[k] == id2) return true;
	return false;
}

// A pair whose bounds overlap, that may collide and has no interaction yet, goes to out.
void GridCollider::candidate(Body::id_t id1, Body::id_t id2, std::vector<NewPair>& out)
{
	if (id1 > id2) std::swap(id1, id2);
	// Collider::mayCollide's mask conditions first, from the array (facets of one drum all share a mask).
	const mask_t m1 = mask_[id1], m2 = mask_[id2];
	if ((m1 & m2) == 0 || (m1 == m2 && (m1 & avoidSelfInteractionMask) != 0)) return;
	// Most pairs the prefilter passes already have an interaction (a few partners in one list):
	// asked before the exact periodic test, which is then only made for the new pairs. The tests
	// are independent, so the pairs found are the same.
	if (exists(id1, id2)) return;
	Vector3i cellDist;
	if (!overlap(id1, id2, &cellDist)) return;
	// For two standalone bodies the masks were all of mayCollide: no need to read the bodies.
#ifndef YADE_MPI
	if (!(standalone_[id1] && standalone_[id2]))
#endif
	{
		const auto& bodies = *scene->bodies;
		if (!mayCollide(bodies[id1].get(), bodies[id2].get())) return;
	}
	out.push_back({ id1, id2, cellDist });
}

void GridCollider::findNewPairs(int threads)
{
	// One list per chunk of cells, then one per chunk of large bodies, taken by the threads as
	// they come (the bed fills only part of the grid: an even split of the cells left one thread
	// most of the search, under perf; the facets next to the bed have the most neighbours) and joined in
	// chunk order, so the pairs come in the grid's order for any number of threads.
	const int  nCells      = gridSize[0] * gridSize[1] * gridSize[2];
	const long nl          = static_cast<long>(large_.size());
	const int  cellChunks  = (nCells + cellsPerChunk - 1) / cellsPerChunk;
	const long largeChunks = (nl + largePerChunk - 1) / largePerChunk;
	found_.resize(static_cast<size_t>(cellChunks + largeChunks));
	for (auto& f : found_)
		f.clear();
	// Neighbour offsets per axis: -1, 0, 1, fewer where they would name a cell twice (a periodic
	// axis of 1 or 2 cells); the shift of a periodic image is then left to the exact test.
	struct Offsets {
		int  d[3];
		int  count;
		bool filter; // the prefilter's shift is known
	} offs[3];
	for (int ax = 0; ax < 3; ax++) {
		const int n = gridSize[ax];
		if (periodic_ && n == 1) offs[ax] = { { 0, 0, 0 }, 1, false };
		else if (periodic_ && n == 2)
			offs[ax] = { { 0, 1, 0 }, 2, false };
		else
			offs[ax] = { { -1, 0, 1 }, 3, true };
	}
	// The prefilter passes every pair the exact test accepts (its margin is above the tolerance).
	Vector3r slack = Vector3r::Zero();
	if (periodic_)
		for (int ax = 0; ax < 3; ax++)
			slack[ax] = 4 * overlapTolerance * size_[ax] + 1e-12 * size_[ax];

#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
	for (int k = 0; k < cellChunks; k++) {
		for (int c = k * cellsPerChunk; c < std::min(nCells, (k + 1) * cellsPerChunk); c++) {
			const int a0 = cellStart_[c], a1 = cellStart_[c + 1];
			if (a0 == a1) continue;
			auto& out = found_[k];
			// The neighbour cells along each axis, with the shift of their periodic image.
			const int at[3] = { c % gridSize[0], (c / gridSize[0]) % gridSize[1], c / (gridSize[0] * gridSize[1]) };
			int       nbr[3][3];
			Real      shift[3][3];
			int       count[3];
			for (int ax = 0; ax < 3; ax++) {
				count[ax] = 0;
				for (int o = 0; o < offs[ax].count; o++) {
					const int raw = at[ax] + offs[ax].d[o];
					if (!periodic_ && (raw < 0 || raw >= gridSize[ax])) continue;
					nbr[ax][count[ax]]   = periodic_ ? wrapCell(ax, raw) : raw;
					shift[ax][count[ax]] = (periodic_ && offs[ax].filter) ? (raw < 0 ? -size_[ax] : raw >= gridSize[ax] ? size_[ax] : 0) : 0;
					count[ax]++;
				}
			}
			for (int oz = 0; oz < count[2]; oz++)
				for (int oy = 0; oy < count[1]; oy++)
					for (int ox = 0; ox < count[0]; ox++) {
						// Each pair of cells once, from the lower index (the neighbour lists are
						// symmetric and name no cell twice); within a cell each pair of boxes once.
						const int cell = (nbr[2][oz] * gridSize[1] + nbr[1][oy]) * gridSize[0] + nbr[0][ox];
						if (cell < c) continue;
						const int b0 = cellStart_[cell], b1 = cellStart_[cell + 1];
						if (b0 == b1) continue;
						// Box j's image next to box i; axes without a known shift always pass.
						Vector3r jLo, jHi;
						for (int ax = 0, o[3] = { ox, oy, oz }; ax < 3; ax++) {
							const bool f = offs[ax].filter;
							jLo[ax]      = f ? shift[ax][o[ax]] - slack[ax] : -std::numeric_limits<Real>::infinity();
							jHi[ax]      = f ? shift[ax][o[ax]] + slack[ax] : std::numeric_limits<Real>::infinity();
						}
						for (int a = a0; a < a1; a++) {
							const Box& bi = boxes_[a];
							for (int b = (cell == c ? a + 1 : b0); b < b1; b++) {
								const Box& bj = boxes_[b];
								const bool near = (bi.lo[0] <= bj.hi[0] + jHi[0]) & (bi.hi[0] >= bj.lo[0] + jLo[0]) & (bi.lo[1] <= bj.hi[1] + jHi[1])
								        & (bi.hi[1] >= bj.lo[1] + jLo[1]) & (bi.lo[2] <= bj.hi[2] + jHi[2]) & (bi.hi[2] >= bj.lo[2] + jLo[2]);
								if (near) candidate(bi.id, bj.id, out);
							}
						}
					}
		}
	}
	// Large bodies: against the binned bodies of the cells they cover, then against each other
	// (not at all when they share one mask that avoids itself: the facets of one drum).
	bool oneSelfMask = true;
	for (long l = 0; l < nl && oneSelfMask; l++)
		oneSelfMask = mask_[large_[l]] == mask_[large_[0]] && (mask_[large_[l]] & avoidSelfInteractionMask) != 0;
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
	for (long k = 0; k < largeChunks; k++) {
		for (long l = k * largePerChunk; l < std::min(nl, (k + 1) * largePerChunk); l++) {
			auto&            out = found_[cellChunks + k];
			const Body::id_t id  = large_[l];
			int              first[3], count[3];
			std::vector<int> cells[3];
			for (int ax = 0; ax < 3; ax++) {
				cellRange(ax, minima_[3 * id + ax], maxima_[3 * id + ax], first[ax], count[ax]);
				cells[ax].resize(count[ax]);
				for (int i = 0; i < count[ax]; i++)
					cells[ax][i] = periodic_ ? wrapCell(ax, first[ax] + i) : first[ax] + i;
			}
			for (const int cz : cells[2])
				for (const int cy : cells[1])
					for (const int cx : cells[0]) {
						const int cell = (cz * gridSize[1] + cy) * gridSize[0] + cx;
						for (int b = cellStart_[cell]; b < cellStart_[cell + 1]; b++)
							candidate(id, boxes_[b].id, out);
					}
			const mask_t mask = mask_[id];
			const bool   self = (mask & avoidSelfInteractionMask) != 0;
			for (long m = oneSelfMask ? nl : l + 1; m < nl; m++)
				if (!(self && mask_[large_[m]] == mask)) candidate(id, large_[m], out); // facets of one mesh: skipped here
		}
	}
}

void GridCollider::action()
{
	numAction++;
	doSort                                   = false;
	scene->doSort                            = false;
	scene->interactions->iterColliderLastRun = -1; // erasing is done here, not by the loop
	scene->interactions->dirty               = false;
	const size_t nb                          = scene->bodies->size();
	scene->forces.addMaxId(nb);
	if (verletDist < 0) { // as InsertionSortCollider
		Real minR = std::numeric_limits<Real>::infinity();
		for (const auto& b : *scene->bodies)
			if (b && b->shape)
				if (const Sphere* s = dynamic_cast<const Sphere*>(b->shape.get())) minR = std::min(s->radius, minR);
		if (std::isinf(minR)) LOG_WARN("verletDist is set to 0 because no spheres were found; set a positive verletDist for strides.");
		verletDist = std::isinf(minR) ? 0 : std::abs(verletDist) * minR;
	}
	postLoad(*this); // (an attribute set from C++, bypassing the check)
	if (!(maxSweepFactor >= 1) || !std::isfinite(maxSweepFactor)) {
		std::ostringstream msg;
		msg << "GridCollider: maxSweepFactor=" << maxSweepFactor << " (allowed: >= 1, finite)";
		throw std::invalid_argument(msg.str());
	}
	// The dispatcher caps each sweep at sweepDist and floors it at minSweepDistFactor x sweepDist:
	// the cap raised, the floor kept where it was (both exact for a factor of 1). Where it gives
	// every body sweepDist (no run of ours before, a second in one step, no targetInterv) the cap
	// stays verletDist: else all bounds would start large and shrink slowly.
	const bool sized                    = lastRunIter_ >= 0 && scene->iter > lastRunIter_ && targetInterv > 0;
	const Real factor                   = sized ? maxSweepFactor : Real(1);
	lastRunIter_                        = scene->iter;
	boundDispatcher->scene              = scene;
	boundDispatcher->sweepDist          = factor * verletDist;
	boundDispatcher->minSweepDistFactor = minSweepDistFactor / factor;
	boundDispatcher->targetInterv       = targetInterv;
	boundDispatcher->updatingDispFactor = updatingDispFactor;
	boundDispatcher->action();
	strideActive_ = verletDist > 0;
	if (strideActive_) {
		if (!newton)
			for (const auto& e : scene->engines)
				if ((newton = YADE_PTR_DYN_CAST<NewtonIntegrator>(e))) break;
		if (!newton) throw std::runtime_error("GridCollider: verletDist > 0, but there is no NewtonIntegrator in O.engines to report displacements");
		newton->updatingDispFactor = updatingDispFactor;
	}
	gatherBounds();
	const int threads = std::max(1, omp_get_max_threads());
	scanInteractions(threads);
	buildGrid();
	findNewPairs(threads);
	// Created in the order found: the cells' chunks, then the large bodies', each in order, so
	// the same order for any number of threads.
	nNew = 0;
	for (const auto& f : found_)
		for (const NewPair& p : f) {
			auto I      = shared_ptr<Interaction>(new Interaction(p.id1, p.id2));
			I->cellDist = p.cellDist;
			if (!scene->interactions->insert(I)) continue;
			if (seen_.size() + 1 == scene->interactions->size()) { // appended last, as insert() does
				seen_.push_back(I);
				seenIds_.emplace_back(p.id1, p.id2);
			}
			nNew++;
		}
	if (sortInterval > 0 && numAction % sortInterval == 0) sortContainer();
	scene->bodies->insertedBodies.clear();
	scene->bodies->erasedBodies.clear();
	scene->bodies->checkedByCollider = true;
}

// The container by the cell of each interaction's binned body (of the smaller id if both are),
// stably (see sortInterval): a
// counting sort of the positions, then the interactions moved to their new places with their
// back-references (Interaction::linIx, which erase() reads); seen_ follows.
void GridCollider::sortContainer()
{
	InteractionContainer& ic = *scene->interactions;
	const size_t          n  = ic.size();
	if (seen_.size() != n) return; // (not mirrored: another engine inserted since; left as it is)
	const int nCells = gridSize[0] * gridSize[1] * gridSize[2];
	// The cells numbered with the axis of the most of them slowest (z on a tie): a stretch of the
	// container is then a slice across the bed's longest extent (in a long drum, a slice of its
	// length), the fewest bodies a cell row brings in.
	int axes[3] = { 2, 1, 0 };
	std::stable_sort(axes, axes + 3, [&](int a, int b) { return gridSize[a] > gridSize[b]; });
	for (size_t pos = 0; pos < n; pos++)
		if (seen_[pos].get() != ic[pos].get()) return;
	std::vector<int> bodyKey(bodyCell_.size(), -1); // once a body, not once an interaction
	for (size_t id = 0; id < bodyCell_.size(); id++)
		if (const int c = bodyCell_[id]; c >= 0) {
			const int at[3] = { c % gridSize[0], (c / gridSize[0]) % gridSize[1], c / (gridSize[0] * gridSize[1]) };
			bodyKey[id]     = (at[axes[0]] * gridSize[axes[1]] + at[axes[1]]) * gridSize[axes[2]] + at[axes[2]];
		}
	const auto cellOf = [&](Body::id_t id) { return id >= 0 && static_cast<size_t>(id) < bodyKey.size() ? bodyKey[id] : -1; };
	std::vector<int> key(n), positions(n), start, order;
	for (size_t pos = 0; pos < n; pos++) {
		const auto [a, b] = seenIds_[pos];
		const int ca = cellOf(a), cb = cellOf(b);
		key[pos]       = ca >= 0 ? ca : cb >= 0 ? cb : nCells; // neither binned: last
		positions[pos] = static_cast<int>(pos);
	}
	bucket(key, positions, nCells + 1, start, order);
	std::vector<shared_ptr<Interaction>>           moved(n);
	std::vector<std::pair<Body::id_t, Body::id_t>> movedIds(n);
	for (size_t k = 0; k < n; k++) {
		moved[k]    = std::move(seen_[order[k]]);
		movedIds[k] = seenIds_[order[k]];
	}
	{
		const std::lock_guard<std::mutex> lock(ic.drawloopmutex); // as insert() and erase(): a renderer walks the container under it
		for (size_t k = 0; k < n; k++) {
			ic[k]        = moved[k];
			ic[k]->linIx = static_cast<int>(k);
		}
	}
	seen_.swap(moved);
	seenIds_.swap(movedIds);
	nSorts++;
}

} // namespace yade
