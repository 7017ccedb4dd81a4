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
