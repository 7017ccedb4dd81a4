#include "fastpath/LeanNewtonIntegrator.hpp"
#include "common/ForceArrays.hpp"
#include "fastpath/kernels/leapfrog.hpp"
#include <core/Omega.hpp>
#include <core/Scene.hpp>
#include <lib/pyutil/gil.hpp>
#include "fastpath/KnownEngines.hpp"
#include <boost/python/converter/shared_ptr_deleter.hpp>
#include <boost/python/extract.hpp>
#include <boost/smart_ptr/make_shared.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <typeinfo>
#ifdef YADE_OPENMP
#include <omp.h>
#endif

namespace yade {

YADE_PLUGIN((LeanNewtonIntegrator));
CREATE_LOGGER(LeanNewtonIntegrator);

bool LeanNewtonIntegrator::leanFlags() const
{
	if (scene->trackEnergy || densityScaling) return false;
#ifdef YADE_BODY_CALLBACK
	if (!callbacks.empty()) return false;
#endif
	return !scene->bodies->useRedirection;
}

bool LeanNewtonIntegrator::leanBodies() const
{
	for (const auto& b : *scene->bodies) {
		if (!b) continue;
		if (b->clumpId != Body::ID_NONE) return false; // clump or clump member
		if (exactAsphericalRot && b->isAspherical() && (b->state->blockedDOFs & State::DOF_RXRYRZ) == State::DOF_NONE) return false;
	}
	return true;
}

namespace {
	// Whether the body's pointer is the only way to reach its State: then a copy in its place is
	// invisible. A State set from Python is held through its Python object (boost.python's
	// shared_ptr_deleter): that object must have no other reference, and the pointer it holds no
	// other owner. Called with the GIL held where Python runs.
	bool onlyBodyHolds(const shared_ptr<State>& s)
	{
		if (s.use_count() != 1) return false;
		const auto* d = boost::get_deleter<boost::python::converter::shared_ptr_deleter>(s);
		if (!d) return true;
		PyObject* o = d->owner.get();
		if (!o || Py_REFCNT(o) != 1) return false;
		boost::python::extract<shared_ptr<State>&> held(o);
		return held.check() && held().get() == s.get() && held().use_count() == 1;
	}
	// Every attribute State declares (with YADE's build options), as ThermalState copies them.
	void copyState(State& to, const State& from)
	{
		to.se3            = from.se3;
		to.vel            = from.vel;
		to.mass           = from.mass;
		to.angVel         = from.angVel;
		to.angMom         = from.angMom;
		to.inertia        = from.inertia;
		to.refPos         = from.refPos;
		to.refOri         = from.refOri;
		to.blockedDOFs    = from.blockedDOFs;
		to.isDamped       = from.isDamped;
		to.densityScaling = from.densityScaling;
#ifdef YADE_SPH
		to.rho   = from.rho;
		to.rho0  = from.rho0;
		to.press = from.press;
#endif
#ifdef YADE_LIQMIGRATION
		to.Vf   = from.Vf;
		to.Vmin = from.Vmin;
#endif
#ifdef YADE_DEFORM
		to.dR = from.dR;
#endif
	}
}

// The States are allocated one by one as bodies are made (or loaded), between their shapes,
// bounds and Python objects: a pass over them misses the cache and the TLB once a body. Copies
// side by side in id order make it a stream. Cheap test first (no GIL): how many plain States
// lie outside the current block; only past an eighth are the holders checked and the block made.
bool LeanNewtonIntegrator::compactStateBlock()
{
	if (!compactStates) return false;
	auto&      bodies     = *scene->bodies;
	const auto plainOf    = [](const shared_ptr<Body>& b) { return b && b->state && typeid(*b->state) == typeid(State); };
	const auto outOfBlock = [this](const Body& b) { return !stateArena_ || !stateArena_->owns(b.state.get()); };
	size_t     plain = 0, outside = 0;
	for (const auto& b : bodies)
		if (plainOf(b)) {
			plain++;
			outside += outOfBlock(*b);
		}
	if (outside * 8 <= plain) return false;
	// Python may hold States (and reads Body.state) only under the GIL: hold it while checking
	// and while the originals are released.
	std::unique_ptr<gilLock> gil;
	if (Py_IsInitialized()) gil = std::make_unique<gilLock>();
	std::vector<Body*> movable;
	movable.reserve(plain);
	size_t gain = 0; // movable States outside the block
	for (const auto& b : bodies)
		if (plainOf(b) && onlyBodyHolds(b->state)) {
			movable.push_back(b.get());
			gain += outOfBlock(*b);
		}
	// States held elsewhere stay where they are: no new block if they are what lies outside.
	if (gain * 8 <= plain) return false;
	auto arena = std::make_shared<drummix::Arena>();
	for (Body* b : movable) {
		auto s = boost::allocate_shared<State>(drummix::ArenaAllocator<State>(arena));
		copyState(*s, *b->state);
		b->state = s;
	}
	stateArena_ = arena;
	nStateCompactions++;
	movedStates = static_cast<long>(movable.size());
	return !movable.empty();
}

void LeanNewtonIntegrator::readBodies()
{
	const auto& bodies = *scene->bodies;
	refs_.assign(bodies.size(), BodyRef {});
	for (size_t id = 0; id < bodies.size(); id++) {
		const Body* b = bodies[id].get();
		if (!b) continue;
		BodyRef& r  = refs_[id];
		State*   s  = b->state.get();
		r.state     = s;
		r.bound     = b->bound.get();
		r.inertia   = s->inertia;
		r.minInertia = s->inertia.minCoeff();
		r.mass      = s->mass;
		r.blocked   = s->blockedDOFs;
		r.isDamped  = s->isDamped;
		r.integrate = mask <= 0 || b->maskCompatible(mask);
	}
	readBounds();
}

void LeanNewtonIntegrator::readBounds()
{
	for (auto& r : refs_)
		if (r.bound) {
			r.refPos      = r.bound->refPos;
			r.sweepLength = r.bound->sweepLength;
		}
}

// NewtonIntegrator::action for standalone bodies, line by line (same arithmetic, same order);
// the comments name the NewtonIntegrator function each part repeats.
void LeanNewtonIntegrator::action()
{
	// An O.pause() asked during this step stops the run after it, which the loop could not foresee:
	// its records go into the objects before Python can read or save them (on every way out).
	struct AtTheEnd {
		const Scene& scene;
		~AtTheEnd()
		{
			if (!Omega::instance().isRunning()) recordsToObjects(scene);
		}
	} atTheEnd { *scene };
	const auto& bodies = *scene->bodies;
	const long  nb     = static_cast<long>(bodies.size());
	// Body objects, flags and clumps change only from Python or unknown engines (see StepWatch).
	const bool flags = leanFlags();
	const bool quiet = flags && watch_.quiet(scene, this) && refs_.size() == static_cast<size_t>(nb);
	bool       moved = false; // States replaced: what VerletInteractionLoop cached of them is gone
	if (!quiet) {
		if (!flags || !leanBodies()) {
			watch_.forget();
			publishedIter_ = -1;
			fullSteps++;
			NewtonIntegrator::action();
			return;
		}
		moved = compactStateBlock();
		readBodies();
	} else {
		quietSteps++;
		// Bounds change at the collider's runs (the known colliders count them); without one
		// known collider they are read every step.
		const Engine* collider = nullptr;
		long          runs     = -1;
		for (const auto& e : scene->engines)
			if (e && colliderRuns(*e) >= 0) {
				runs     = collider ? -1 : colliderRuns(*e);
				collider = e.get();
			}
		if (runs < 0 || collider != boundsCollider_ || runs != boundsRuns_) readBounds();
		boundsCollider_ = collider;
		boundsRuns_     = runs;
	}
	leanSteps++;
	const bool publish = publish_;
	if (publish) motion_.resize(nb);
	namespace k = drummix::kernels;
	// The summed forces and torques are two arrays indexed by id (sized before sync(), which then
	// adds into them); getForce is a call into libyade (and a sync check) per body and vector.
	const ForceArrays summed = summedForceArrays(scene->forces, static_cast<size_t>(nb));
	scene->forces.sync();
	if (warnNoForceReset && scene->forces.lastReset < scene->iter)
		LOG_WARN(
		        "O.forces last reset in step " << scene->forces.lastReset << ", while the current step is " << scene->iter
		                                       << ". Did you forget to include ForceResetter in O.engines?");
	const Real dt   = scene->dt;
	Cell&      cell = *scene->cell;
	if (cell.velGradChanged || cell.nextVelGrad != Matrix3r::Zero()) {
		cell.velGrad        = cell.nextVelGrad;
		cell.velGradChanged = 0;
		cell.nextVelGrad    = Matrix3r::Zero();
	}
	const int      homo     = cell.homoDeform;
	const Matrix3r dVelGrad = cell.velGrad - prevVelGrad;
	const Matrix3r R        = .5 * (dVelGrad - dVelGrad.transpose());
	const Vector3r dSpin(-R(1, 2), R(0, 2), -R(0, 1));
	const bool     isPeriodic = scene->isPeriodic;
	// A periodic cell at rest (the drum's, both gradients exactly zero) makes the terms of the
	// homogeneous deformation exact zeros: they are left out. Adding a zero changes nothing but
	// the sign of a zero (-0 + +0 = +0), so the results are NewtonIntegrator's to the last bit
	// but for signs of exact zeros (equal values).
	const bool gradTerms  = isPeriodic && homo > 1 && prevVelGrad != Matrix3r::Zero();
	const bool dGradTerms = isPeriodic && homo && dVelGrad != Matrix3r::Zero();
	// Zero damping scales by 1 - 0 * sign(...) = 1 exactly: the signs are not worth computing.
	const bool damped = damping != 0;
	if (isPeriodic && ((prevCellSize != cell.getSize())) && !math::isnan(prevCellSize[0]))
		maxVelocitySq = (prevCellSize - cell.getSize()).squaredNorm() / pow(dt, 2);
	else
		maxVelocitySq = 0;

	// The fluctuation velocity (for damping only), read before vel changes as NewtonIntegrator does.
	const auto fluctVel = [&](const Vector3r& pos, const Vector3r& vel) -> Vector3r {
		return isPeriodic ? cell.bodyFluctuationVel(pos, vel, prevVelGrad) : vel;
	};
	ForceContainer& forces = scene->forces;
	Real          maxDisp = 0;
#ifdef YADE_OPENMP
#pragma omp parallel for schedule(static, 256) reduction(max : maxDisp)
#endif
	for (long id = 0; id < nb; id++) {
		// The states are apart on the heap: fetch them ahead (the lines of the motion).
		if (id + 8 < nb)
			if (const State* s = refs_[id + 8].state) {
				__builtin_prefetch(&s->se3);
				__builtin_prefetch(&s->angVel);
			}
		const BodyRef& ref   = refs_[id];
		State*         state = ref.state;
		if (!state || !ref.integrate) {
			if (publish) {
				if (state) motion_[id] = motionOf(*state, ref);
				else
					motion_[id].pos = Vector3r::Constant(std::numeric_limits<Real>::quiet_NaN());
			}
			continue;
		}
		Vector3r&       pos      = state->se3.position;
		Vector3r&       vel      = state->vel;
		Vector3r&       angVel   = state->angVel;
		const Vector3r& f        = summed.forces ? summed.forces[id] : forces.getForce(static_cast<Body::id_t>(id));
		const Vector3r& m        = summed.torques ? summed.torques[id] : forces.getTorque(static_cast<Body::id_t>(id));
		const unsigned  blocked  = ref.blocked;
		const Real      mass     = ref.mass;
		if (blocked != State::DOF_ALL) {
			// computeAccel / computeAccelWithoutGravity + addGravity, cundallDamp2nd
			Vector3r linAccel = Vector3r::Zero();
			if (dampGravity) {
				if (blocked == 0) linAccel = f / mass + gravity;
				else
					for (int i = 0; i < 3; i++)
						if (!(blocked & State::axisDOF(i, false))) linAccel[i] += f[i] / mass + gravity[i];
				if (damped && ref.isDamped) k::cundallDamp2nd(damping, dt, fluctVel(pos, vel), linAccel);
			} else {
				if (blocked == 0) linAccel = f / mass;
				else
					for (int i = 0; i < 3; i++)
						if (!(blocked & State::axisDOF(i, false))) linAccel[i] += f[i] / mass;
				if (damped && ref.isDamped) k::cundallDamp2nd(damping, dt, fluctVel(pos, vel), linAccel);
				Vector3r g = Vector3r::Zero();
				if (blocked == 0) g = gravity;
				else
					for (int i = 0; i < 3; i++)
						if (!(blocked & State::axisDOF(i, false))) g[i] = gravity[i];
				linAccel += g;
			}
			if (gradTerms) linAccel += prevVelGrad * vel;
			vel += dt * linAccel;
			// computeAngAccel, cundallDamp2nd
			Vector3r angAccel = Vector3r::Zero();
			if (blocked == 0) angAccel = m.cwiseQuotient(ref.inertia);
			else
				for (int i = 0; i < 3; i++)
					if (!(blocked & State::axisDOF(i, true))) angAccel[i] += m[i] / ref.inertia[i];
			if (damped && ref.isDamped) k::cundallDamp2nd(damping, dt, angVel, angAccel);
			angVel += dt * angAccel;
		} else if (gradTerms)
			vel += dt * prevVelGrad * vel;
		// leapfrogTranslate
		if (dGradTerms) {
			Vector3r dVel = dVelGrad * pos;
			vel += dVel;
		}
		pos += vel * dt;
		// leapfrogSphericalRotate
		if (dGradTerms) angVel += dSpin; // dSpin is zero with dVelGrad
		k::rotateSpherical(state->se3.orientation, angVel, dt);
		// saveMaximaDisplacement: 0.5 (moved, within the sweep) or 2 (beyond: the collider runs)
		if (ref.bound) {
			const Vector3r disp = pos - ref.refPos;
			Real           d    = std::max(std::abs(disp[0]), std::max(std::abs(disp[1]), std::abs(disp[2])));
			d                   = (!d || d < ref.sweepLength) ? Real(0.5) : Real(2);
			maxDisp             = std::max(maxDisp, d);
		}
		if (publish) motion_[id] = motionOf(*state, ref);
	}
	watch_.mark(scene, this);
	publishedScene_ = scene;
	publishedIter_  = publish && !moved ? scene->iter : -1;
	maxVelocitySq = std::max(maxVelocitySq, maxDisp);
	if (isPeriodic) {
		prevCellSize = cell.getSize();
		prevVelGrad = cell.prevVelGrad = cell.velGrad;
	}
}

} // namespace yade
