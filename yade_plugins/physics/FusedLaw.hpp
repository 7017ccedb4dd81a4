// What a contact law offers an interaction loop that computes the law's real contacts itself,
// without YADE's dispatch, in one "fused" pass (fastpath/VerletInteractionLoop). The loop fuses
// every law functor that derives from FusedLaw; this header is all the two share: the law knows
// nothing of the loop, the loop nothing of the law (docs/fast-path.md, "Adding a law").
#pragma once
#include "common/Arena.hpp"
#include "physics/kernels/contact_kinematics.hpp"
#include <core/Dispatching.hpp>
#include <core/State.hpp>
#include <pkg/dem/ScGeom.hpp>
#include <memory>

namespace yade {

class FusedLaw {
public:
	using Motion = drummix::kernels::BodyMotion<Vector3r, Real>;
	// A body's rigid motion as contact() reads it (the smallest principal inertia: spheres).
	static Motion motion(const State& s) { return { s.pos, s.vel, s.angVel, s.inertia.minCoeff() }; }

	// What contact() reads of the two bodies, and where its forces go.
	struct Pair {
		Body::id_t    id1, id2;
		const Motion *m1, *m2;
		bool          dyn1, dyn2;
		Vector3r      shift2, shiftVel; // periodic image of body 2: position and velocity offsets
		// scene->forces if null, else (both set) per-thread arrays indexed by body id that the
		// caller adds to scene->forces itself (ForceContainer::addForce writes shared flags on
		// every call, which threads then fight over).
		Vector3r* forces  = nullptr;
		Vector3r* torques = nullptr;
		// The step's frame change when the caller computed it instead of ScGeom::precompute
		// (whose private copy is then left as it was: only ScGeom::rotate reads it).
		const drummix::kernels::TangentUpdate<Vector3r>* frame = nullptr;
		// The caller's OpenMP thread number when it knows it (asking OpenMP is a call per
		// contact); -1: contact() asks.
		int thread = -1;
	};

	// Where the law's own go() sends forces on this thread (contacts a fused loop visits through
	// the dispatchers): {null, null} is scene->forces; a loop sets its arrays for its pass only,
	// so every contact of the law sums in one place, in the loop's order.
	struct Sink {
		Vector3r* forces  = nullptr;
		Vector3r* torques = nullptr;
	};
	static thread_local Sink sink;

	virtual ~FusedLaw() = default;
	// Whether contact() takes an interaction with this physics, made by this Ip2 functor (the
	// loop asks once per interaction at each of its rebuilds, from several threads at once: read
	// only; the geometry is always a ScGeom).
	virtual bool fuses(const IPhys& phys, const IPhysFunctor& ip2) const = 0;
	// The law on an up-to-date ScGeom, exactly as go() computes it; false: the contact is over
	// (the loop erases it).
	virtual bool contact(ScGeom* g, IPhys* p, const Pair& b) = 0;
	// What finishStep() may read instead of each Body (a loop's arrays, by id, current for this
	// step): the body's State (null: no body) and whether it is dynamic. Reading them from a Body
	// costs a cache miss a body (the Body objects are scattered on the heap).
	struct BodyArrays {
		const State* const* states  = nullptr;
		const char*         dynamic = nullptr;
		size_t              count   = 0;
	};
	// Once before a pass over the step's contacts, on one thread: what all of them read alike
	// (the facets' vertices) may be computed here instead of per contact, valid until
	// finishStep(); without the call contact() computes it itself, with the same bits.
	virtual void beginStep(Scene* /*scene*/) { }
	// Per-body terms that need every contact of the step (rolling friction), once after the
	// loop; a second call in the same step does nothing. bodies: null, or arrays of every body.
	virtual void finishStep(Scene* scene, const BodyArrays* bodies) = 0;
	// An exact copy of a physics object contact() takes, allocated in the arena (the loop keeps
	// its contacts' objects side by side, in the order it visits them).
	virtual shared_ptr<IPhys> copyPhys(const IPhys& p, const std::shared_ptr<drummix::Arena>& arena) const = 0;
	// Size of the largest physics object contact() takes (a loop fetches that much of each
	// contact's physics ahead of it) [bytes].
	virtual size_t physBytes() const = 0;

	// The compact state (docs/fast-path.md, "The compact contact state"). In a step after which
	// nothing can read the interactions' objects before the loop's next step, the loop keeps each
	// fused contact in a record instead: what contactRecord() carries from step to step and the
	// per-contact constants it reads, recordBytes() of them, laid out by the law (the loop only
	// stores them, side by side in its visiting order). The geometry is the loop's: it passes
	// this step's values and keeps the previous normal itself. The outputs a user may read
	// (forces, stiffnesses, flags) are not kept; the loop runs contact() again on the objects in
	// every step after which something may read them, having put the records back first.
	struct Geometry {
		Vector3r normal, contactPoint, shearInc; // as ScGeom holds them after its precompute
		Real     penetrationDepth, radius1, radius2;
	};
	// Size of one record [bytes]; 0: the law has none, its contacts always take contact().
	virtual size_t recordBytes() const { return 0; }
	// A record from the contact's physics object (record: recordBytes() bytes, 8-aligned).
	virtual void loadRecord(const IPhys& /*p*/, void* /*record*/) const { }
	// What the record carries back into the physics object (its constants are the object's own).
	virtual void storeRecord(const void* /*record*/, IPhys& /*p*/) const { }
	// contact() on a record: the same arithmetic in the same order; b.frame is always set.
	// false: the contact is over. Never called while the scene traces energy.
	virtual bool contactRecord(const Geometry& /*g*/, void* /*record*/, const Pair& /*b*/) { return true; }

	// beginStep() and finishStep() of every FusedLaw among a dispatcher's law functors.
	static void beginSteps(Scene* scene, const LawDispatcher& laws)
	{
		for (const auto& functor : laws.functors)
			if (auto* law = dynamic_cast<FusedLaw*>(functor.get())) law->beginStep(scene);
	}
	static void finishSteps(Scene* scene, const LawDispatcher& laws, const BodyArrays* bodies)
	{
		for (const auto& functor : laws.functors)
			if (auto* law = dynamic_cast<FusedLaw*>(functor.get())) law->finishStep(scene, bodies);
	}
};

inline thread_local FusedLaw::Sink FusedLaw::sink {};

} // namespace yade
