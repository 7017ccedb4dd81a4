// Whether anything can have changed the bodies or the interactions, other than in known ways,
// between two calls of an engine that keeps what it read from them.
#pragma once
#include <core/Engine.hpp>
#include <core/Scene.hpp>
#include <cstdint>
#include <vector>

namespace yade {

class PeriodicEngine;

// An engine calls quiet() at the start of its step and mark() at the end. quiet() is true only if
// this call comes in the iteration after the marked one, in the same continuous run of the
// simulation thread (Python runs between O.run calls, in O.step, or in engines: not in a run's
// own thread between its steps), and every other engine of O.engines is either one that changes
// neither body objects, flags nor the interaction container (ForceResetter, InsertionSortCollider, GridCollider,
// whose runs the loop counts itself, the interaction loops, the integrators, DrumRotationEngine),
// dead, or a PeriodicEngine (PyRunner, recorders) that has not fired since the mark. Anything else
// (an unknown engine, Python, a loaded scene) makes the next step read everything again.
class StepWatch {
public:
	bool quiet(const Scene* scene, const Engine* self) const;
	// Whether nothing can read the bodies' or interactions' objects between the end of this call
	// of the engine and its next, foreseen with a step to spare: a continuous run that goes on
	// (not O.step, no O.pause() asked yet, neither this step nor the next the last of O.run(n)
	// or of stopAtTime), and every other engine of O.engines either one quiet() lets pass (but no
	// other interaction loop) or a
	// PeriodicEngine due neither in this step nor in the next (none with a wall-clock period,
	// none before its first run). What it cannot foresee: an O.pause() from another thread once
	// the engine has returned, and reads from another thread during the run.
	static bool unseen(const Scene* scene, const Engine* self);
	void mark(const Scene* scene, const Engine* self);
	void forget() { scene_ = nullptr; }
	// Nonzero and unique to the current run of the simulation thread; 0 outside a continuous run
	// (O.step, a single step from the GUI).
	static uint64_t runToken();

private:
	const Scene* scene_ = nullptr;
	long         iter_  = -1;
	uint64_t     token_ = 0;
	size_t       engines_ = 0;
	std::vector<std::pair<const PeriodicEngine*, long>> periodic_; // and their nDone at the mark
};

} // namespace yade
