// The one registry of engines the fast path knows by class (exactly these classes, not
// subclasses, which may do more): what a new engine must be added to here, and why, is in
// docs/fast-path.md ("Adding an engine").
#pragma once
#include <core/Body.hpp>
#include <core/Engine.hpp>
#include <core/Scene.hpp>
#include <vector>

namespace yade {

// Runs so far of a known collider, -1 for any other engine. A known collider runs again, before
// the loop, as soon as a body may have moved by its Bound.sweepLength along an axis, and counts
// its runs: the Verlet path's out-of-reach test and the lean integrator rely on both.
long colliderRuns(const Engine& e);

// Engines that change no body object, flag or shape and no interaction outside the collider's
// runs: what a quiet step (StepWatch) lets run between two steps of the loop.
bool quietSafe(const Engine& e);

// Engines that read the interactions' geometry and physics in their step (the interaction
// loops): no step on the compact records can have one beside the loop that keeps them.
bool readsContacts(const Engine& e);

// Bodies whose motion a known engine sets itself (a kinematic driver such as the drum): a quiet
// step reads their motions again instead of taking the integrator's. Null: none.
const std::vector<Body::id_t>* drivenBodies(const Engine& e);

// Every VerletInteractionLoop's compact records into the interactions' objects (see
// VerletInteractionLoop.compactState): for an engine that finds at the end of its step that the
// run stops after it, unforeseen (an O.pause() asked during the step).
void recordsToObjects(const Scene& scene);

class LeanNewtonIntegrator;
// e if it is exactly a LeanNewtonIntegrator (whose motion array the loop can take), else null.
LeanNewtonIntegrator* leanIntegrator(Engine& e);

} // namespace yade
