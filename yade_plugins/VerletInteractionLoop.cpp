#include "VerletInteractionLoop.hpp"
#include <core/Scene.hpp>
#include <pkg/common/InsertionSortCollider.hpp>
#include <pkg/common/Sphere.hpp>
#include <pkg/dem/Ig2_Sphere_Sphere_ScGeom.hpp>
#include <cmath>
#include <limits>
#include <typeinfo>
#ifdef YADE_OPENMP
#include <omp.h>
#endif

namespace yade {

YADE_PLUGIN((VerletInteractionLoop));
CREATE_LOGGER(VerletInteractionLoop);

namespace {
	size_t functorCount(const InteractionLoop& l)
	{
		return l.geomDispatcher->functors.size() + l.physDispatcher->functors.size() + l.lawDispatcher->functors.size();
	}
	// The functor whose rejection test the list repeats: exactly this class, not a subclass.
	const Ig2_Sphere_Sphere_ScGeom* asSphereSphere(const IGeomFunctor* f)
	{
		return f && typeid(*f) == typeid(Ig2_Sphere_Sphere_ScGeom) ? static_cast<const Ig2_Sphere_Sphere_ScGeom*>(f) : nullptr;
	}
}

bool VerletInteractionLoop::canUseVerlet()
{
	if (!verlet || !callbacks.empty() || loopOnSortedInteractions) return false;
	// Colliders that leave erasing unseen interactions to the loop are not handled.
	if (scene->interactions->iterColliderLastRun >= 0) return false;
	// The out-of-reach test relies on InsertionSortCollider re-running, before this engine, as soon
	// as a body has moved by its sweep length along any axis.
	collider_ = nullptr;
	for (const auto& e : scene->engines) {
		if (e.get() == this) break;
		if (auto* c = dynamic_cast<InsertionSortCollider*>(e.get())) collider_ = c;
	}
	return collider_ != nullptr;
}

bool VerletInteractionLoop::listsStale() const
{
	return keyScene_ != scene || keyIter_ + 1 != scene->iter || keyColliderRuns_ != collider_->numAction || keyIntrs_ != scene->interactions->size()
	        || keyBodies_ != scene->bodies->size() || keyFunctors_ != functorCount(*this) || (scene->isPeriodic && keyHSize_ != scene->cell->hSize);
}

void VerletInteractionLoop::rebuild()
{
	entries_.clear();
	nSkipped                  = 0;
	const Matrix3r cellHsize  = scene->isPeriodic ? scene->cell->hSize : Matrix3r::Zero();
	const size_t   size       = scene->interactions->size();
	const Real     sqrt3      = std::sqrt(Real(3));
	entries_.reserve(size);
	for (size_t i = 0; i < size; i++) {
		const shared_ptr<Interaction>& I = (*scene->interactions)[i];
		const Vector3r shift2 = scene->isPeriodic ? Vector3r(cellHsize * I->cellDist.cast<Real>()) : Vector3r::Zero();
		Entry          e { I, I->getId1(), I->getId2(), shift2, -1 };
		const shared_ptr<Body>& b1 = Body::byId(e.id1, scene);
		const shared_ptr<Body>& b2 = Body::byId(e.id2, scene);
		if (!I->isReal() && b1 && b2 && b1->shape && b2->shape && b1->bound && b2->bound && !b1->isClump() && !b2->isClump()
		    && I->functorCache.geomExists) {
			bool swap = false;
			if (!I->functorCache.geom) { // resolved as InteractionLoop would on the first visit
				I->functorCache.geom = geomDispatcher->getFunctor2D(b1->shape, b2->shape, swap);
				if (!I->functorCache.geom) I->functorCache.geomExists = false;
			}
			const auto* ss = swap ? nullptr : asSphereSphere(I->functorCache.geom.get());
			if (ss) {
				const Real r1 = static_cast<const Sphere*>(b1->shape.get())->radius, r2 = static_cast<const Sphere*>(b2->shape.get())->radius;
				const Real reach = ss->interactionDetectionFactor * (r1 + r2);
				// Until the collider runs again each centre stays within sweepLength of refPos per axis.
				const Real nearest = (b2->bound->refPos + shift2 - b1->bound->refPos).norm() - sqrt3 * (b1->bound->sweepLength + b2->bound->sweepLength);
				if (nearest > reach * (1 + 1e-9)) {
					nSkipped++;
					continue;
				}
				// A hair wider than the functor's test: borderline pairs go to the functor, which decides.
				e.reach2 = std::pow(reach, 2) * (1 + 1e-12);
			} else if (swap) {
				I->functorCache.geom.reset(); // leave the swap to the visit, as InteractionLoop does it
			}
		}
		entries_.push_back(std::move(e));
	}
	keyScene_        = scene;
	keyColliderRuns_ = collider_->numAction;
	keyIntrs_        = size;
	keyBodies_       = scene->bodies->size();
	keyFunctors_     = functorCount(*this);
	keyHSize_        = cellHsize;
	nRebuilds++;
}

// One interaction, exactly as InteractionLoop::action treats it.
void VerletInteractionLoop::visit(const shared_ptr<Interaction>& I, const Matrix3r& cellHsize)
{
	const shared_ptr<Body>& b1_ = Body::byId(I->getId1(), scene);
	const shared_ptr<Body>& b2_ = Body::byId(I->getId2(), scene);
	if (!b1_ || !b2_) {
		scene->interactions->requestErase(I);
		return;
	}
	if (b1_->isClump() || b2_->isClump()) return;
	if (!I->functorCache.geomExists) return;
	if (!b1_->shape || !b2_->shape) return;
	bool swap = false;
	if (!I->functorCache.geom) {
		I->functorCache.geom = geomDispatcher->getFunctor2D(b1_->shape, b2_->shape, swap);
		if (!I->functorCache.geom) {
			I->functorCache.geomExists = false;
			return;
		}
	}
	if (swap) I->swapOrder();
	const shared_ptr<Body>& b1      = swap ? b2_ : b1_;
	const shared_ptr<Body>& b2      = swap ? b1_ : b2_;
	const bool              wasReal = I->isReal();
	const Vector3r          shift2  = scene->isPeriodic ? Vector3r(cellHsize * I->cellDist.cast<Real>()) : Vector3r::Zero();
	if (!I->functorCache.geom->go(b1->shape, b2->shape, *b1->state, *b2->state, shift2, /*force*/ false, I)) {
		if (wasReal) {
			LOG_WARN("IGeomFunctor returned false on existing interaction!");
			scene->interactions->requestErase(I);
		}
		return;
	}
	if (!I->functorCache.phys) I->functorCache.phys = physDispatcher->getFunctor2D(b1->material, b2->material, swap);
	if (!I->functorCache.phys)
		throw std::runtime_error(
		        "Undefined or ambiguous IPhys dispatch for types " + b1->material->getClassName() + " and " + b2->material->getClassName() + ".");
	I->functorCache.phys->go(b1->material, b2->material, I);
	if (!wasReal) I->iterMadeReal = scene->iter;
	if (!I->functorCache.constLaw) {
		I->functorCache.constLaw = lawDispatcher->getFunctor2D(I->geom, I->phys, swap);
		if (!I->functorCache.constLaw) {
			LOG_FATAL(
			        "None of given Law2 functors can handle interaction #" << I->getId1() << "+" << I->getId2() << ", types geom:" << I->geom->getClassName()
			                                                              << " and phys:" << I->phys->getClassName());
			exit(1);
		}
	}
	if (!I->functorCache.constLaw->go(I->geom, I->phys, I.get())) scene->interactions->requestErase(I);
}

void VerletInteractionLoop::action()
{
	if (!canUseVerlet()) {
		keyScene_ = nullptr; // lists are rebuilt when the Verlet path resumes
		InteractionLoop::action();
		nVisited = scene->interactions->size();
		nChecked = 0;
		return;
	}
	lawDispatcher->scene  = scene;
	physDispatcher->scene = scene;
	geomDispatcher->scene = scene;
	geomDispatcher->updateScenePtr();
	physDispatcher->updateScenePtr();
	lawDispatcher->updateScenePtr();

	if (listsStale()) rebuild();
	keyIter_ = scene->iter;

	// Centres in one array: the out-of-reach test reads two of them, not three objects per body.
	const size_t nb = scene->bodies->size();
	pos_.resize(nb);
	for (size_t id = 0; id < nb; id++) {
		const shared_ptr<Body>& b = (*scene->bodies)[id];
		pos_[id]                  = b ? b->state->pos : Vector3r::Constant(std::numeric_limits<Real>::quiet_NaN());
	}

	const Matrix3r cellHsize = scene->isPeriodic ? scene->cell->hSize : Matrix3r::Zero();
	const long     n         = static_cast<long>(entries_.size());
	long           visited = 0, checked = 0;
#ifdef YADE_OPENMP
#pragma omp parallel for schedule(guided) reduction(+ : visited, checked)                                                                              \
        num_threads(ompThreads > 0 ? std::min(ompThreads, omp_get_max_threads()) : omp_get_max_threads())
#endif
	for (long i = 0; i < n; i++) {
		Entry& e = entries_[i];
		if (e.reach2 >= 0) {
			checked++;
			// NaN (an erased body) fails the test and goes to the full visit, which erases.
			if (e.reach2 - ((pos_[e.id2] + e.shift2) - pos_[e.id1]).squaredNorm() < 0) continue;
			e.reach2 = -1;
		}
		visited++;
		visit(e.I, cellHsize);
	}
	nVisited = visited;
	nChecked = checked;
}

} // namespace yade
