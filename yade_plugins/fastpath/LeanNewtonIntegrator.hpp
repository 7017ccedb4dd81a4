// NewtonIntegrator with a lean loop for the common case: standalone bodies integrated with the
// spherical rotation rule, no energy tracing, no density scaling.
#pragma once
#include "common/Arena.hpp"
#include "fastpath/StepWatch.hpp"
#include "physics/kernels/contact_kinematics.hpp"
#include <pkg/dem/NewtonIntegrator.hpp>
#include <vector>

namespace yade {

class LeanNewtonIntegrator : public NewtonIntegrator {
public:
	void action() override;
	using Motion = drummix::kernels::BodyMotion<Vector3r, Real>;
	// VerletInteractionLoop asks for the bodies' motions as this engine leaves them (every body,
	// NaN positions for erased ones) and takes them in the next step instead of reading every
	// body again; both prove with a StepWatch that nothing else changed the bodies in between.
	void publishMotion() { publish_ = true; }
	bool takeMotion(const Scene* s, long iter, std::vector<Motion>& into)
	{
		if (s != publishedScene_ || iter != publishedIter_) return false;
		into.swap(motion_);
		publishedIter_ = -1;
		return true;
	}

private:
	bool leanFlags() const;  // the conditions of the lean loop that are not per body
	bool leanBodies() const; // and those that are: read again whenever the step is not quiet
	// Per body, read when the step is not quiet (state null: no body): what only Python or an
	// unknown engine changes, side by side, so a quiet step reads the State only for the motion.
	// The bound's reference position and sweep change at collider runs: read again after each.
	struct BodyRef {
		State*   state   = nullptr;
		Bound*   bound   = nullptr;
		Vector3r inertia = Vector3r::Zero();
		Vector3r refPos  = Vector3r::Zero();
		Real     mass = 0, minInertia = 0, sweepLength = 0;
		unsigned blocked   = 0;
		bool     isDamped  = false;
		bool     integrate = false; // mask
	};
	// Law2_...::motion(State) with the smallest inertia from the array (its State line not read)
	static Motion motionOf(const State& s, const BodyRef& r) { return { s.se3.position, s.vel, s.angVel, r.minInertia }; }
	void                 readBodies();
	bool                 compactStateBlock(); // true if any body's State was replaced
	void                 readBounds();
	const Engine*        boundsCollider_ = nullptr;
	long                 boundsRuns_     = -1;
	std::vector<BodyRef> refs_;
	std::shared_ptr<drummix::Arena> stateArena_; // the block of the last compaction of the states
	StepWatch            watch_;
	std::vector<Motion>  motion_;
	bool                 publish_        = false;
	const Scene*         publishedScene_ = nullptr;
	long                 publishedIter_  = -1;
	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS(LeanNewtonIntegrator, NewtonIntegrator,
		"Drop-in :yref:`NewtonIntegrator` (same attributes, same results to the last bit) whose step, when every body "
		"is standalone (no clumps) and rotates with the spherical rule (not :yref:`aspherical<Body.aspherical>` with "
		":yref:`exactAsphericalRot<NewtonIntegrator.exactAsphericalRot>`), energy tracing and density scaling are off, "
		"runs one tight loop over the bodies: forces read once, the maximum-displacement flag for the collider "
		"kept per thread in a register instead of a shared array, the bodies' objects fetched ahead, and, in steps that "
		"follow the previous one with nothing but known engines in between, the per-body conditions and the Body objects "
		"not read again (see :yref:`quietSteps<LeanNewtonIntegrator.quietSteps>`). "
		"Otherwise the step is NewtonIntegrator's own.",
		((long, leanSteps, 0, (Attr::readonly | Attr::noSave), "Steps taken by the lean loop since the engine was created [count]."))
		((long, fullSteps, 0, (Attr::readonly | Attr::noSave), "Steps left to NewtonIntegrator's own loop (a condition of the lean loop not met) [count]."))
		((long, quietSteps, 0, (Attr::readonly | Attr::noSave), "Of :yref:`leanSteps<LeanNewtonIntegrator.leanSteps>`, those that followed the previous one with nothing but known engines in between (no Python, no unknown engine, no periodic engine firing; see StepWatch), so the per-body conditions and the bodies' objects were not read again [count]. Mass, inertia, blocked DOFs, isDamped and masks set from another Python thread while O.run is running (the prompt of a running simulation) are therefore seen from the next O.run on; positions and velocities at the next step, as with NewtonIntegrator."))
		((bool, compactStates, true, Attr::noSave, "Keep the bodies' :yref:`State` objects side by side in memory, in the order of their ids: in a step that is not quiet, once more than an eighth of the bodies' plain State objects lie outside the block of the last compaction, each State that only its body holds (none held from Python or by another C++ object) is replaced by an exact copy in a new block (huge pages where the kernel gives them). The integrator then reads the states as a stream instead of one cache and TLB miss per body. A State held elsewhere is left where it is (so a reference to it from Python keeps seeing the body); C++ engines of other plugins that keep raw State pointers across steps need this off. Not saved: a loaded scene starts with true [bool]."))
		((long, nStateCompactions, 0, (Attr::readonly | Attr::noSave), "Compactions of the bodies' states (see :yref:`compactStates<LeanNewtonIntegrator.compactStates>`) since the engine was created [count]."))
		((long, movedStates, 0, (Attr::readonly | Attr::noSave), "States copied into the block at the last compaction: those of all bodies but the ones whose State is held elsewhere or is not a plain :yref:`State` [count]."))
	);
	// clang-format on
	DECLARE_LOGGER;
};
REGISTER_SERIALIZABLE(LeanNewtonIntegrator);

} // namespace yade
