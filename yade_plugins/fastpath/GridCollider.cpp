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

bool GridCollider::overlap(Body::id_t id1, Body::id_t id2, Vector3i& cellDist) const
{
	const Real* a0 = &minima_[3 * id1];
	const Real* a1 = &maxima_[3 * id1];
	const Real* b0 = &minima_[3 * id2];
	const Real* b1 = &maxima_[3 * id2];
	for (int ax = 0; ax < 3; ax++) {
		if (!periodic_) {
			if (!k::intervalsOverlap(a0[ax], a1[ax], b0[ax], b1[ax])) return false;
			cellDist[ax] = 0;
			continue;
		}
		int p = 0;
		switch (k::periodicIntervalsOverlap(a0[ax], a1[ax], b0[ax], b1[ax], invSize_[ax], overlapTolerance, p)) {
			case k::PeriodicOverlap::Apart: return false;
			case k::PeriodicOverlap::Overlap: cellDist[ax] = p; break;
			case k::PeriodicOverlap::TooLarge: cellDist[ax] = 0; break; // allowBiggerThanPeriod (checked at gathering)
		}
	}
	return true;
}

bool GridCollider::shouldBeErased(Body::id_t id1, Body::id_t id2, Scene*) const
{
	const Body::id_t n = static_cast<Body::id_t>(bounded_.size());
	if (id1 < 0 || id2 < 0 || id1 >= n || id2 >= n || !bounded_[id1] || !bounded_[id2]) return true;
	Vector3i cellDist;
	return !overlap(id1, id2, cellDist);
}

void GridCollider::gatherBounds()
{
	const size_t nb = scene->bodies->size();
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
	for (size_t id = 0; id < nb; id++)
		readBound(id);
}

void GridCollider::readBound(size_t id)
{
	const shared_ptr<Body>& b = (*scene->bodies)[id];
	bounded_[id]              = 0;
	if (!b || !b->bound) return;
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

// Whether this run may be partial: nothing that changes every body's situation happened since
// the last run (forced: bodies added or erased, the container cleared, a sort asked for).
bool GridCollider::partialRunAllowed(bool forced) const
{
	if (!incremental || forced || !strideActive_ || !(verletDist > 0) || lastRunIter_ < 0 || scene->iter <= lastRunIter_) return false;
	if (runsSinceFull_ + 1 >= fullRunInterval) return false;
	if (scene->bodies->size() != bounded_.size() || scene->isPeriodic != periodic_) return false;
	if (periodic_ && (scene->cell->hasShear() || scene->cell->getSize() != size_)) return false;
	return true;
}

void GridCollider::selectMoved()
{
	const auto&  bodies = *scene->bodies;
	const size_t nb     = bodies.size();
	moved_.assign(nb, 0);
	movedIds_.clear();
	for (size_t id = 0; id < nb; id++) {
		const Body* b = bodies[id].get();
		if (!b || !b->bound || !b->shape) continue;
		const Real dist = (b->state->pos - b->bound->refPos).cwiseAbs().maxCoeff();
		// Also a body whose last bounds were not finite, and a NaN displacement.
		if (bounded_[id] && dist <= movedFraction * b->bound->sweepLength) continue;
		moved_[id] = 1;
		movedIds_.push_back(static_cast<Body::id_t>(id));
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
		gridSize = Vector3i::Ones();
		cellStart_.assign(2, 0);
		boxCell_.clear();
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
		unsorted.push_back(b);
	}
	const int nCells = gridSize[0] * gridSize[1] * gridSize[2];
	bucket(cellOf, unsorted, nCells, cellStart_, boxes_);
	boxCell_.resize(boxes_.size());
	for (int c = 0; c < nCells; c++)
		std::fill(boxCell_.begin() + cellStart_[c], boxCell_.begin() + cellStart_[c + 1], c);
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
	Vector3i cellDist;
	if (!overlap(id1, id2, cellDist)) return;
	// For two standalone bodies the masks were all of mayCollide: no need to read the bodies.
#ifndef YADE_MPI
	if (!(standalone_[id1] && standalone_[id2]))
#endif
	{
		const auto& bodies = *scene->bodies;
		if (!mayCollide(bodies[id1].get(), bodies[id2].get())) return;
	}
	if (exists(id1, id2)) return;
	out.push_back({ id1, id2, cellDist });
}

void GridCollider::neighbourOffsets(Offsets offs[3], Vector3r& slack) const
{
	for (int ax = 0; ax < 3; ax++) {
		const int n = gridSize[ax];
		if (periodic_ && n == 1) offs[ax] = { { 0, 0, 0 }, 1, false };
		else if (periodic_ && n == 2)
			offs[ax] = { { 0, 1, 0 }, 2, false };
		else
			offs[ax] = { { -1, 0, 1 }, 3, true };
	}
	// The prefilter passes every pair the exact test accepts (its margin is above the tolerance).
	slack = Vector3r::Zero();
	if (periodic_)
		for (int ax = 0; ax < 3; ax++)
			slack[ax] = 4 * overlapTolerance * size_[ax] + 1e-12 * size_[ax];
}

void GridCollider::neighbours(int c, const Offsets offs[3], int nbr[3][3], Real shift[3][3], int count[3]) const
{
	const int at[3] = { c % gridSize[0], (c / gridSize[0]) % gridSize[1], c / (gridSize[0] * gridSize[1]) };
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
}

void GridCollider::coveredCells(Body::id_t id, std::vector<int> cells[3]) const
{
	for (int ax = 0; ax < 3; ax++) {
		int first = 0, count = 0;
		cellRange(ax, minima_[3 * id + ax], maxima_[3 * id + ax], first, count);
		cells[ax].resize(count);
		for (int i = 0; i < count; i++)
			cells[ax][i] = periodic_ ? wrapCell(ax, first + i) : first + i;
	}
}

namespace {
	// Whether box j's image (moved by the neighbour cell's shift, +-slack on axes where it is
	// known, any shift elsewhere) and box i may overlap: the exact test comes after.
	template <class Box>
	bool near(const Box& bi, const Box& bj, const Vector3r& jLo, const Vector3r& jHi)
	{
		return (bi.lo[0] <= bj.hi[0] + jHi[0]) & (bi.hi[0] >= bj.lo[0] + jLo[0]) & (bi.lo[1] <= bj.hi[1] + jHi[1])
		        & (bi.hi[1] >= bj.lo[1] + jLo[1]) & (bi.lo[2] <= bj.hi[2] + jHi[2]) & (bi.hi[2] >= bj.lo[2] + jLo[2]);
	}
}

void GridCollider::findNewPairs(int threads)
{
	// Per phase (binned pairs, then large bodies), per thread.
	found_.resize(2 * static_cast<size_t>(threads));
	for (auto& f : found_)
		f.clear();
	const int nCells = gridSize[0] * gridSize[1] * gridSize[2];
	// Neighbour offsets per axis: -1, 0, 1, fewer where they would name a cell twice (a periodic
	// axis of 1 or 2 cells); the shift of a periodic image is then left to the exact test.
	Offsets  offs[3];
	Vector3r slack;
	neighbourOffsets(offs, slack);

#pragma omp parallel for schedule(static) num_threads(threads)
	for (int c = 0; c < nCells; c++) {
		const int a0 = cellStart_[c], a1 = cellStart_[c + 1];
		if (a0 == a1) continue;
		auto& out = found_[omp_get_thread_num()];
		int   nbr[3][3];
		Real  shift[3][3];
		int   count[3];
		neighbours(c, offs, nbr, shift, count);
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
						for (int b = (cell == c ? a + 1 : b0); b < b1; b++)
							if (near(bi, boxes_[b], jLo, jHi)) candidate(bi.id, boxes_[b].id, out);
					}
				}
	}
	// Large bodies: against the binned bodies of the cells they cover, then against each other.
	const long nl = static_cast<long>(large_.size());
#pragma omp parallel for schedule(static) num_threads(threads)
	for (long l = 0; l < nl; l++) {
		auto&            out = found_[threads + omp_get_thread_num()];
		const Body::id_t id  = large_[l];
		std::vector<int> cells[3];
		coveredCells(id, cells);
		for (const int cz : cells[2])
			for (const int cy : cells[1])
				for (const int cx : cells[0]) {
					const int cell = (cz * gridSize[1] + cy) * gridSize[0] + cx;
					for (int b = cellStart_[cell]; b < cellStart_[cell + 1]; b++)
						candidate(id, boxes_[b].id, out);
				}
		const mask_t mask = mask_[id];
		const bool   self = (mask & avoidSelfInteractionMask) != 0;
		for (long m = l + 1; m < nl; m++)
			if (!(self && mask_[large_[m]] == mask)) candidate(id, large_[m], out); // facets of one mesh: skipped here
	}
}

// The pairs of a partial run: every pair with a moved body whose bounds overlap, each once, by the
// same tests as a full search (a pair of two moved bodies from the smaller id, or the first in
// large_), so that afterwards every overlapping pair has an interaction as after a full run.
void GridCollider::findNewPairsOfMoved(int threads)
{
	found_.resize(2 * static_cast<size_t>(threads));
	for (auto& f : found_)
		f.clear();
	const int nCells = gridSize[0] * gridSize[1] * gridSize[2];
	Offsets   offs[3];
	Vector3r  slack;
	neighbourOffsets(offs, slack);
	// The moved binned boxes, by id; the moved large bodies, by place in large_.
	std::vector<int> boxOf(bounded_.size(), -1), movedBoxes;
	for (size_t a = 0; a < boxes_.size(); a++)
		boxOf[boxes_[a].id] = static_cast<int>(a);
	for (const Body::id_t id : movedIds_)
		if (boxOf[id] >= 0) movedBoxes.push_back(boxOf[id]);
	std::vector<long> movedLarge;
	const long        nl = static_cast<long>(large_.size());
	// The large bodies that did not move, listed by the cells they are tested against (a full
	// search tests a large body against the boxes whose cell it covers: the same pairs).
	std::vector<int>        key;
	std::vector<Body::id_t> items;
	std::vector<int>        cells[3];
	for (long l = 0; l < nl; l++) {
		if (moved_[large_[l]]) {
			movedLarge.push_back(l);
			continue;
		}
		coveredCells(large_[l], cells);
		for (const int cz : cells[2])
			for (const int cy : cells[1])
				for (const int cx : cells[0]) {
					key.push_back((cz * gridSize[1] + cy) * gridSize[0] + cx);
					items.push_back(large_[l]);
				}
	}
	bucket(key, items, nCells, coverStart_, cover_);
	const long nm = static_cast<long>(movedBoxes.size());
#pragma omp parallel for schedule(static) num_threads(threads)
	for (long m = 0; m < nm; m++) {
		auto&     out = found_[omp_get_thread_num()];
		const int a   = movedBoxes[m];
		const Box bi  = boxes_[a];
		const int c   = boxCell_[a];
		int       nbr[3][3];
		Real      shift[3][3];
		int       count[3];
		neighbours(c, offs, nbr, shift, count);
		for (int oz = 0; oz < count[2]; oz++)
			for (int oy = 0; oy < count[1]; oy++)
				for (int ox = 0; ox < count[0]; ox++) {
					const int cell = (nbr[2][oz] * gridSize[1] + nbr[1][oy]) * gridSize[0] + nbr[0][ox];
					Vector3r  jLo, jHi;
					for (int ax = 0, o[3] = { ox, oy, oz }; ax < 3; ax++) {
						const bool f = offs[ax].filter;
						jLo[ax]      = f ? shift[ax][o[ax]] - slack[ax] : -std::numeric_limits<Real>::infinity();
						jHi[ax]      = f ? shift[ax][o[ax]] + slack[ax] : std::numeric_limits<Real>::infinity();
					}
					for (int b = cellStart_[cell]; b < cellStart_[cell + 1]; b++) {
						const Box& bj = boxes_[b];
						if (b == a || (moved_[bj.id] && bj.id < bi.id)) continue; // itself; a moved pair from its smaller id
						if (near(bi, bj, jLo, jHi)) candidate(bi.id, bj.id, out);
					}
				}
		for (int k = coverStart_[c]; k < coverStart_[c + 1]; k++)
			candidate(cover_[k], bi.id, out);
	}
	const long nml = static_cast<long>(movedLarge.size());
#pragma omp parallel for schedule(static) num_threads(threads)
	for (long ml = 0; ml < nml; ml++) {
		auto&            out = found_[threads + omp_get_thread_num()];
		const long       l   = movedLarge[ml];
		const Body::id_t id  = large_[l];
		std::vector<int> covered[3];
		coveredCells(id, covered);
		for (const int cz : covered[2])
			for (const int cy : covered[1])
				for (const int cx : covered[0]) {
					const int cell = (cz * gridSize[1] + cy) * gridSize[0] + cx;
					for (int b = cellStart_[cell]; b < cellStart_[cell + 1]; b++)
						candidate(id, boxes_[b].id, out);
				}
		const mask_t mask = mask_[id];
		const bool   self = (mask & avoidSelfInteractionMask) != 0;
		for (long m = 0; m < nl; m++) {
			if (m == l || (moved_[large_[m]] && m < l)) continue;
			if (!(self && mask_[large_[m]] == mask)) candidate(id, large_[m], out);
		}
	}
}

Vector2i GridCollider::checkPairs()
{
	if (bounded_.size() != scene->bodies->size())
		throw std::runtime_error("GridCollider.checkPairs: bodies were added or erased since the last run (allowed: right after a run)");
	// The container's pairs as they are (no erasure), and the potential ones whose bounds parted.
	InteractionContainer&   ic = *scene->interactions; // (its operator[] is not const)
	const long              n  = static_cast<long>(ic.size());
	std::vector<int>        key(n);
	std::vector<Body::id_t> larger(n);
	int                     parted = 0;
	for (long pos = 0; pos < n; pos++) {
		const Interaction& I = *ic[pos];
		const Body::id_t   a = std::min(I.getId1(), I.getId2()), b = std::max(I.getId1(), I.getId2());
		key[pos]             = a;
		larger[pos]          = b;
		parted += !I.isReal() && shouldBeErased(a, b, scene);
	}
	bucket(key, larger, static_cast<int>(bounded_.size()), partnerStart_, partners_);
	const int threads = std::max(1, omp_get_max_threads());
	buildGrid();
	findNewPairs(threads);
	int missing = 0;
	for (const auto& f : found_)
		missing += static_cast<int>(f.size());
	return Vector2i(missing, parted);
}

void GridCollider::action()
{
	numAction++;
	// What makes this run a full one, read before the flags are reset.
	const bool forced = doSort || scene->doSort || scene->interactions->dirty || !scene->bodies->insertedBodies.empty()
	        || !scene->bodies->erasedBodies.empty();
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
	if (!(maxSweepFactor >= 1) || !std::isfinite(maxSweepFactor)) {
		std::ostringstream msg;
		msg << "GridCollider: maxSweepFactor=" << maxSweepFactor << " (allowed: >= 1, finite)";
		throw std::invalid_argument(msg.str());
	}
	if (incremental && (!(movedFraction > 0 && movedFraction <= 1) || fullRunInterval < 1)) {
		std::ostringstream msg;
		msg << "GridCollider: movedFraction=" << movedFraction << " (allowed: 0 < movedFraction <= 1), fullRunInterval=" << fullRunInterval
		    << " (allowed: >= 1)";
		throw std::invalid_argument(msg.str());
	}
	// The dispatcher caps each sweep at sweepDist and floors it at minSweepDistFactor x sweepDist:
	// the cap raised, the floor kept where it was (both exact for a factor of 1). Where it gives
	// every body sweepDist (no run of ours before, a second in one step, no targetInterv) the cap
	// stays verletDist: else all bounds would start large and shrink slowly.
	const bool partial                  = partialRunAllowed(forced);
	const bool sized                    = lastRunIter_ >= 0 && scene->iter > lastRunIter_ && targetInterv > 0;
	const Real factor                   = sized ? maxSweepFactor : Real(1);
	lastRunIter_                        = scene->iter;
	boundDispatcher->scene              = scene;
	boundDispatcher->sweepDist          = factor * verletDist;
	boundDispatcher->minSweepDistFactor = minSweepDistFactor / factor;
	boundDispatcher->targetInterv       = targetInterv;
	boundDispatcher->updatingDispFactor = updatingDispFactor;
	if (partial) {
		selectMoved();
		const auto& bodies = *scene->bodies;
		const long  nm     = static_cast<long>(movedIds_.size());
#pragma omp parallel for schedule(static)
		for (long m = 0; m < nm; m++)
			boundDispatcher->processBody(bodies[movedIds_[m]]);
		for (const Body::id_t id : movedIds_)
			readBound(id);
		nMoved = nm;
		numPartial++;
		runsSinceFull_++;
	} else {
		boundDispatcher->action();
		runsSinceFull_ = 0;
	}
	strideActive_ = verletDist > 0;
	if (strideActive_) {
		if (!newton)
			for (const auto& e : scene->engines)
				if ((newton = YADE_PTR_DYN_CAST<NewtonIntegrator>(e))) break;
		if (!newton) throw std::runtime_error("GridCollider: verletDist > 0, but there is no NewtonIntegrator in O.engines to report displacements");
		newton->updatingDispFactor = updatingDispFactor;
	}
	if (!partial) {
		gatherBounds();
		nMoved = std::count(bounded_.begin(), bounded_.end(), 1);
	}
	const int threads = std::max(1, omp_get_max_threads());
	scanInteractions(threads);
	buildGrid();
	if (partial) findNewPairsOfMoved(threads);
	else
		findNewPairs(threads);
	// Created in the order found: per phase, thread 0's first, each thread's cells or large
	// bodies in order (static schedule), so the same order for any number of threads.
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
	scene->bodies->insertedBodies.clear();
	scene->bodies->erasedBodies.clear();
	scene->bodies->checkedByCollider = true;
}

} // namespace yade
