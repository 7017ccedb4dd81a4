#include "StepWatch.hpp"
#include "CohHertzMindlin.hpp"
#include "DrumRotationEngine.hpp"
#include "LeanNewtonIntegrator.hpp"
#include "VerletInteractionLoop.hpp"
#include <core/InteractionLoop.hpp>
#include <core/Omega.hpp>
#include <pkg/common/ForceResetter.hpp>
#include "Colliders.hpp"
#include <pkg/common/PeriodicEngines.hpp>
#include <pkg/dem/NewtonIntegrator.hpp>
#include <atomic>
#include <typeinfo>

namespace yade {

namespace {
	// Engines (exactly these classes) that change no body object, flag or shape and no
	// interaction outside the collider's runs: what quiet() lets run in between.
	bool known(const Engine& e)
	{
		const std::type_info& t = typeid(e);
		if (t == typeid(ForceResetter) || colliderRuns(e) >= 0 || t == typeid(DrumRotationEngine) || t == typeid(BoundedRollingFriction) || t == typeid(NewtonIntegrator)
		    || t == typeid(LeanNewtonIntegrator))
			return true;
		// Interaction callbacks are arbitrary code.
		if (t == typeid(InteractionLoop) || t == typeid(VerletInteractionLoop)) return static_cast<const InteractionLoop&>(e).callbacks.empty();
		return false;
	}
}

uint64_t StepWatch::runToken()
{
	if (!Omega::instance().isRunning()) return 0;
	// A run is one thread (ThreadRunner starts a new one for each O.run): a token per thread.
	static std::atomic<uint64_t> next { 0 };
	thread_local const uint64_t  token = ++next;
	return token;
}

bool StepWatch::quiet(const Scene* scene, const Engine* self) const
{
	if (scene != scene_ || scene->iter != iter_ + 1 || scene->engines.size() != engines_) return false;
	const uint64_t t = runToken();
	if (t == 0 || t != token_) return false;
	size_t p = 0;
	for (const auto& e : scene->engines) {
		if (!e || e.get() == self || e->dead || known(*e)) continue;
		const auto* pe = dynamic_cast<const PeriodicEngine*>(e.get());
		if (!pe || p >= periodic_.size() || periodic_[p].first != pe || periodic_[p].second != pe->nDone) return false;
		p++;
	}
	return p == periodic_.size();
}

void StepWatch::mark(const Scene* scene, const Engine* self)
{
	scene_   = scene;
	iter_    = scene->iter;
	token_   = runToken();
	engines_ = scene->engines.size();
	periodic_.clear();
	for (const auto& e : scene->engines) {
		if (!e || e.get() == self || e->dead || known(*e)) continue;
		if (const auto* pe = dynamic_cast<const PeriodicEngine*>(e.get())) periodic_.emplace_back(pe, pe->nDone);
	}
}

} // namespace yade
