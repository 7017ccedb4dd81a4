#include "fastpath/StepWatch.hpp"
#include "fastpath/KnownEngines.hpp"
#include <core/Omega.hpp>
#include <core/Scene.hpp>
#include <pkg/common/PeriodicEngines.hpp>
#include <atomic>

namespace yade {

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
		if (!e || e.get() == self || e->dead || quietSafe(*e)) continue;
		const auto* pe = dynamic_cast<const PeriodicEngine*>(e.get());
		if (!pe || p >= periodic_.size() || periodic_[p].first != pe || periodic_[p].second != pe->nDone) return false;
		p++;
	}
	return p == periodic_.size();
}

namespace {
	// Whether PeriodicEngine::isActivated may be true in this step or the next (a step to
	// spare on each criterion: the engine may come before or after the one asking).
	bool mayFire(const PeriodicEngine& e, const Scene* s)
	{
		if (e.nDone == 0 || s->iter < e.iterLast) return true; // its first call, O.resetTime(): its own rules
		if (e.nDo >= 0 && e.nDone >= e.nDo) return false;
		if (e.realPeriod > 0) return true;
		if (e.iterPeriod > 0 && s->iter + 2 - e.iterLast >= e.iterPeriod) return true;
		return e.virtPeriod > 0 && s->time + 3 * s->dt - e.virtLast >= e.virtPeriod;
	}
}

bool StepWatch::unseen(const Scene* scene, const Engine* self)
{
	if (runToken() == 0) return false;
	const long left = scene->stopAtIter - scene->iter; // the run stops after the step with left = 1
	if (scene->stopAtIter > 0 && left >= 0 && left <= 2) return false;
	if (scene->stopAtTime > 0 && scene->time + 3 * scene->dt >= scene->stopAtTime) return false;
	for (const auto& e : scene->engines) {
		if (!e || e.get() == self || e->dead) continue;
		if (readsContacts(*e)) return false;
		if (quietSafe(*e)) continue;
		const auto* pe = dynamic_cast<const PeriodicEngine*>(e.get());
		if (!pe || mayFire(*pe, scene)) return false;
	}
	return true;
}

void StepWatch::mark(const Scene* scene, const Engine* self)
{
	scene_   = scene;
	iter_    = scene->iter;
	token_   = runToken();
	engines_ = scene->engines.size();
	periodic_.clear();
	for (const auto& e : scene->engines) {
		if (!e || e.get() == self || e->dead || quietSafe(*e)) continue;
		if (const auto* pe = dynamic_cast<const PeriodicEngine*>(e.get())) periodic_.emplace_back(pe, pe->nDone);
	}
}

} // namespace yade
