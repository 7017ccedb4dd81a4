// InteractionLoop with a Verlet list for sphere-sphere pairs that are only potential contacts.
#pragma once
#include <core/InteractionLoop.hpp>
#include <vector>

namespace yade {

class InsertionSortCollider;

class VerletInteractionLoop : public InteractionLoop {
public:
	void action() override;

private:
	// One interaction to visit, in the container's order (so forces are summed in the same order
	// as by InteractionLoop). reach2 >= 0 marks a sphere-sphere potential contact checked against
	// the compact position array; it turns to -1 (visit in full) once the spheres come in reach.
	struct Entry {
		shared_ptr<Interaction> I;
		Body::id_t              id1, id2;
		Vector3r                shift2;
		Real                    reach2;
	};
	std::vector<Entry>    entries_;
	std::vector<Vector3r> pos_;
	// What the lists were built from; any change rebuilds them.
	const Scene*          keyScene_ = nullptr;
	long                  keyIter_ = -1, keyColliderRuns_ = -1;
	size_t                keyIntrs_ = 0, keyBodies_ = 0, keyFunctors_ = 0;
	Matrix3r              keyHSize_ = Matrix3r::Zero();
	InsertionSortCollider* collider_ = nullptr;

	bool canUseVerlet();
	bool listsStale() const;
	void rebuild();
	void visit(const shared_ptr<Interaction>& I, const Matrix3r& cellHsize);

	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS(VerletInteractionLoop, InteractionLoop,
		"Drop-in :yref:`InteractionLoop` (same constructor, dispatchers and functors) that does not visit every "
		"potential sphere-sphere contact every step. Each time the :yref:`InsertionSortCollider` runs, it lists the "
		"interactions once: a potential contact between two spheres handled by :yref:`Ig2_Sphere_Sphere_ScGeom` is left "
		"out if the spheres cannot come within reach before the collider runs again (each body moves less than its "
		":yref:`Bound.sweepLength` per axis between runs, which is what triggers the collider), otherwise checked every "
		"step against a compact array of positions with the same test as the functor; every other interaction is "
		"visited exactly as by InteractionLoop, in the container's order. Real contacts, geometry, physics, laws, "
		"energies and :yref:`O.interactions<Omega.interactions>` are therefore the same as with InteractionLoop. "
		"Falls back to InteractionLoop's own loop when :yref:`callbacks<InteractionLoop.callbacks>` or "
		":yref:`loopOnSortedInteractions<InteractionLoop.loopOnSortedInteractions>` are used, when the collider is not an "
		"InsertionSortCollider placed before this engine, or when :yref:`verlet<VerletInteractionLoop.verlet>` is False.",
		((bool, verlet, true, , "Use the Verlet list; False makes this engine exactly InteractionLoop [bool]."))
		((long, nVisited, 0, (Attr::readonly | Attr::noSave), "Interactions visited in full in the last step [count]."))
		((long, nChecked, 0, (Attr::readonly | Attr::noSave), "Potential sphere-sphere contacts checked against the position array in the last step [count]."))
		((long, nSkipped, 0, (Attr::readonly | Attr::noSave), "Potential contacts left out of the list at the last rebuild, as out of reach until the next collider run [count]."))
		((long, nRebuilds, 0, (Attr::readonly | Attr::noSave), "Times the list was rebuilt [count]."))
	);
	// clang-format on
	DECLARE_LOGGER;
};
REGISTER_SERIALIZABLE(VerletInteractionLoop);

} // namespace yade
