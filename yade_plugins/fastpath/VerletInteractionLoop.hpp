// InteractionLoop with a Verlet list for sphere-sphere pairs that are only potential contacts.
#pragma once
#include "physics/FusedLaw.hpp"
#include "fastpath/StepWatch.hpp"
#include <core/InteractionLoop.hpp>
#include <memory>
#include <mutex>
#include <vector>

namespace yade {

class Sphere;
class Facet;
class Shape;
class Ig2_Sphere_Sphere_ScGeom;
class Ig2_Facet_Sphere_ScGeom;
class LeanNewtonIntegrator;

class VerletInteractionLoop : public InteractionLoop {
public:
	void action() override;
	void postLoad(VerletInteractionLoop&); // checks syncInterval
	// The compact state into the objects after a step on it that the run stops after, unforeseen
	// (KnownEngines' recordsToObjects: LeanNewtonIntegrator, at the end of its step).
	void flushAfterPause();

private:
	// One interaction to visit, in the container's order (so forces are summed in the same order
	// as by InteractionLoop). Kept small (56 bytes): the loop streams through all of them each step.
	// A rebuild lists the sphere-sphere candidates apart (candidates_); an entry becomes a
	// Candidate only when its contact ends between rebuilds.
	enum class Kind : char {
		Full,      // through the dispatchers, as InteractionLoop
		Candidate, // sphere-sphere potential contact, checked against the position array first
		Facet,     // facet-sphere potential contact, checked with the functor's geometry first
		Fused,     // real sphere-sphere contact of a FusedLaw, in one pass
		FusedFacet // real facet-sphere contact of a FusedLaw, in one pass
	};
	static constexpr unsigned noRecord = ~0u; // Entry::record of an entry without one
	struct Entry {
		Interaction*         I;                // owned by snapshot_
		IGeom*               geom = nullptr;   // Fused: the contact's own geometry and physics,
		IPhys*               phys = nullptr;   // kept alive by held_ (no address reuse)
		Body::id_t           id1, id2;
		Real                 reach2 = -1;      // Candidate: squared reach of the functor's test
		int                  shift  = 0;       // index into shifts_ (periodic image of body 2)
		unsigned             at     = 0;       // index into snapshot_ (the interaction's shared_ptr)
		unsigned short       fusedFunctors = 0; // Fused, FusedFacet, Facet: index into fusedFunctors_
		Kind                 kind   = Kind::Full;
		bool                 readsI = false;   // Fused, Facet: the interaction is read (prefetch hint, never written in the loop)
		unsigned             record = noRecord; // Fused, FusedFacet: its record in the compact state, if its law has one
	};
	static_assert(sizeof(Entry) <= 56, "the loop streams through every entry each step: keep them small");
	static bool isFused(Kind k) { return k == Kind::Fused || k == Kind::FusedFacet; }
	// A candidate's test (the functor's, a hair wider): false only for a pair certainly apart, so
	// NaN (an erased body) counts as within reach and goes to the full visit, which erases.
	static bool withinReach(Real reach2, const Vector3r& pos1, const Vector3r& pos2, const Vector3r& shift2)
	{
		return !(reach2 - ((pos2 + shift2) - pos1).squaredNorm() < 0);
	}
	struct Shift {
		Vector3i cellDist;
		Vector3r shift2;   // position of body 2's image relative to body 2
		Vector3r shiftVel; // its velocity, refreshed every step (the cell may deform)
	};
	struct FusedFunctors {
		const Ig2_Sphere_Sphere_ScGeom*                  ss; // one of these two
		const Ig2_Facet_Sphere_ScGeom*                   fs;
		FusedLaw*                       law; // null for a potential contact's entry
	};
	unsigned short functorsIndex(const FusedFunctors& f);
	FusedLaw*      fusedLaw(LawFunctor* f); // f as a FusedLaw, or null (cached for one rebuild)
	std::vector<std::pair<const LawFunctor*, FusedLaw*>> fusedLaws_;
	std::vector<Entry>         entries_;
	// The potential sphere-sphere contacts within reach at the rebuild (most of the list): checked
	// every step in a pass of their own, apart from the entries, against a compact array of
	// positions (no entry streamed, no branch on the kind); the rare hits are visited in full at
	// their place in the container's order, merged with the entries by position (so one thread
	// stays bit-identical to InteractionLoop).
	struct CandidatePair {
		Body::id_t id1, id2;
		int        shift;
		unsigned   at;     // index into snapshot_ (the position in the order)
		Real       reach2; // squared reach of the functor's test, a hair wider; < 0: retired (see extra_)
	};
	static_assert(sizeof(CandidatePair) <= 24, "the candidate pass streams through every candidate each step");
	static CandidatePair candidateOf(const Entry& e) { return { e.id1, e.id2, e.shift, e.at, e.reach2 }; }
	std::vector<CandidatePair> candidates_;
	long                   retired_ = 0;  // candidates now in extra_
	std::vector<Entry>     extra_;        // entries made from candidates since the rebuild (a contact began), by position
	std::vector<Vector3r>  positions_;    // the bodies' positions of this step, by id (what the candidates read)
	std::vector<unsigned>  hits_;         // this step's candidates within reach, by position
	std::vector<std::vector<unsigned>> threadHits_;
	// This step's visits outside entries_, in the container's order: extra_[index], or the hit
	// candidate -(index + 1).
	struct Side {
		unsigned at;
		int      index;
	};
	std::vector<Side> side_;
	void              checkCandidates(int t, int threads); // thread t's share, into threadHits_[t] (within a parallel region)
	void              mergeSide();
	void              reclassifyCandidates();
	std::vector<Shift>         shifts_;
	std::vector<FusedFunctors> fusedFunctors_;
	size_t                     physBytes_ = 0; // the largest FusedLaw::physBytes() among fusedFunctors_' laws
	std::vector<std::pair<shared_ptr<IGeom>, shared_ptr<IPhys>>> held_; // by container position: fused entries' objects (and, until the next rebuild, those of contacts that ended since)
	// Per body, what a rebuild reads (gathered at its start).
	struct RebuildBody {
		bool     shaped = false, bounded = false, sphere = false, facet = false; // shape, bound; exactly Sphere / Facet
		Real     radius = 0, sweepLength = 0; // radius: of any Sphere
		Vector3r refPos = Vector3r::Zero();
	};
	std::vector<RebuildBody> rebuildBodies_;
	static RebuildBody       rebuildBody(const shared_ptr<Body>& b);
	static bool              validId(Body::id_t id, size_t count) { return id >= 0 && static_cast<size_t>(id) < count; }
	void                     gatherRebuildBodies(int threads);
	// What classify() registers in the lists' shared tables (shifts_, fusedFunctors_, fusedLaws_,
	// detectionFactors_), through a cache of its own: a rebuild's threads find their few values
	// there and take the lock only for one not seen yet (indices are then in first-seen order
	// across threads: they name values, and no result depends on them).
	struct Tables {
		Tables(VerletInteractionLoop& l, bool lockShared) : loop(l), locked(lockShared) {}
		VerletInteractionLoop& loop;
		const bool             locked; // several threads: register under tablesMutex_
		std::vector<std::pair<Vector3i, std::pair<int, Vector3r>>> shifts;
		std::vector<std::pair<FusedFunctors, unsigned short>>     functors;
		std::vector<std::pair<LawFunctor*, FusedLaw*>>             laws;
		std::vector<const Ig2_Sphere_Sphere_ScGeom*>               factors;
		int            shift(const Vector3i& cellDist, const Matrix3r& cellHsize, Vector3r& shift2); // index into shifts_
		unsigned short functorsOf(const FusedFunctors& f);
		FusedLaw*      law(LawFunctor* f);
		void           detectionFactor(const Ig2_Sphere_Sphere_ScGeom* ss);
	};
	std::mutex tablesMutex_;
	bool classify(Entry& e, Interaction& I, const RebuildBody& b1, const RebuildBody& b2, const Vector3r& shift2, bool skipFar, Tables& tables);
	// A rebuild's share of one thread: the entries and candidates of its range of the container.
	struct RebuildPart {
		std::vector<Entry>         entries;
		std::vector<CandidatePair> candidates;
		long                       skipped = 0;
	};
	std::vector<RebuildPart> rebuildParts_;
	// Per thread, the entries whose contact began or ended in the step (visited in full, or a
	// fused contact that ended): at the start of the next step (unless the lists are rebuilt)
	// they are classified again as a rebuild would then, so they are fused or candidates instead
	// of visited in full until the next rebuild (bit-identical either way). entries_[i] as i,
	// extra_[j] as -(j + 1); the candidates visited (hits) in changedCandidates_.
	std::vector<std::vector<long>> changed_;
	std::vector<long>              changedAll_; // their merged list (a member: no allocation per step)
	std::vector<std::vector<unsigned>> changedCandidates_;
	std::vector<unsigned>              changedCandidatesAll_;
	Entry& entryOf(long tag) { return tag >= 0 ? entries_[tag] : extra_[-tag - 1]; }
	void                           reclassify();
	Entry                          entryNow(unsigned at, const Matrix3r& cellHsize);
	void compactFused(); // see the compact attribute
	std::shared_ptr<void> arena_; // the block of the last compaction (an Arena, in the .cpp)
	// Per body, gathered once a step: what the candidates and fused contacts read.
	// The bodies' rigid motions as the candidates and fused contacts read them: side by side, a
	// fraction of the states' size, so they stay in cache while the contacts stream past (NaN
	// positions for erased bodies).
	std::vector<FusedLaw::Motion> motion_;
	std::vector<State*>   state_;
	std::vector<const Shape*>  shape_;
	std::vector<const Sphere*> sphere_;
	std::vector<const Facet*>  facet_;
	std::vector<Body::id_t>    facetIds_;   // the bodies with a facet_
	std::vector<Matrix3r>      facetAxisT_; // their rotation matrices in this step (by id)
	// Each facet's plane in this step (by id): global position and normal, and the normal's
	// 1-norm for the rounding margin. A potential facet contact farther from the plane than the
	// sphere's radius is apart without reading the facet, its state or the interaction.
	struct FacetPlane {
		Vector3r pos = Vector3r::Zero(), normal = Vector3r::Zero();
		Real     normalL1 = 0;
	};
	std::vector<FacetPlane> facetPlanes_;
	bool                    planeApart(const Entry& e) const;
	std::vector<shared_ptr<Interaction>> snapshot_; // the container as listed
	std::vector<Real>     radius_;
	std::vector<char>     dynamic_;
	// What the lists were built from; any change rebuilds them.
	const Scene*          keyScene_ = nullptr;
	long                  keyIter_ = -1, keyColliderRuns_ = -1;
	size_t                keyBodies_ = 0, keyFunctors_ = 0;
	Matrix3r              keyHSize_ = Matrix3r::Zero();
	const Engine*          collider_ = nullptr; // InsertionSortCollider or GridCollider
	bool                   keyFuse_  = true;
	std::vector<std::pair<const Ig2_Sphere_Sphere_ScGeom*, Real>> detectionFactors_;

	bool canUseVerlet();
	bool listsStale(bool quiet) const;
	StepWatch watch_; // a quiet step keeps the previous step's reads of bodies and interactions
	bool      takeMotion(bool quiet, LeanNewtonIntegrator* lean); // the bodies' motions from lean (leanIntegratorAfter())
	// The only integrator if it is a LeanNewtonIntegrator after this engine (else null): it hands
	// over the motions, and puts the records into the objects at the end of a step that O.pause()
	// stops (steps on records need it).
	LeanNewtonIntegrator* leanIntegratorAfter() const;
	bool sameDetectionFactors() const;
	bool sameInteractions() const;
	void rebuild(bool skipFar, int threads);
	struct Gathered {
		bool changed = false; // a body erased, replaced or resized since the rebuild
		bool moved   = false; // a body beyond its sweep length from refPos (collider not triggered)
	};
	Gathered gatherBodies(bool rebuilding, int threads);
	void visit(const shared_ptr<Interaction>& I, const Matrix3r& cellHsize);
	void finishLaws(bool gathered); // gathered: state_ and dynamic_ hold this step's bodies
	// A fused contact on its objects (Records false) or on its record (true; load: from its
	// objects first). The same arithmetic either way.
	// forces, torques: this thread's arrays (FusedLaw::Pair); thread: its OpenMP number.
	template <bool Records> void fused(Entry& e, Vector3r* forces, Vector3r* torques, int thread, bool load);
	template <bool Records> bool fusedFacet(Entry& e, Vector3r* forces, Vector3r* torques, int thread, bool load);
	template <bool Records>
	void frameAndLaw(Entry& e, FusedLaw::Geometry& geo, const Vector3r& relVel, Vector3r* forces, Vector3r* torques, int thread, bool load);
	// The compact state (docs/fast-path.md): in a step after which nothing can read the
	// interactions' objects before this engine's next step (StepWatch::unseen), each fused
	// contact whose law has a record (FusedLaw::recordBytes) is computed on it: its record and
	// previous normal, side by side in the list's order, are all the pass reads and writes of
	// it. The objects are brought up to date (storeRecord) before any step that uses them.
	std::vector<double>   records_;        // recordStride_ doubles a record (8-aligned)
	std::vector<Vector3r> recordNormals_;  // each record's contact normal of the last step
	size_t                recordStride_ = 0; // [doubles]: the largest record of the rebuild's fused laws
	size_t                nRecords_     = 0;
	bool                  recordsHeld_  = false; // the records hold the fused contacts' state; their objects are older
	long                  sinceObjects_ = 0;     // record steps since the objects were last written
	void*                 recordAt(unsigned i) { return records_.data() + i * recordStride_; }
	void                  assignRecords();            // at a rebuild: a record for every fused entry
	unsigned              newRecord(const Entry& e);  // noRecord if its law has none, or a larger one than the stride
	void                  loadRecord(const Entry& e);
	void                  storeRecord(const Entry& e);
	void                  flushRecords();             // every record into its objects; recordsHeld_ false
	// With more than one thread, the fused pass sums forces and torques per thread here and adds
	// them to scene->forces after the loop (see FusedLaw::Pair).
	std::vector<std::vector<Vector3r>> threadForces_, threadTorques_;
	void addThreadForces(int threads, int first); // the arrays of threads first.. (thread 0's may be O.forces' own)
	enum class FacetTest { Apart, Contact, Defer };
	FacetTest facetGeometry(const Entry& e, bool isReal, Vector3r& normal, Real& penetrationDepth) const;
	int  shiftIndex(const Vector3i& cellDist, const Matrix3r& cellHsize);

	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS(VerletInteractionLoop, InteractionLoop,
		"Drop-in :yref:`InteractionLoop` (same constructor, dispatchers and functors) that does not visit every "
		"potential sphere-sphere contact every step. Each time the :yref:`InsertionSortCollider` runs, it lists the "
		"interactions once: a potential contact between two spheres handled by :yref:`Ig2_Sphere_Sphere_ScGeom` is left "
		"out if the spheres cannot come within reach before the collider runs again (each body moves less than its "
		":yref:`Bound.sweepLength` per axis between runs, which is what triggers the collider), otherwise checked every "
		"step against a compact array of positions with the same test as the functor; a potential facet-sphere contact "
		"is first put through the geometry of :yref:`Ig2_Facet_Sphere_ScGeom` (its arithmetic, in its order), which is "
		"only called for an overlap; every other interaction is visited exactly as by InteractionLoop, in the container's "
		"order (real sphere-sphere and facet-sphere contacts of a fusable law in a fused pass, see "
		":yref:`fuse<VerletInteractionLoop.fuse>` and :yref:`compact<VerletInteractionLoop.compact>`). Contacts of such a "
		"law sum their forces and torques per thread and add them to :yref:`O.forces<Omega.forces>` after the loop (on "
		"one thread straight into O.forces' summed arrays (with more, the first thread's), in the container's order; a body that also gets forces from other laws or engines in the same step "
		"may then differ from InteractionLoop's sum in the last bit). Real contacts, geometry, physics, laws, "
		"energies and :yref:`O.interactions<Omega.interactions>` are therefore the same as with InteractionLoop. "
		"Falls back to InteractionLoop's own loop when :yref:`callbacks<InteractionLoop.callbacks>` or "
		":yref:`loopOnSortedInteractions<InteractionLoop.loopOnSortedInteractions>` are used, when the collider is not an "
		"InsertionSortCollider placed before this engine, or when :yref:`verlet<VerletInteractionLoop.verlet>` is False.",
		((bool, verlet, true, , "Use the Verlet list; False makes this engine exactly InteractionLoop [bool]."))
		((bool, fuse, true, , "Compute real sphere-sphere and facet-sphere contacts of every law that offers a fused contact (the C++ interface FusedLaw: :yref:`Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin` with its own Ip2 and physics), with :yref:`Ig2_Sphere_Sphere_ScGeom` or :yref:`Ig2_Facet_Sphere_ScGeom` (not hertzian), in one pass: the functors' own arithmetic, without dispatch, reading the bodies' motions from an array gathered once a step. ScGeom's private frame-rotation cache, read only by ScGeom.rotate within the law, is not updated [bool]."))
		((bool, compact, true, , "At a rebuild, move the geometry and physics of the contacts of the fused pass into one contiguous block, in the order the pass visits them (the objects are otherwise scattered on the heap and the pass waits on memory); done again at a later rebuild once more than an eighth of the fused contacts' objects are outside the block (new contacts). The values are copied exactly; the interactions get the new objects, so a Python reference to ``i.geom`` or ``i.phys`` kept across a collider run may point to a stale copy: read them through the interaction [bool]."))
		((long, nFused, 0, (Attr::readonly | Attr::noSave), "Real contacts computed in the fused pass in the last step (sphere-sphere and facet-sphere) [count]."))
		((long, nFusedFacets, 0, (Attr::readonly | Attr::noSave), "Of :yref:`nFused<VerletInteractionLoop.nFused>`, the facet-sphere contacts [count]."))
		((long, nVisited, 0, (Attr::readonly | Attr::noSave), "Interactions visited in full in the last step [count]."))
		((long, nChecked, 0, (Attr::readonly | Attr::noSave), "Potential sphere-sphere contacts checked against the position array in the last step [count]."))
		((long, nSkipped, 0, (Attr::readonly | Attr::noSave), "Potential contacts left out of the list at the last rebuild, as out of reach until the next collider run [count]."))
		((long, nRebuilds, 0, (Attr::readonly | Attr::noSave), "Times the list was rebuilt [count]."))
		((long, nReclassified, 0, (Attr::readonly | Attr::noSave), "Entries taken again between rebuilds because their contact began or ended (a new contact is fused from the next step on, an ended one checked as a candidate) [count, since the engine was made]."))
		((long, nCompactions, 0, (Attr::readonly | Attr::noSave), "Times the fused contacts' objects were moved into a new block (see :yref:`compact<VerletInteractionLoop.compact>`) [count]."))
		((long, quietSteps, 0, (Attr::readonly | Attr::noSave), "Steps on the Verlet path that followed the previous one with nothing but known engines in between (no Python, no unknown engine, no periodic engine such as PyRunner firing; see StepWatch): the container was not compared with the list, fused contacts were not checked for resets, and the bodies' flags, radii and objects were not read again [count]."))
		((bool, compactState, true, Attr::noSave, "In steps after which nothing can read the interactions' objects until this engine's next step (a continuous run, not its last step nor the one before, with no PeriodicEngine such as PyRunner due in this step or the next, none with a wall-clock period, only engines StepWatch knows otherwise, energy not traced), compute the fused contacts on compact records (the law's state and constants, 112 + 24 bytes a contact for the cohesive Hertz-Mindlin law) instead of their geometry and physics objects (528 bytes), which are brought up to date first in every other step: at the end of a run and whenever a PyRunner fires, i.geom and i.phys hold exactly the values of the plain path. Read from another thread while the simulation runs (the shell, the inspector) they may be up to :yref:`syncInterval<VerletInteractionLoop.syncInterval>` steps old; after an O.pause() that comes within the last step, up to as old (the state carried on is put back by LeanNewtonIntegrator at the end of that step: steps on the records need it as the only integrator, after this engine). Results are bit-identical either way. Not saved: a loaded scene starts with true [bool]."))
		((long, syncInterval, 100, (Attr::noSave | Attr::triggerPostLoad), "Longest run of steps on the compact records (see :yref:`compactState<VerletInteractionLoop.compactState>`), after which a step writes the objects; so does every step with a collider run [steps], >= 1."))
		((long, recordSteps, 0, (Attr::readonly | Attr::noSave), "Steps whose fused contacts were computed on the compact records (see :yref:`compactState<VerletInteractionLoop.compactState>`) [count, since the engine was made]."))
		((long, lateFlushes, 0, (Attr::readonly | Attr::noSave), "Times the records were put into the objects only after a step on them that nothing foresaw would be seen: an O.pause() asked during that step (done by :yref:`LeanNewtonIntegrator` at the end of the step; by this engine at the start of the next, before it reads anything, if the pause came after the integrator or there is none, or after an engine raised an error). The forces of that step are in O.forces; i.phys and i.geom hold the contacts' state, but their other outputs may be up to syncInterval steps old until the next step [count; 0 in a run left to run or stop by itself]."))
		((long, motionSteps, 0, (Attr::readonly | Attr::noSave), "Of :yref:`quietSteps<VerletInteractionLoop.quietSteps>`, those that took the bodies' motions as :yref:`LeanNewtonIntegrator` (the only integrator, after this engine) left them, instead of reading every body; the bodies of a :yref:`DrumRotationEngine` are read again [count]."))
	);
	// clang-format on
	DECLARE_LOGGER;
};
REGISTER_SERIALIZABLE(VerletInteractionLoop);

} // namespace yade
