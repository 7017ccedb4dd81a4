#include "fastpath/VerletInteractionLoop.hpp"
#include "common/ForceArrays.hpp"
#include "common/Arena.hpp"
#include "fastpath/LeanNewtonIntegrator.hpp"
#include <core/Scene.hpp>
#include "fastpath/KnownEngines.hpp"
#include "fastpath/kernels/facet_plane.hpp"
#include <pkg/common/Facet.hpp>
#include <pkg/common/Sphere.hpp>
#include <pkg/dem/Ig2_Facet_Sphere_ScGeom.hpp>
#include <pkg/dem/Ig2_Sphere_Sphere_ScGeom.hpp>
#include <algorithm>
#include <boost/smart_ptr/make_shared.hpp>
#include <cmath>
#include <cstdint>
#include <exception>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <typeinfo>
#ifdef YADE_OPENMP
#include <omp.h>
#endif

namespace yade {

YADE_PLUGIN((VerletInteractionLoop));
CREATE_LOGGER(VerletInteractionLoop);

namespace {
	size_t functorCount(const InteractionLoop& l)
	{
		return l.geomDispatcher->functors.size() + l.physDispatcher->functors.size() + l.lawDispatcher->functors.size();
	}
	// The functors whose arithmetic the list repeats: exactly these classes, not subclasses.
	template <class T, class B> T* exactly(B* f) { return f && typeid(*f) == typeid(T) ? static_cast<T*>(f) : nullptr; }
	// Ask for every cache line of [p, p + bytes), for writing (a hint: no effect on results).
	inline void prefetchLines(const void* p, size_t bytes)
	{
		const auto first = reinterpret_cast<uintptr_t>(p) & ~uintptr_t(63);
		for (uintptr_t l = first, end = reinterpret_cast<uintptr_t>(p) + bytes; l < end; l += 64)
			__builtin_prefetch(reinterpret_cast<const void*>(l), 1);
	}

}

// Copies (exact: plain values) of the fused contacts' geometry and physics, side by side in the
// order of the list; the interactions and the list take the copies, the originals are freed.
// Between rebuilds only a few contacts are new: the block is made again only once more than an
// eighth of the fused contacts' objects are outside it (new contacts' own objects are scattered)
// or out of the visiting order: a contact whose object lies before the previous one's in the
// block (a collider that reorders the container, GridCollider.sortInterval, makes many of them
// so; an erased place taken by the last interaction, one; a new 2 MiB block of the arena at a
// lower address, one a block).
void VerletInteractionLoop::compactFused()
{
	size_t fusedCount = 0, outside = 0;
	if (const auto* current = static_cast<const drummix::Arena*>(arena_.get())) {
		const void* last = nullptr; // the previous fused contact's geometry in the block
		for (const auto& e : entries_) {
			if (!isFused(e.kind)) continue;
			fusedCount++;
			if (!current->owns(e.geom) || !current->owns(e.phys)) {
				outside++;
				continue;
			}
			outside += last && std::less<const void*>()(e.geom, last);
			last = e.geom;
		}
	}
	if (arena_ && outside * 8 <= fusedCount) return;
	auto arena = std::make_shared<drummix::Arena>();
	for (auto& e : entries_) {
		if (!isFused(e.kind)) continue;
		const shared_ptr<Interaction>& I = snapshot_[e.at];
		// ScGeom's copy constructor would bind radius1/radius2 (references) to the original's
		// members: construct, then assign (its operator= copies every value).
		auto g = boost::allocate_shared<ScGeom>(drummix::ArenaAllocator<ScGeom>(arena));
		*g     = *static_cast<const ScGeom*>(e.geom);
		auto p = fusedFunctors_[e.fusedFunctors].law->copyPhys(*e.phys, arena);
		I->geom = g;
		I->phys = p;
		e.geom  = g.get();
		e.phys  = p.get();
		held_[e.at] = { std::move(g), std::move(p) };
	}
	arena_ = arena;
	nCompactions++;
}

void VerletInteractionLoop::postLoad(VerletInteractionLoop&)
{
	if (syncInterval < 1) throw std::invalid_argument("VerletInteractionLoop.syncInterval=" + std::to_string(syncInterval) + " (allowed: >= 1 steps)");
}

void VerletInteractionLoop::flushAfterPause()
{
	if (!recordsHeld_) return;
	lateFlushes++;
	flushRecords();
}

// A rebuild's records: one per fused entry whose law has one, in the list's order (the order
// the pass streams them in), all the rebuild's laws' records in one stride.
void VerletInteractionLoop::assignRecords()
{
	recordStride_ = 0;
	for (const auto& f : fusedFunctors_)
		if (f.law) recordStride_ = std::max(recordStride_, (f.law->recordBytes() + 7) / 8);
	nRecords_ = 0;
	size_t fusedCount = 0;
	for (const auto& e : entries_)
		fusedCount += isFused(e.kind);
	records_.resize(fusedCount * recordStride_);
	recordNormals_.resize(fusedCount);
	for (auto& e : entries_)
		if (isFused(e.kind)) e.record = newRecord(e);
}

unsigned VerletInteractionLoop::newRecord(const Entry& e)
{
	// The first record sets the stride if the rebuild had none (after O.load no contact is fused
	// until its first visit: the functor caches are not saved); after that, an entry whose law
	// came between rebuilds and needs more stays on its objects.
	const size_t need = (fusedFunctors_[e.fusedFunctors].law->recordBytes() + 7) / 8;
	if (nRecords_ == 0) recordStride_ = std::max(recordStride_, need);
	if (need == 0 || need > recordStride_) return noRecord;
	const auto i = static_cast<unsigned>(nRecords_++);
	if (records_.size() < nRecords_ * recordStride_) {
		records_.resize(nRecords_ * recordStride_);
		recordNormals_.resize(nRecords_);
	}
	return i;
}

void VerletInteractionLoop::loadRecord(const Entry& e)
{
	fusedFunctors_[e.fusedFunctors].law->loadRecord(*e.phys, recordAt(e.record));
	recordNormals_[e.record] = static_cast<const ScGeom*>(e.geom)->normal;
}

void VerletInteractionLoop::storeRecord(const Entry& e)
{
	fusedFunctors_[e.fusedFunctors].law->storeRecord(recordAt(e.record), *e.phys);
	static_cast<ScGeom*>(e.geom)->normal = recordNormals_[e.record];
}

// The objects' carried state from the records (their outputs are written by the step that
// follows, on the objects): before a rebuild reads or copies them, and before any step on them.
void VerletInteractionLoop::flushRecords()
{
	if (!recordsHeld_) return;
	for (const auto* list : { &entries_, &extra_ })
		for (const Entry& e : *list)
			if (isFused(e.kind) && e.record != noRecord) storeRecord(e);
	recordsHeld_ = false;
}

bool VerletInteractionLoop::canUseVerlet()
{
	if (!verlet || !callbacks.empty() || loopOnSortedInteractions) return false;
	// Colliders that leave erasing unseen interactions to the loop are not handled.
	if (scene->interactions->iterColliderLastRun >= 0) return false;
	// The out-of-reach test relies on a known collider (Colliders.hpp) re-running, before this engine, as soon
	// as a body has moved by its sweep length along any axis.
	// (Only at the top level of O.engines: inside a ParallelEngine the order is not known.)
	collider_  = nullptr;
	bool found = false;
	for (const auto& e : scene->engines) {
		if (e.get() == this) {
			found = true;
			break;
		}
		if (e && colliderRuns(*e) >= 0) collider_ = e.get();
	}
	// A dead collider no longer re-runs when bodies move: every potential contact must be checked.
	return found && collider_ != nullptr && !collider_->dead;
}

// In a quiet step the container changed only if the collider ran.
bool VerletInteractionLoop::listsStale(bool quiet) const
{
	return keyScene_ != scene || keyIter_ + 1 != scene->iter || keyFuse_ != fuse || !sameDetectionFactors() || keyColliderRuns_ != colliderRuns(*collider_)
	        || keyBodies_ != scene->bodies->size() || keyFunctors_ != functorCount(*this) || (scene->isPeriodic && keyHSize_ != scene->cell->hSize)
	        || (!quiet && !sameInteractions());
}

// In a quiet step the bodies moved only in the integrator's step and in DrumRotationEngines: take
// the motions the integrator left (if it is the only one, and comes after this engine, so it
// wrote them in the previous iteration) and read the drum engines' bodies again. Asks the
// integrator for the next step's motions either way.
bool VerletInteractionLoop::takeMotion(bool quiet, LeanNewtonIntegrator* lean)
{
	if (!lean) return false;
	lean->publishMotion();
	// Outside a quiet step the cached states may be gone (bodies erased from Python).
	if (!quiet || !lean->takeMotion(scene, scene->iter - 1, motion_) || motion_.size() != scene->bodies->size()) return false;
	for (const auto& e : scene->engines) {
		const std::vector<Body::id_t>* ids = e && !e->dead ? drivenBodies(*e) : nullptr;
		if (!ids) continue;
		for (const Body::id_t id : *ids)
			if (id >= 0 && static_cast<size_t>(id) < state_.size() && state_[id]) motion_[id] = FusedLaw::motion(*state_[id]);
	}
	return true;
}

LeanNewtonIntegrator* VerletInteractionLoop::leanIntegratorAfter() const
{
	LeanNewtonIntegrator* lean        = nullptr;
	int                   integrators = 0;
	bool                  after       = false;
	for (const auto& e : scene->engines) {
		if (e.get() == this) after = true;
		if (!e || e->dead || !dynamic_cast<const NewtonIntegrator*>(e.get())) continue;
		integrators++;
		lean = after ? leanIntegrator(*e) : nullptr;
	}
	return integrators == 1 ? lean : nullptr;
}

// Erasing one interaction and creating another keeps the count: compare the container itself.
// The snapshot holds every listed interaction, so no address can be reused meanwhile.
bool VerletInteractionLoop::sameInteractions() const
{
	auto& c = *scene->interactions;
	if (c.size() != snapshot_.size()) return false;
	for (size_t i = 0; i < snapshot_.size(); i++)
		if (snapshot_[i].get() != c[i].get()) return false;
	return true;
}

// The candidates' reach comes from their functor's factor, which Python may change between steps.
bool VerletInteractionLoop::sameDetectionFactors() const
{
	for (const auto& f : detectionFactors_)
		if (f.first->interactionDetectionFactor != f.second) return false;
	return true;
}

int VerletInteractionLoop::shiftIndex(const Vector3i& cellDist, const Matrix3r& cellHsize)
{
	for (size_t k = 0; k < shifts_.size(); k++)
		if (shifts_[k].cellDist == cellDist) return static_cast<int>(k);
	shifts_.push_back({ cellDist, scene->isPeriodic ? Vector3r(cellHsize * cellDist.cast<Real>()) : Vector3r::Zero(), Vector3r::Zero() });
	return static_cast<int>(shifts_.size() - 1);
}

void VerletInteractionLoop::rebuild(bool skipFar, int threads)
{
	// Between collider runs most interactions keep their place in the container: their shared
	// pointers move from the last lists instead of being copied (an atomic add on a scattered
	// control block each, the largest cost of a rebuild), and the rest are released at the end.
	flushRecords(); // the entries about to be dropped hold the fused contacts' state
	std::vector<shared_ptr<Interaction>> lastSnapshot;
	std::vector<std::pair<shared_ptr<IGeom>, shared_ptr<IPhys>>> lastHeld;
	lastSnapshot.swap(snapshot_);
	lastHeld.swap(held_);
	entries_.clear();
	shifts_.clear();
	fusedFunctors_.clear();
	physBytes_ = 0;
	fusedLaws_.clear(); // (a freed law's address may be reused by another functor)
	detectionFactors_.clear();
	for (auto& list : changed_)
		list.clear(); // every entry is classified anew
	for (auto& list : changedCandidates_)
		list.clear();
	candidates_.clear();
	extra_.clear();
	retired_ = 0;
	nSkipped                  = 0;
	const Matrix3r cellHsize  = scene->isPeriodic ? scene->cell->hSize : Matrix3r::Zero();
	const size_t   size       = scene->interactions->size();
	shiftIndex(Vector3i::Zero(), cellHsize); // index 0: no shift
	entries_.reserve(size);
	snapshot_.resize(size);
	held_.resize(size);
	// (a small container on one thread: a guess, not measured, that a region costs more there
	// than it saves; tests/python/test_verlet_loop.py's two-thread drum lists ~1600 interactions,
	// and so runs the parallel rebuild)
	constexpr size_t parallelFrom = 1024;
	if (size < parallelFrom) threads = 1;
	gatherRebuildBodies(threads);
	const auto known = [&](Body::id_t id) { return validId(id, rebuildBodies_.size()) ? rebuildBodies_[id] : RebuildBody(); };
	// Each thread classifies one contiguous range of the container; the ranges' lists are then
	// joined in order, so the lists are those of one thread.
	rebuildParts_.resize(std::max(threads, 1));
	// The first range's lists are the lists themselves (nothing to copy on one thread).
	rebuildParts_[0].entries.swap(entries_);
	rebuildParts_[0].candidates.swap(candidates_);
#ifdef YADE_OPENMP
#pragma omp parallel for schedule(static) num_threads(threads)
#endif
	for (int t = 0; t < threads; t++) {
		RebuildPart& part = rebuildParts_[t];
		part.entries.clear();
		part.candidates.clear();
		part.skipped = 0;
		Tables       tables(*this, threads > 1);
		const size_t end = size * (t + 1) / threads;
		for (size_t i = size * t / threads; i < end; i++) {
			const shared_ptr<Interaction>& I = (*scene->interactions)[i];
			// Each interaction object is a cache miss of its own: ask for one well ahead (every line
			// read here: cellDist lies beyond the first two, and was the wait of shiftIndex).
			if (i + 16 < end) {
				const Interaction* ahead = (*scene->interactions)[i + 16].get();
				__builtin_prefetch(ahead);
				__builtin_prefetch(reinterpret_cast<const char*>(ahead) + 64);
				__builtin_prefetch(&ahead->cellDist);
				__builtin_prefetch(&ahead->functorCache);
			}
			const bool sameAsLast = i < lastSnapshot.size() && lastSnapshot[i].get() == I.get();
			if (sameAsLast) snapshot_[i] = std::move(lastSnapshot[i]);
			else
				snapshot_[i] = I;
			Entry e;
			e.I   = I.get();
			e.at  = static_cast<unsigned>(i);
			e.id1 = I->getId1();
			e.id2 = I->getId2();
			Vector3r shift2;
			e.shift = tables.shift(I->cellDist, cellHsize, shift2);
			if (!classify(e, *I, known(e.id1), known(e.id2), shift2, skipFar, tables)) {
				part.skipped++;
				continue;
			}
			if (isFused(e.kind)) {
				if (sameAsLast && i < lastHeld.size() && lastHeld[i].first.get() == e.geom && lastHeld[i].second.get() == e.phys)
					held_[i] = std::move(lastHeld[i]);
				else
					held_[i] = { I->geom, I->phys };
			}
			if (e.kind == Kind::Candidate) part.candidates.push_back(candidateOf(e));
			else
				part.entries.push_back(e);
		}
	}
	entries_.swap(rebuildParts_[0].entries);
	candidates_.swap(rebuildParts_[0].candidates);
	nSkipped = rebuildParts_[0].skipped;
	for (int t = 1; t < threads; t++) {
		const RebuildPart& part = rebuildParts_[t];
		entries_.insert(entries_.end(), part.entries.begin(), part.entries.end());
		candidates_.insert(candidates_.end(), part.candidates.begin(), part.candidates.end());
		nSkipped += part.skipped;
	}
	if (compact) compactFused();
	assignRecords();
	lastSnapshot.clear(); // the interactions no longer listed (erased ones, most of them) go now
	lastHeld.clear();
	keyScene_        = scene;
	keyFuse_         = fuse;
	keyColliderRuns_ = colliderRuns(*collider_);
	keyBodies_       = scene->bodies->size();
	keyFunctors_     = functorCount(*this);
	keyHSize_        = cellHsize;
	nRebuilds++;
}

// How the list takes one interaction (e's identity fields set): fused, candidate, facet or full;
// false: a potential sphere contact out of reach until the next collider run (skipFar only).
bool VerletInteractionLoop::classify(Entry& e, Interaction& I, const RebuildBody& b1, const RebuildBody& b2, const Vector3r& shift2, bool skipFar,
                                     Tables& tables)
{
	if (fuse && I.isReal() && b1.shaped && b2.shaped) {
		const auto* ss  = exactly<const Ig2_Sphere_Sphere_ScGeom>(I.functorCache.geom.get());
		const auto* fs  = exactly<const Ig2_Facet_Sphere_ScGeom>(I.functorCache.geom.get());
		FusedLaw*   law = tables.law(I.functorCache.constLaw.get());
		// A facet contact's interaction has the facet first (swapped when it was made real);
		// the Hertzian variant's radius factor is private to the functor: left to it.
		const bool facetPair = fs && !fs->hertzian && b1.facet && b2.sphere;
		if ((ss || facetPair) && law && I.functorCache.phys && I.phys && exactly<ScGeom>(I.geom.get())
		    && law->fuses(*I.phys, *I.functorCache.phys)) {
			e.fusedFunctors = tables.functorsOf({ ss, ss ? nullptr : fs, law });
			e.kind          = ss ? Kind::Fused : Kind::FusedFacet;
			e.readsI        = true;
			e.geom          = I.geom.get();
			e.phys          = I.phys.get();
		}
	} else if (!I.isReal() && b1.shaped && b2.shaped && b1.bounded && b2.bounded && I.functorCache.geomExists) {
		bool swap = false;
		if (!I.functorCache.geom) { // resolved as InteractionLoop would on the first visit
			I.functorCache.geom = geomDispatcher->getFunctor2D(Body::byId(e.id1, scene)->shape, Body::byId(e.id2, scene)->shape, swap);
			if (!I.functorCache.geom) I.functorCache.geomExists = false;
		}
		const auto* ss = swap ? nullptr : exactly<const Ig2_Sphere_Sphere_ScGeom>(I.functorCache.geom.get());
		if (ss) {
			const Real r1 = b1.radius, r2 = b2.radius;
			// The functor squares factor * (r1 + r2): a negative factor (YADE scripts use -1) acts as its magnitude.
			const Real reach = std::abs(ss->interactionDetectionFactor) * (r1 + r2);
			tables.detectionFactor(ss);
			// Until the collider runs again each centre stays within sweepLength of refPos per axis.
			const Real nearest = (b2.refPos + shift2 - b1.refPos).norm() - std::sqrt(Real(3)) * (b1.sweepLength + b2.sweepLength);
			if (skipFar && nearest > reach * (1 + 1e-9)) return false;
			// A hair wider than the functor's test: borderline pairs go to the functor, which decides.
			e.reach2 = std::pow(ss->interactionDetectionFactor * (r1 + r2), 2) * (1 + 1e-12);
			e.kind   = Kind::Candidate;
		} else if (const auto* fs = swap ? nullptr : exactly<const Ig2_Facet_Sphere_ScGeom>(I.functorCache.geom.get());
		           fs && b1.facet && b2.sphere) {
			e.kind          = Kind::Facet; // body 1 is the facet (the functor was found without swapping)
			e.readsI        = true;
			e.fusedFunctors = tables.functorsOf({ nullptr, fs, nullptr });
		} else if (swap) {
			I.functorCache.geom.reset(); // leave the swap to the visit, as InteractionLoop does it
		}
	}
	return true;
}

namespace {
	// The per-thread lists of one step, merged in order (and emptied): `all` is a member, so that
	// a step allocates nothing.
	template <class T> void mergeSorted(std::vector<std::vector<T>>& lists, std::vector<T>& all)
	{
		all.clear();
		for (auto& list : lists) {
			all.insert(all.end(), list.begin(), list.end());
			list.clear();
		}
		std::sort(all.begin(), all.end());
	}
}

// The entry a rebuild would make now of the interaction at container position `at`, from the
// bodies as they are now (not the rebuild's gathered copy: Python may have changed them since);
// a fused contact's objects are held from here on.
VerletInteractionLoop::Entry VerletInteractionLoop::entryNow(unsigned at, const Matrix3r& cellHsize)
{
	const auto&  bodies = *scene->bodies;
	const auto   known  = [&](Body::id_t id) { return validId(id, bodies.size()) ? rebuildBody(bodies[id]) : RebuildBody(); };
	Interaction& I      = *snapshot_[at];
	Entry        e;
	e.I     = &I;
	e.at    = at;
	e.id1   = I.getId1(); // as a rebuild reads them: the visit may have swapped the bodies
	e.id2   = I.getId2();
	e.shift = shiftIndex(I.cellDist, cellHsize);
	Tables tables(*this, false);
	classify(e, I, known(e.id1), known(e.id2), shifts_[e.shift].shift2, /*skipFar*/ false, tables);
	if (isFused(e.kind)) {
		held_[at] = { I.geom, I.phys };
		e.record  = newRecord(e);
		// (records the truth: this contact's is its objects, from the full visit that made it)
		if (recordsHeld_ && e.record != noRecord) loadRecord(e);
	}
	nReclassified++;
	return e;
}

// Entries whose contact began or ended in the step (see changed_), classified again as a rebuild
// would take them now, in list order.
void VerletInteractionLoop::reclassify()
{
	mergeSorted(changed_, changedAll_);
	if (changedAll_.empty()) return;
	fusedLaws_.clear(); // the law functors may have changed since the rebuild (a freed one's address reused)
	const Matrix3r cellHsize = scene->isPeriodic ? scene->cell->hSize : Matrix3r::Zero();
	for (const long i : changedAll_)
		entryOf(i) = entryNow(entryOf(i).at, cellHsize);
}

// The candidates visited in the step (hits), classified again as a rebuild would take them now:
// a candidate still (its record updated), or, a contact having begun, an entry of extra_ at its
// place in the order (the candidate retired).
void VerletInteractionLoop::reclassifyCandidates()
{
	mergeSorted(changedCandidates_, changedCandidatesAll_);
	if (changedCandidatesAll_.empty()) return;
	fusedLaws_.clear();
	const Matrix3r cellHsize = scene->isPeriodic ? scene->cell->hSize : Matrix3r::Zero();
	for (const unsigned c : changedCandidatesAll_) {
		CandidatePair& pair = candidates_[c];
		const Entry    e    = entryNow(pair.at, cellHsize);
		if (e.kind == Kind::Candidate) {
			pair = candidateOf(e);
			continue;
		}
		pair.reach2 = -1;
		retired_++;
		const auto at = std::lower_bound(extra_.begin(), extra_.end(), e.at, [](const Entry& x, unsigned a) { return x.at < a; });
		extra_.insert(at, e);
	}
}

// The candidates within reach in this step (the functor's test, a hair wider), in list order:
// each thread takes one contiguous share, so their hits concatenate in order.
// Thread t's share of the candidates (of `threads`), into threadHits_[t].
void VerletInteractionLoop::checkCandidates(int t, int threads)
{
	const long                 nc     = static_cast<long>(candidates_.size());
	const Vector3r* const      pos    = positions_.data();
	const Shift* const         shifts = shifts_.data();
	const CandidatePair* const pairs  = candidates_.data();
	std::vector<unsigned>&     hits   = threadHits_[t];
	const long end = nc * (t + 1) / threads;
	for (long c = nc * t / threads; c < end; c++) {
		const CandidatePair& p = pairs[c];
		if (withinReach(p.reach2, pos[p.id1], pos[p.id2], shifts[p.shift].shift2) && p.reach2 >= 0) // (< 0: retired)
			hits.push_back(static_cast<unsigned>(c));
	}
}

// extra_ and the hits, merged by their position in the container.
void VerletInteractionLoop::mergeSide()
{
	side_.clear();
	size_t j = 0, h = 0;
	while (j < extra_.size() || h < hits_.size()) {
		const bool takeExtra = h == hits_.size() || (j < extra_.size() && extra_[j].at < candidates_[hits_[h]].at);
		if (takeExtra) {
			side_.push_back({ extra_[j].at, static_cast<int>(j) });
			j++;
		} else {
			side_.push_back({ candidates_[hits_[h]].at, -static_cast<int>(hits_[h]) - 1 });
			h++;
		}
	}
}

// What a rebuild reads of each body, read once per body rather than once per interaction.
VerletInteractionLoop::RebuildBody VerletInteractionLoop::rebuildBody(const shared_ptr<Body>& b)
{
	RebuildBody r;
	if (!b || !b->shape || b->isClump()) return r;
	r.shaped = true;
	r.facet  = exactly<Facet>(b->shape.get()) != nullptr;
	r.sphere = exactly<Sphere>(b->shape.get()) != nullptr;
	// Any Sphere, as the sphere-sphere functor takes subclasses too.
	if (const Sphere* sp = dynamic_cast<const Sphere*>(b->shape.get())) r.radius = sp->radius;
	if (b->bound) {
		r.bounded     = true;
		r.refPos      = b->bound->refPos;
		r.sweepLength = b->bound->sweepLength;
	}
	return r;
}

void VerletInteractionLoop::gatherRebuildBodies(int threads)
{
	const auto& bodies = *scene->bodies;
	const long  nb     = static_cast<long>(bodies.size());
	rebuildBodies_.resize(nb);
#ifdef YADE_OPENMP
#pragma omp parallel for schedule(static) num_threads(threads)
#endif
	for (long id = 0; id < nb; id++)
		rebuildBodies_[id] = rebuildBody(bodies[id]);
}

// The law functors are few: one cross-cast each per rebuild, not one per interaction.
FusedLaw* VerletInteractionLoop::fusedLaw(LawFunctor* f)
{
	if (!f) return nullptr;
	for (const auto& [functor, law] : fusedLaws_)
		if (functor == f) return law;
	FusedLaw* law = dynamic_cast<FusedLaw*>(f);
	fusedLaws_.emplace_back(f, law);
	return law;
}

unsigned short VerletInteractionLoop::functorsIndex(const FusedFunctors& f)
{
	size_t k = 0;
	while (k < fusedFunctors_.size() && (fusedFunctors_[k].ss != f.ss || fusedFunctors_[k].fs != f.fs || fusedFunctors_[k].law != f.law))
		k++;
	if (k == fusedFunctors_.size()) {
		fusedFunctors_.push_back(f);
		if (f.law) physBytes_ = std::max(physBytes_, f.law->physBytes());
	}
	return static_cast<unsigned short>(k);
}

int VerletInteractionLoop::Tables::shift(const Vector3i& cellDist, const Matrix3r& cellHsize, Vector3r& shift2)
{
	for (const auto& [d, found] : shifts)
		if (d == cellDist) {
			shift2 = found.second;
			return found.first;
		}
	std::unique_lock<std::mutex> lock(loop.tablesMutex_, std::defer_lock);
	if (locked) lock.lock();
	const int k = loop.shiftIndex(cellDist, cellHsize);
	shift2      = loop.shifts_[k].shift2;
	shifts.push_back({ cellDist, { k, shift2 } });
	return k;
}

unsigned short VerletInteractionLoop::Tables::functorsOf(const FusedFunctors& f)
{
	for (const auto& [g, k] : functors)
		if (g.ss == f.ss && g.fs == f.fs && g.law == f.law) return k;
	std::unique_lock<std::mutex> lock(loop.tablesMutex_, std::defer_lock);
	if (locked) lock.lock();
	const unsigned short k = loop.functorsIndex(f);
	functors.push_back({ f, k });
	return k;
}

FusedLaw* VerletInteractionLoop::Tables::law(LawFunctor* f)
{
	for (const auto& [functor, fused] : laws)
		if (functor == f) return fused;
	std::unique_lock<std::mutex> lock(loop.tablesMutex_, std::defer_lock);
	if (locked) lock.lock();
	FusedLaw* fused = loop.fusedLaw(f);
	laws.push_back({ f, fused });
	return fused;
}

void VerletInteractionLoop::Tables::detectionFactor(const Ig2_Sphere_Sphere_ScGeom* ss)
{
	if (std::find(factors.begin(), factors.end(), ss) != factors.end()) return;
	factors.push_back(ss);
	std::unique_lock<std::mutex> lock(loop.tablesMutex_, std::defer_lock);
	if (locked) lock.lock();
	auto& all = loop.detectionFactors_;
	if (std::none_of(all.begin(), all.end(), [ss](const auto& f) { return f.first == ss; })) all.emplace_back(ss, ss->interactionDetectionFactor);
}

// Ig2_Facet_Sphere_ScGeom::go up to the update of the geometry, with the same arithmetic in the
// same order: Apart where the functor returns false without touching anything (not a contact
// and not real), Contact with the global normal and the overlap, Defer where the functor would
// change its own shrinkFactor (and warn): it is then left to do so.
VerletInteractionLoop::FacetTest VerletInteractionLoop::facetGeometry(const Entry& e, bool isReal, Vector3r& normalOut, Real& penetrationDepth) const
{
	const State*                   s1           = state_[e.id1];
	const Facet*                   facet        = facet_[e.id1];
	const Ig2_Facet_Sphere_ScGeom& fs           = *fusedFunctors_[e.fusedFunctors].fs;
	const Real                     sphereRadius = radius_[e.id2];
	if (!facet || !sphere_[e.id2] || !s1) return FacetTest::Defer;
	const Matrix3r& facetAxisT = facetAxisT_[e.id1];
	const Matrix3r  facetAxis  = facetAxisT.transpose();
	const Vector3r cl         = facetAxis * (motion_[e.id2].pos + shifts_[e.shift].shift2 - s1->se3.position);
	Vector3r       normal     = facet->normal;
	Real           L          = normal.dot(cl);
	if (L < 0) {
		normal = -normal;
		L      = -L;
	}
	if (L > sphereRadius && !isReal) return FacetTest::Apart;
	Vector3r        cp = cl - L * normal;
	const Vector3r* ne = facet->ne;
	Real            bm = ne[0].dot(cp);
	int             m  = 0;
	for (int i = 1; i < 3; ++i) {
		const Real b = ne[i].dot(cp);
		if (bm < b) {
			bm = b;
			m  = i;
		}
	}
	const Real sh  = sphereRadius * fs.shrinkFactor;
	const Real icr = facet->icr - sh;
	if (icr < 0) return FacetTest::Defer;
	if (bm < icr) {
		penetrationDepth = sphereRadius - L;
		normal.normalize();
	} else {
		cp = cp + ne[m] * (icr - bm);
		if (cp.dot(ne[(m - 1 < 0) ? 2 : m - 1]) > icr) cp = facet->vu[m] * (facet->vl[m] - sh);
		else if (cp.dot(ne[m = (m + 1 > 2) ? 0 : m + 1]) > icr)
			cp = facet->vu[m] * (facet->vl[m] - sh);
		normal          = cl - cp;
		const Real norm = normal.norm();
		normal /= norm;
		penetrationDepth = sphereRadius - norm;
	}
	if (!(penetrationDepth > 0 || isReal)) return FacetTest::Apart;
	normalOut = facetAxisT * normal;
	return FacetTest::Contact;
}

// facetGeometry's first test on the facet's plane of this step (the kernel's margin: only pairs
// certainly apart are decided here, the others go to the exact test).
bool VerletInteractionLoop::planeApart(const Entry& e) const
{
	const FacetPlane& f = facetPlanes_[e.id1];
	return drummix::kernels::certainlyBeyondPlane(f.normal, f.normalL1, f.pos, Vector3r(motion_[e.id2].pos + shifts_[e.shift].shift2), radius_[e.id2]);
}

VerletInteractionLoop::Gathered VerletInteractionLoop::gatherBodies(bool rebuilding, int threads)
{
	const size_t nb  = scene->bodies->size();
	const Real   nan = std::numeric_limits<Real>::quiet_NaN();
	if (rebuilding) {
		state_.assign(nb, nullptr);
		shape_.assign(nb, nullptr);
		sphere_.assign(nb, nullptr);
		facet_.assign(nb, nullptr);
		facetIds_.clear();
		facetAxisT_.resize(nb);
		facetPlanes_.resize(nb);
		radius_.assign(nb, nan);
		for (size_t id = 0; id < nb; id++) {
			const shared_ptr<Body>& b = (*scene->bodies)[id];
			if (!b) continue;
			state_[id]  = b->state.get();
			shape_[id]  = b->shape.get();
			sphere_[id] = dynamic_cast<const Sphere*>(b->shape.get());
			facet_[id]  = dynamic_cast<const Facet*>(b->shape.get());
			if (facet_[id]) facetIds_.push_back(static_cast<Body::id_t>(id));
		}
	}
	motion_.resize(nb);
	dynamic_.resize(nb);
	int changed = 0, moved = 0;
	// Every body is read through several scattered objects: the threads share the bodies.
#ifdef YADE_OPENMP
#pragma omp parallel for schedule(static) reduction(| : changed, moved) num_threads(threads)
#endif
	for (long id = 0; id < static_cast<long>(nb); id++) {
		// Each body's objects are apart on the heap: fetch them a few bodies ahead.
		if (id + 8 < static_cast<long>(nb)) {
			__builtin_prefetch((*scene->bodies)[id + 8].get());
			if (const State* s = state_[id + 8]) {
				__builtin_prefetch(&s->se3);
				__builtin_prefetch(&s->angVel);
				__builtin_prefetch(&s->inertia);
			}
			if (sphere_[id + 8]) __builtin_prefetch(&sphere_[id + 8]->radius);
		}
		if (id + 4 < static_cast<long>(nb)) {
			if (const Body* a = (*scene->bodies)[id + 4].get(); a && a->bound) __builtin_prefetch(&a->bound->refPos);
		}
		const shared_ptr<Body>& b = (*scene->bodies)[id];
		if (!b) {
			changed |= state_[id] != nullptr; // erased since the rebuild
			motion_[id].pos = Vector3r::Constant(nan);
			continue;
		}
		if (b->shape.get() != shape_[id]) {
			changed = 1; // replaced from Python
			continue;
		}
		// A State replaced (from Python, or moved by LeanNewtonIntegrator into its block) changes
		// nothing in the list: only this pointer is kept, and its values are read below.
		state_[id] = b->state.get();
		motion_[id]  = FusedLaw::motion(*b->state);
		dynamic_[id] = b->isDynamic();
		if (sphere_[id]) {
			// Radii grown or shrunk since the rebuild (utils.growParticles does not run the collider).
			changed |= sphere_[id]->radius != radius_[id] && !rebuilding;
			radius_[id] = sphere_[id]->radius;
		}
		// The out-of-reach test assumes what makes NewtonIntegrator trigger the collider: no sphere
		// (only sphere pairs are left out) farther than its sweep length from refPos along an axis.
		// Spheres moved otherwise (from Python, by another integrator) break it for a step.
		if (sphere_[id] && b->bound) {
			const Real d = (motion_[id].pos - b->bound->refPos).cwiseAbs().maxCoeff();
			moved |= d != 0 && !(d < b->bound->sweepLength);
		}
	}
	Gathered out;
	out.changed = changed != 0;
	out.moved   = moved != 0;
	return out;
}

// A real sphere-sphere contact: Ig2_Sphere_Sphere_ScGeom::go on an existing geometry, then the
// law, in the same order of operations (results are bit-identical to the functor path).
template <bool Records> void VerletInteractionLoop::fused(Entry& e, Vector3r* forces, Vector3r* torques, int thread, bool load)
{
	namespace k = drummix::kernels;
	const auto&          m1 = motion_[e.id1];
	const auto&          m2 = motion_[e.id2];
	const Shift&         sh = shifts_[e.shift];
	const FusedFunctors& f  = fusedFunctors_[e.fusedFunctors];
	const Real           r1 = radius_[e.id1], r2 = radius_[e.id2];
	FusedLaw::Geometry   geo;
	geo.normal            = (m2.pos + sh.shift2) - m1.pos;
	const Real norm       = geo.normal.norm();
	geo.normal /= norm;
	geo.penetrationDepth = r1 + r2 - norm;
	geo.contactPoint     = m1.pos + (r1 - 0.5 * geo.penetrationDepth) * geo.normal;
	geo.radius1          = r1;
	geo.radius2          = r2;
	// ScGeom::precompute on an existing geometry (isNew false).
	const Vector3r relVel = f.ss->avoidGranularRatcheting ? k::incidentVelocityNoRatcheting(r1, r2, geo.penetrationDepth, geo.normal, m1, m2, sh.shiftVel)
	                                                      : k::incidentVelocity(geo.contactPoint, m1, m2, sh.shift2, sh.shiftVel);
	frameAndLaw<Records>(e, geo, relVel, forces, torques, thread, load);
}

// The rest of ScGeom::precompute on an existing geometry (the frame change to the new normal),
// then the law; a contact that ends goes back to the dispatchers.
template <bool Records>
DRUMMIX_HOT_INLINE void
VerletInteractionLoop::frameAndLaw(Entry& e, FusedLaw::Geometry& geo, const Vector3r& relVel, Vector3r* forces, Vector3r* torques, int thread, bool load)
{
	const auto&  m1 = motion_[e.id1];
	const auto&  m2 = motion_[e.id2];
	const Shift& sh = shifts_[e.shift];
	auto*        g  = static_cast<ScGeom*>(e.geom);
	if (Records && load) loadRecord(e);
	Vector3r&  prevNormal = Records ? recordNormals_[e.record] : g->normal;
	const auto u          = drummix::kernels::tangentUpdate(prevNormal, geo.normal, m1.angVel, m2.angVel, relVel, scene->dt);
	prevNormal            = geo.normal;
	geo.shearInc          = u.shearIncrement;
	if (!Records) {
		g->contactPoint     = geo.contactPoint;
		g->penetrationDepth = geo.penetrationDepth;
		g->radius1          = geo.radius1;
		g->radius2          = geo.radius2;
		g->shearInc         = geo.shearInc;
	}
	const FusedLaw::Pair pair {
		e.id1, e.id2, &m1, &m2, dynamic_[e.id1] != 0, dynamic_[e.id2] != 0, sh.shift2, sh.shiftVel, forces, torques, &u, thread
	};
	FusedLaw* law = fusedFunctors_[e.fusedFunctors].law;
	if (!(Records ? law->contactRecord(geo, recordAt(e.record), pair) : law->contact(g, e.phys, pair))) {
		scene->interactions->requestErase(e.I);
		e.kind = Kind::Full; // a potential contact again: the dispatchers take it from here
	}
}

// A real facet-sphere contact: Ig2_Facet_Sphere_ScGeom::go on an existing geometry, then the law;
// false: left to the full visit (on the objects: a record's state is put back into them first).
template <bool Records> bool VerletInteractionLoop::fusedFacet(Entry& e, Vector3r* forces, Vector3r* torques, int thread, bool load)
{
	namespace k = drummix::kernels;
	FusedLaw::Geometry geo;
	if (facetGeometry(e, /*isReal*/ true, geo.normal, geo.penetrationDepth) != FacetTest::Contact) {
		if (Records && !load) storeRecord(e);
		return false;
	}
	const auto&  m1 = motion_[e.id1];
	const auto&  m2 = motion_[e.id2];
	const Shift& sh = shifts_[e.shift];
	const Real   r  = radius_[e.id2];
	geo.contactPoint = m2.pos + sh.shift2 - (r - 0.5 * geo.penetrationDepth) * geo.normal;
	geo.radius1      = 2 * r;
	geo.radius2      = r;
	// ScGeom::precompute on an existing geometry, without the ratcheting correction (sphere pairs only).
	const Vector3r relVel = k::incidentVelocity(geo.contactPoint, m1, m2, sh.shift2, sh.shiftVel);
	frameAndLaw<Records>(e, geo, relVel, forces, torques, thread, load);
	return true;
}

// Into the container's summed arrays (addForceUnsynced): ForceContainer::sync() adds the
// threads' own arrays to those, so nothing is lost if other engines add forces, and when none
// does, the step needs no sync at all. The arrays are first sized for every body.
void VerletInteractionLoop::addThreadForces(int threads, int first)
{
	const long      nb = static_cast<long>(threadForces_.size()) > first ? static_cast<long>(threadForces_[first].size()) : 0;
	ForceContainer& fc = scene->forces;
#ifdef YADE_OPENMP
	if (nb > 0) {
		fc.addMaxId(static_cast<Body::id_t>(nb - 1));
		fc.syncSizesOfContainers();
	}
#pragma omp parallel for schedule(static) num_threads(threads)
#endif
	for (long id = 0; id < nb; id++) {
		Vector3r f = Vector3r::Zero(), m = Vector3r::Zero();
		for (size_t t = first; t < threadForces_.size(); t++) {
			f += threadForces_[t][id];
			m += threadTorques_[t][id];
			threadForces_[t][id] = threadTorques_[t][id] = Vector3r::Zero();
		}
		const auto i = static_cast<Body::id_t>(id);
#ifdef YADE_OPENMP
		if (f != Vector3r::Zero()) fc.addForceUnsynced(i, f);
		if (m != Vector3r::Zero()) fc.addTorqueUnsynced(i, m);
#else
		if (f != Vector3r::Zero()) fc.addForce(i, f);
		if (m != Vector3r::Zero()) fc.addTorque(i, m);
#endif
	}
}

// The laws' per-body terms that need every contact of the step (rolling friction).
void VerletInteractionLoop::finishLaws(bool gathered)
{
	// On the Verlet path the step's states and dynamic flags are in the loop's arrays (gathered,
	// or kept in a quiet step, in which nothing replaces a State or changes a flag).
	const FusedLaw::BodyArrays arrays { state_.data(), dynamic_.data(), state_.size() };
	const bool                 valid = gathered && state_.size() == dynamic_.size() && state_.size() == scene->bodies->size();
	FusedLaw::finishSteps(scene, *lawDispatcher, valid ? &arrays : nullptr);
}

// One interaction, exactly as InteractionLoop::action treats it.
void VerletInteractionLoop::visit(const shared_ptr<Interaction>& I, const Matrix3r& cellHsize)
{
	const shared_ptr<Body>& b1_ = Body::byId(I->getId1(), scene);
	const shared_ptr<Body>& b2_ = Body::byId(I->getId2(), scene);
	if (!b1_ || !b2_) {
		scene->interactions->requestErase(I);
		return;
	}
	if (b1_->isClump() || b2_->isClump()) return;
	if (!I->functorCache.geomExists) return;
	if (!b1_->shape || !b2_->shape) return;
	bool swap = false;
	if (!I->functorCache.geom) {
		I->functorCache.geom = geomDispatcher->getFunctor2D(b1_->shape, b2_->shape, swap);
		if (!I->functorCache.geom) {
			I->functorCache.geomExists = false;
			return;
		}
	}
	if (swap) I->swapOrder();
	const shared_ptr<Body>& b1      = swap ? b2_ : b1_;
	const shared_ptr<Body>& b2      = swap ? b1_ : b2_;
	const bool              wasReal = I->isReal();
	const Vector3r          shift2  = scene->isPeriodic ? Vector3r(cellHsize * I->cellDist.cast<Real>()) : Vector3r::Zero();
	if (!I->functorCache.geom->go(b1->shape, b2->shape, *b1->state, *b2->state, shift2, /*force*/ false, I)) {
		if (wasReal) {
			LOG_WARN("IGeomFunctor returned false on existing interaction!");
			scene->interactions->requestErase(I);
		}
		return;
	}
	if (!I->functorCache.phys) I->functorCache.phys = physDispatcher->getFunctor2D(b1->material, b2->material, swap);
	if (!I->functorCache.phys)
		throw std::runtime_error(
		        "Undefined or ambiguous IPhys dispatch for types " + b1->material->getClassName() + " and " + b2->material->getClassName() + ".");
	I->functorCache.phys->go(b1->material, b2->material, I);
	if (!wasReal) I->iterMadeReal = scene->iter;
	if (!I->functorCache.constLaw) {
		I->functorCache.constLaw = lawDispatcher->getFunctor2D(I->geom, I->phys, swap);
		if (!I->functorCache.constLaw) {
			LOG_FATAL(
			        "None of given Law2 functors can handle interaction #" << I->getId1() << "+" << I->getId2() << ", types geom:" << I->geom->getClassName()
			                                                              << " and phys:" << I->phys->getClassName());
			exit(1);
		}
	}
	if (!I->functorCache.constLaw->go(I->geom, I->phys, I.get())) scene->interactions->requestErase(I);
}

void VerletInteractionLoop::action()
{
	if (!canUseVerlet()) {
		flushRecords();
		keyScene_ = nullptr; // lists are rebuilt when the Verlet path resumes
		watch_.forget();
		InteractionLoop::action();
		finishLaws(false);
		nVisited = scene->interactions->size();
		nChecked = 0;
		return;
	}
	lawDispatcher->scene  = scene;
	physDispatcher->scene = scene;
	geomDispatcher->scene = scene;
	geomDispatcher->updateScenePtr();
	physDispatcher->updateScenePtr();
	lawDispatcher->updateScenePtr();

	int threads = 1;
#ifdef YADE_OPENMP
	threads = ompThreads > 0 ? std::min(ompThreads, omp_get_max_threads()) : omp_get_max_threads();
#endif
	const bool quiet = watch_.quiet(scene, this);
	const bool stale = listsStale(quiet);
	// Python may have run since a step on the records and read older objects (O.pause() within
	// that step): the records are the state; the objects get it before anything reads them.
	if (!quiet) flushAfterPause();
	const long rebuildsBefore = nRebuilds;
	if (stale) rebuild(true, threads);
	keyIter_ = scene->iter;
	LeanNewtonIntegrator* const lean = leanIntegratorAfter(); // (a scan of the engines: once a step)
	if (takeMotion(quiet && !stale, lean)) motionSteps++;
	else {
		const Gathered found = gatherBodies(stale, threads);
		if (found.changed || (found.moved && nSkipped > 0)) {
			rebuild(!found.moved, threads); // a moved body: check every potential sphere pair this step
			gatherBodies(true, threads);
		}
	}
	// The entries whose contact began or ended in the last step, now (where a rebuild would take
	// them: after whatever ran in between, Python included), unless the lists were just rebuilt.
	reclassify();
	reclassifyCandidates();
	quietSteps += quiet;
	// On the records only between collider runs (a rebuild's step writes the objects), and only
	// if nothing can read the objects before this engine's next step.
	const bool records = compactState && recordStride_ > 0 && nRecords_ > 0 && quiet && nRebuilds == rebuildsBefore && !scene->trackEnergy
	        && sinceObjects_ < syncInterval && watch_.unseen(scene, this) && lean != nullptr;
	if (!records) flushRecords();
	const bool load = records && !recordsHeld_; // each record from its objects first
	// Fused entries whose interaction was reset (erased from Python, by another engine) go to the
	// full visit, as InteractionLoop sees them; in a quiet step nothing else has touched them.
	const bool guard = !quiet;

	const Matrix3r cellHsize = scene->isPeriodic ? scene->cell->hSize : Matrix3r::Zero();
	for (auto& sh : shifts_)
		sh.shiftVel = scene->isPeriodic ? scene->cell->intrShiftVel(sh.cellDist) : Vector3r::Zero();
	const long n = static_cast<long>(entries_.size());
	long       visited = 0, checked = 0, nfused = 0, nfacets = 0;
	// A step ended by an exception (a functor's error; on one thread: OpenMP ends the run) leaves
	// nothing of itself behind: the next step may be this iteration again, after Python changed
	// the scene (the laws' prepared step and unapplied shares, this thread's sink).
	struct Unwinding {
		Scene*               scene;
		const LawDispatcher& laws;
		const int            before = std::uncaught_exceptions();
		~Unwinding()
		{
			if (std::uncaught_exceptions() <= before) return;
			FusedLaw::sink = {};
			FusedLaw::finishSteps(scene, laws, nullptr);
		}
	} unwinding { scene, *lawDispatcher };
	// The step's set-up, in one parallel region: the laws' (the facets' vertices) on one thread
	// while the others take the loop's, then the candidates, which read the positions. Its parts
	// are independent: each gives the same values on any thread.
	const size_t nbPos = motion_.size();
	positions_.resize(nbPos);
	if (threadHits_.size() < static_cast<size_t>(threads)) threadHits_.resize(threads);
	for (int t = 0; t < threads; t++)
		threadHits_[t].clear(); // (a team smaller than asked for leaves the rest empty)
#ifdef YADE_OPENMP
#pragma omp parallel num_threads(threads)
#endif
	{
#ifdef YADE_OPENMP
#pragma omp single nowait
#endif
		FusedLaw::beginSteps(scene, *lawDispatcher);
		// Each facet's rotation, as Ig2_Facet_Sphere_ScGeom computes it per contact, once a step: its
		// potential contacts (several a facet) all read the same matrix (orientations do not change
		// within the loop).
		const long nFacets = static_cast<long>(facetIds_.size());
#ifdef YADE_OPENMP
#pragma omp for schedule(dynamic, 128) nowait
#endif
		for (long k = 0; k < nFacets; k++) {
			const Body::id_t id = facetIds_[k];
			if (const State* s = state_[id]) {
				facetAxisT_[id]  = s->se3.orientation.toRotationMatrix();
				const Vector3r n = facetAxisT_[id] * facet_[id]->normal;
				facetPlanes_[id] = { s->se3.position, n, n.cwiseAbs().sum() };
			} else
				facetPlanes_[id] = {}; // a zero normal: never apart (the exact test defers)
		}
		// The positions the candidates read, side by side.
#ifdef YADE_OPENMP
#pragma omp for schedule(dynamic, 1024)
#endif
		for (long id = 0; id < static_cast<long>(nbPos); id++)
			positions_[id] = motion_[id].pos;
#ifdef YADE_OPENMP
		checkCandidates(omp_get_thread_num(), omp_get_num_threads());
#else
		checkCandidates(0, 1);
#endif
	}
	// The candidates first (their hits are few), then one pass over the entries with the hits and
	// extra_ visited at their places.
	hits_.clear();
	for (int t = 0; t < threads; t++)
		hits_.insert(hits_.end(), threadHits_[t].begin(), threadHits_[t].end());
	mergeSide();
	checked += static_cast<long>(candidates_.size()) - retired_;
	// Contacts of the cohesive law sum their forces and torques per thread (ForceContainer::addForce
	// writes shared flags and checks sizes on every call), added to scene->forces after the loop,
	// in InteractionLoop's order on one thread.
	const size_t nb = scene->bodies->size();
	// The first thread's go straight into the container's summed arrays instead (what
	// addForceUnsynced adds to): after ForceResetter these hold zeros, so each body's sum is the
	// same bits as summed apart and added after the loop; on one thread there is then no pass
	// over every body after the loop, on more it adds the other threads' arrays only.
	const ForceArrays summed = summedForceArrays(scene->forces, nb);
	Vector3r *const directForces = summed.forces, *const directTorques = summed.torques;
	const int firstArray = directForces ? 1 : 0; // the per-thread arrays in use
	threadForces_.resize(threads);
	threadTorques_.resize(threads);
	changed_.resize(threads);
	changedCandidates_.resize(threads);
	for (int t = 0; t < threads; t++) {
		const size_t size = t < firstArray ? 0 : nb;
		threadForces_[t].resize(size, Vector3r::Zero()); // zeroed by addThreadForces()
		threadTorques_[t].resize(size, Vector3r::Zero());
	}
	// chunks of 512 entries: contiguous runs of the compacted block per thread (static, guided and
	// chunks of 64 measured alike within this machine's noise; session 26, fixed contiguous shares
	// of equal work: 0.84x and 0.99x, without and with the container sorted); each chunk also visits the side
	// visits whose position falls in its range.
	constexpr long chunk  = 512;
	const long     chunks = std::max<long>(1, (n + chunk - 1) / chunk);
	const auto     sideFrom = [this](unsigned at) {
                return std::lower_bound(side_.begin(), side_.end(), at, [](const Side& s, unsigned a) { return s.at < a; });
	};
#ifdef YADE_OPENMP
#pragma omp parallel num_threads(threads)
#endif
	{
#ifdef YADE_OPENMP
		const int t = omp_get_thread_num();
#else
		const int t = 0;
#endif
		Vector3r* const forces  = t < firstArray ? directForces : threadForces_[t].data();
		Vector3r* const torques = t < firstArray ? directTorques : threadTorques_[t].data();
		// The law's own go() (contacts visited in full) adds to the same arrays, on this thread,
		// for the duration of the loop only.
		FusedLaw::sink = { forces, torques };
		std::vector<long>&     changed           = changed_[t];
		std::vector<unsigned>& changedCandidates = changedCandidates_[t];
		long                   myVisited = 0, myChecked = 0, myFused = 0, myFacets = 0;
		// One interaction visited in full, as InteractionLoop does; true: to be classified again.
		const auto full = [&](Kind before, unsigned at) {
			myVisited++;
			const shared_ptr<Interaction>& I = snapshot_[at];
			const bool wasReal = I->isReal(), resolved = static_cast<bool>(I->functorCache.geom);
			visit(I, cellHsize);
			// A contact that began or ended, or whose functors were only now found (the cache is
			// not saved: every contact after O.load): the fast path may take it from the next step on.
			return before != Kind::Full || I->iterMadeReal == scene->iter || wasReal != I->isReal() || (!resolved && I->functorCache.geom);
		};
		const auto entry = [&](Entry& e, long tag) {
			const Kind before = e.kind;
			switch (e.kind) {
				case Kind::Fused:
					if (records && e.record != noRecord) {
						myFused++;
						fused<true>(e, forces, torques, t, load);
						if (e.kind != Kind::Fused) changed.push_back(tag);
						return;
					}
					if (!guard || (e.I->geom.get() == e.geom && e.I->phys.get() == e.phys)) {
						myFused++;
						fused<false>(e, forces, torques, t, false);
						if (e.kind != Kind::Fused) changed.push_back(tag); // the contact ended
						return;
					}
					e.kind = Kind::Full;
					break;
				case Kind::Candidate:
					myChecked++;
					if (!withinReach(e.reach2, motion_[e.id1].pos, motion_[e.id2].pos, shifts_[e.shift].shift2)) return;
					e.kind = Kind::Full;
					break;
				case Kind::FusedFacet:
					if (records && e.record != noRecord ? fusedFacet<true>(e, forces, torques, t, load)
					                                    : (!guard || (e.I->geom.get() == e.geom && e.I->phys.get() == e.phys)) && fusedFacet<false>(e, forces, torques, t, false)) {
						myFused++;
						myFacets++;
						if (e.kind != Kind::FusedFacet) changed.push_back(tag);
						return;
					}
					e.kind = Kind::Full;
					break;
				case Kind::Facet: {
					myChecked++;
					// Real since the rebuild: visited in full. Otherwise the functor is only called
					// for an overlap, where it makes the contact. In a quiet step a facet entry is
					// not real: one the functor made real was classified again before this step, and
					// nothing else touched the interactions (so its object is not read).
					if (guard && e.I->isReal()) break;
					Vector3r normal;
					Real     depth;
					if (planeApart(e) || facetGeometry(e, false, normal, depth) == FacetTest::Apart) return;
					break;
				}
				case Kind::Full: break;
			}
			if (full(before, e.at)) changed.push_back(tag);
		};
		const auto side = [&](const Side& s) {
			if (s.index >= 0) entry(extra_[s.index], -static_cast<long>(s.index) - 1);
			else {
				const auto c = static_cast<unsigned>(-(s.index + 1));
				full(Kind::Candidate, candidates_[c].at); // (always true: it was a candidate)
				changedCandidates.push_back(c);
			}
		};
#ifdef YADE_OPENMP
#pragma omp for schedule(dynamic, 1) nowait
#endif
		for (long c = 0; c < chunks; c++) {
			const long begin = c * chunk, end = std::min(n, begin + chunk);
			auto       s     = c == 0 ? side_.begin() : sideFrom(entries_[begin].at);
			const auto sEnd  = c == chunks - 1 ? side_.end() : sideFrom(entries_[end].at);
			for (long i = begin; i < end; i++) {
				// Fused and facet entries read one field of the interaction (is it still this contact? is it
				// real?): fetch it ahead, the objects are scattered on the heap.
				if (i + 16 < n && guard && entries_[i + 16].readsI) __builtin_prefetch(&entries_[i + 16].I->geom);
				// A fused contact's geometry and physics (several cache lines each, all read and
				// written), or its record: asked for a few contacts ahead, for writing, every line.
				if (i + 4 < n && isFused(entries_[i + 4].kind)) {
					const Entry& ahead = entries_[i + 4];
					if (records && ahead.record != noRecord && !load) {
						prefetchLines(recordAt(ahead.record), recordStride_ * sizeof(double));
						prefetchLines(&recordNormals_[ahead.record], sizeof(Vector3r));
					} else {
						prefetchLines(ahead.geom, sizeof(ScGeom));
						prefetchLines(ahead.phys, physBytes_);
					}
				}
				for (; s != sEnd && s->at < entries_[i].at; ++s)
					side(*s);
				entry(entries_[i], i);
			}
			for (; s != sEnd; ++s)
				side(*s);
		}
#ifdef YADE_OPENMP
#pragma omp critical
#endif
		{
			visited += myVisited;
			checked += myChecked;
			nfused += myFused;
			nfacets += myFacets;
		}
		FusedLaw::sink = {};
	}
	if (threads > firstArray) addThreadForces(threads, firstArray);
	finishLaws(true);
	recordsHeld_ = records;
	sinceObjects_ = records ? sinceObjects_ + 1 : 0;
	recordSteps += records;
	nFused       = nfused;
	nFusedFacets = nfacets;
	nVisited = visited;
	nChecked = checked;
	watch_.mark(scene, this);
}

} // namespace yade
