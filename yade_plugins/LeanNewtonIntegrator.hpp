// NewtonIntegrator with a lean loop for the common case: standalone bodies integrated with the
// spherical rotation rule, no energy tracing, no density scaling.
#pragma once
#include <pkg/dem/NewtonIntegrator.hpp>

namespace yade {

class LeanNewtonIntegrator : public NewtonIntegrator {
public:
	void action() override;

private:
	bool leanApplies() const; // every condition of the lean loop, checked each step
	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS(LeanNewtonIntegrator, NewtonIntegrator,
		"Drop-in :yref:`NewtonIntegrator` (same attributes, same results to the last bit) whose step, when every body "
		"is standalone (no clumps) and rotates with the spherical rule (not :yref:`aspherical<Body.aspherical>` with "
		":yref:`exactAsphericalRot<NewtonIntegrator.exactAsphericalRot>`), energy tracing and density scaling are off, "
		"runs one tight loop over the bodies: forces read once, the maximum-displacement flag for the collider "
		"kept per thread in a register instead of a shared array, the bodies' objects fetched ahead. "
		"Otherwise the step is NewtonIntegrator's own.",
		((long, leanSteps, 0, (Attr::readonly | Attr::noSave), "Steps taken by the lean loop since the engine was created [count]."))
		((long, fullSteps, 0, (Attr::readonly | Attr::noSave), "Steps left to NewtonIntegrator's own loop (a condition of the lean loop not met) [count]."))
	);
	// clang-format on
	DECLARE_LOGGER;
};
REGISTER_SERIALIZABLE(LeanNewtonIntegrator);

} // namespace yade
