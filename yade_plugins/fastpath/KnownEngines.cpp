#include "fastpath/KnownEngines.hpp"
#include "drum/DrumRotationEngine.hpp"
#include "fastpath/GridCollider.hpp"
#include "fastpath/LeanNewtonIntegrator.hpp"
#include "fastpath/VerletInteractionLoop.hpp"
#include "physics/CohHertzMindlin.hpp"
#include <core/InteractionLoop.hpp>
#include <pkg/common/ForceResetter.hpp>
#include <pkg/common/InsertionSortCollider.hpp>
#include <pkg/dem/NewtonIntegrator.hpp>
#include <typeinfo>

namespace yade {

long colliderRuns(const Engine& e)
{
	const std::type_info& t = typeid(e);
	if (t == typeid(InsertionSortCollider)) return static_cast<const InsertionSortCollider&>(e).numAction;
	if (t == typeid(GridCollider)) return static_cast<const GridCollider&>(e).numAction;
	return -1;
}

bool quietSafe(const Engine& e)
{
	const std::type_info& t = typeid(e);
	if (t == typeid(ForceResetter) || colliderRuns(e) >= 0 || t == typeid(DrumRotationEngine) || t == typeid(BoundedRollingFriction)
	    || t == typeid(NewtonIntegrator) || t == typeid(LeanNewtonIntegrator))
		return true;
	// Interaction callbacks are arbitrary code.
	if (t == typeid(InteractionLoop) || t == typeid(VerletInteractionLoop)) return static_cast<const InteractionLoop&>(e).callbacks.empty();
	return false;
}

bool readsContacts(const Engine& e) { return dynamic_cast<const InteractionLoop*>(&e) != nullptr; }

const std::vector<Body::id_t>* drivenBodies(const Engine& e)
{
	if (typeid(e) == typeid(DrumRotationEngine)) return &static_cast<const DrumRotationEngine&>(e).ids;
	return nullptr;
}

void recordsToObjects(const Scene& scene)
{
	for (const auto& e : scene.engines)
		if (e && typeid(*e) == typeid(VerletInteractionLoop)) static_cast<VerletInteractionLoop&>(*e).flushAfterPause();
}

LeanNewtonIntegrator* leanIntegrator(Engine& e) { return typeid(e) == typeid(LeanNewtonIntegrator) ? static_cast<LeanNewtonIntegrator*>(&e) : nullptr; }

} // namespace yade
