#include "physics/CohHertzMindlin.hpp"
#include "physics/kernels/effective.hpp"
#include "physics/kernels/hertz_normal.hpp"
#include "physics/kernels/mindlin_tangential.hpp"
#include "physics/kernels/rolling_friction.hpp"
#include "common/ForceArrays.hpp"
#include <core/InteractionLoop.hpp>
#include <core/Omega.hpp>
#include <core/Scene.hpp>
#include <pkg/common/Sphere.hpp>
#include <boost/smart_ptr/make_shared.hpp>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <new>
#include <sstream>
#include <stdexcept>
#include <typeinfo>
#ifdef YADE_OPENMP
#include <omp.h>
#endif

namespace yade {

YADE_PLUGIN((CohHertzMindlinMat)(CohHertzMindlinPhys)(Ip2_CohHertzMindlinMat_CohHertzMindlinMat_CohHertzMindlinPhys)(
        Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin)(BoundedRollingFriction));

namespace k = drummix::kernels;


namespace {
	// "name=value (allowed)" when !ok; one message format for every range check.
	std::string rangeError(const std::string& name, Real value, bool ok, const char* allowed)
	{
		if (ok && std::isfinite(value)) return "";
		std::ostringstream s;
		s << name << "=" << value << " (allowed: " << allowed << ")";
		return s.str();
	}
	std::string firstError(std::initializer_list<std::string> errors)
	{
		for (const auto& e : errors)
			if (!e.empty()) return e;
		return "";
	}
}

std::string CohHertzMindlinMat::validationError() const
{
	return firstError({ rangeError("young", young, young > 0, "> 0 Pa"),
	                    rangeError("poisson", poisson, poisson > -1 && poisson < 0.5, "-1 < poisson < 0.5"),
	                    rangeError("density", density, density > 0, "> 0 kg/m^3"),
	                    rangeError("frictionAngle", frictionAngle, frictionAngle >= 0 && frictionAngle < M_PI / 2, "0 <= frictionAngle < pi/2 rad"),
	                    rangeError("restitution", restitution, restitution > 0 && restitution <= 1, "0 < restitution <= 1"),
	                    rangeError("rollingFriction", rollingFriction, rollingFriction >= 0, ">= 0"),
	                    rangeError("cohesionEnergyDensity", cohesionEnergyDensity, cohesionEnergyDensity >= 0, ">= 0 J/m^3") });
}

void CohHertzMindlinMat::postLoad(CohHertzMindlinMat&)
{
	const std::string e = validationError();
	if (!e.empty()) throw std::invalid_argument("CohHertzMindlinMat: " + e);
}

Real CohHertzMindlinMat::shearModulus() const { return k::shearModulus(young, poisson); }

Real CohHertzMindlinMat::rayleighTime(Real radius) const
{
	if (!(radius > 0)) throw std::invalid_argument("CohHertzMindlinMat.rayleighTime: radius=" + std::to_string(radius) + " (allowed: > 0 m)");
	return k::rayleighTime(radius, density, shearModulus(), poisson);
}

namespace {
	struct BodyInfo {
		Real radius;    // sphere radius, 0 for geometry
		Real mass;      // 0 for a non-dynamic body (acts as infinite)
	};
	BodyInfo bodyInfo(Body::id_t id, Scene* scene)
	{
		const shared_ptr<Body>& b = Body::byId(id, scene);
		const auto*             s = dynamic_cast<const Sphere*>(b->shape.get());
		return { s ? s->radius : Real(0), b->isDynamic() ? b->state->mass : Real(0) };
	}
	Real pairValue(const shared_ptr<MatchMaker>& mm, const Material* m1, const Material* m2, Real v1, Real v2)
	{
		return mm ? (*mm)(m1->id, m2->id, v1, v2) : std::min(v1, v2);
	}
	[[noreturn]] void fatal(const std::string& msg)
	{
		// Called inside InteractionLoop's OpenMP region, where an exception would terminate
		// without a message; YADE itself exits the same way on a failed dispatch.
		std::cerr << "FATAL Ip2_CohHertzMindlinMat_CohHertzMindlinMat_CohHertzMindlinPhys: " << msg << std::endl;
		std::exit(1);
	}
}

void Ip2_CohHertzMindlinMat_CohHertzMindlinMat_CohHertzMindlinPhys::go(
        const shared_ptr<Material>& b1, const shared_ptr<Material>& b2, const shared_ptr<Interaction>& I)
{
	if (I->phys) return;
	const auto* m1 = static_cast<const CohHertzMindlinMat*>(b1.get());
	const auto* m2 = static_cast<const CohHertzMindlinMat*>(b2.get());
	for (const auto* m : { m1, m2 }) {
		const std::string e = m->validationError();
		if (!e.empty()) fatal("material id " + std::to_string(m->id) + ": " + e);
	}
	auto p = shared_ptr<CohHertzMindlinPhys>(new CohHertzMindlinPhys());

	const BodyInfo i1 = bodyInfo(I->getId1(), scene), i2 = bodyInfo(I->getId2(), scene);
	p->Estar = k::effectiveYoung(m1->young, m1->poisson, m2->young, m2->poisson);
	p->Gstar = k::effectiveShear(m1->young, m1->poisson, m2->young, m2->poisson);
	p->Rstar = k::effectivePair(i1.radius, i2.radius);
	p->mstar = k::effectivePair(i1.mass, i2.mass);
	p->K     = k::hertzK(p->Estar, p->Rstar);
	// The area law needs "the particle" first and a zero partner radius for geometry.
	p->particleRadius = i1.radius > 0 ? i1.radius : i2.radius;
	p->partnerRadius  = i1.radius > 0 ? i2.radius : Real(0);

	p->restitution           = pairValue(restitution, m1, m2, m1->restitution, m2->restitution);
	p->tangensOfFrictionAngle = pairValue(frictionCoefficient, m1, m2, std::tan(m1->frictionAngle), std::tan(m2->frictionAngle));
	p->rollingFriction       = pairValue(rollingFriction, m1, m2, m1->rollingFriction, m2->rollingFriction);
	p->cohesionEnergyDensity = pairValue(cohesionEnergyDensity, m1, m2, m1->cohesionEnergyDensity, m2->cohesionEnergyDensity);
	const std::string e = firstError({ rangeError("pair restitution", p->restitution, p->restitution > 0 && p->restitution <= 1, "0 < e <= 1"),
	                                   rangeError("pair frictionCoefficient", p->tangensOfFrictionAngle, p->tangensOfFrictionAngle >= 0, ">= 0"),
	                                   rangeError("pair rollingFriction", p->rollingFriction, p->rollingFriction >= 0, ">= 0"),
	                                   rangeError("pair cohesionEnergyDensity", p->cohesionEnergyDensity, p->cohesionEnergyDensity >= 0, ">= 0 J/m^3"),
	                                   rangeError("R* (no spherical body in the contact)", p->Rstar, p->Rstar > 0, "> 0 m"),
	                                   rangeError("m* (no dynamic body in the contact)", p->mstar, p->mstar > 0, "> 0 kg") });
	if (!e.empty()) fatal("bodies " + std::to_string(I->getId1()) + "+" + std::to_string(I->getId2()) + ": " + e);
	p->beta = k::dampingBeta(p->restitution);
	I->phys = p;
}

void Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin::postLoad(Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin&)
{
	const auto law = k::areaLawFromName(areaLaw);
	if (!law) throw std::invalid_argument("Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin: areaLaw='" + areaLaw + "' (allowed: " + k::areaLawNames() + ")");
	area_ = *law;
	if (rollingModel == "standard") rolling_ = Rolling::Standard;
	else if (rollingModel == "relative")
		rolling_ = Rolling::Relative;
	else
		throw std::invalid_argument("Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin: rollingModel='" + rollingModel + "' (allowed: 'standard', 'relative')");
	if (rollingNormalForce == "elastic+damping") rollingForce_ = RollingForce::ElasticDamping;
	else if (rollingNormalForce == "elastic")
		rollingForce_ = RollingForce::Elastic;
	else if (rollingNormalForce == "net")
		rollingForce_ = RollingForce::Net;
	else
		throw std::invalid_argument(
		        "Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin: rollingNormalForce='" + rollingNormalForce + "' (allowed: 'elastic+damping', 'elastic', 'net')");
}

bool Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin::go(shared_ptr<IGeom>& ig, shared_ptr<IPhys>& ip, Interaction* I)
{
	const Body*  b1 = Body::byId(I->getId1(), scene).get();
	const Body*  b2 = Body::byId(I->getId2(), scene).get();
	const Motion m1 = motion(*b1->state), m2 = motion(*b2->state);
	const Pair   pair { I->getId1(),
                          I->getId2(),
                          &m1,
                          &m2,
                          b1->isDynamic(),
                          b2->isDynamic(),
                          scene->isPeriodic ? scene->cell->intrShiftPos(I->cellDist) : Vector3r::Zero(),
                          scene->isPeriodic ? scene->cell->intrShiftVel(I->cellDist) : Vector3r::Zero(),
                          sink.forces,
                          sink.torques };
	return Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin::contact(static_cast<ScGeom*>(ig.get()), ip.get(), pair);
}

bool Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin::fuses(const IPhys& phys, const IPhysFunctor& ip2) const
{
	// Exactly these classes, the law's own included: a subclass may add to what contact() does not
	// know of (an overridden go() would otherwise be skipped).
	return typeid(*this) == typeid(Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin) && typeid(phys) == typeid(CohHertzMindlinPhys)
	        && typeid(ip2) == typeid(Ip2_CohHertzMindlinMat_CohHertzMindlinMat_CohHertzMindlinPhys);
}

shared_ptr<IPhys> Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin::copyPhys(const IPhys& p, const std::shared_ptr<drummix::Arena>& arena) const
{
	return boost::allocate_shared<CohHertzMindlinPhys>(drummix::ArenaAllocator<CohHertzMindlinPhys>(arena), static_cast<const CohHertzMindlinPhys&>(p));
}

namespace {
	int threadIndex()
	{
#ifdef YADE_OPENMP
		return omp_get_thread_num();
#else
		return 0;
#endif
	}
}

namespace {
	using Law = Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin;
	Law::Record recordOf(const CohHertzMindlinPhys& p)
	{
		return { p.shearDisp, p.K,       p.Estar, p.Gstar, p.Rstar, p.mstar, p.beta, p.tangensOfFrictionAngle, p.rollingFriction, p.cohesionEnergyDensity,
			 p.particleRadius, p.partnerRadius };
	}
}

void Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin::loadRecord(const IPhys& p, void* record) const
{
	new (record) Record(recordOf(static_cast<const CohHertzMindlinPhys&>(p)));
}

void Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin::storeRecord(const void* record, IPhys& p) const
{
	static_cast<CohHertzMindlinPhys&>(p).shearDisp = static_cast<const Record*>(record)->shearDisp;
}

bool Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin::contact(ScGeom* g, IPhys* ip, const Pair& b)
{
	auto* p = static_cast<CohHertzMindlinPhys*>(ip); // fuses() / the dispatcher saw to that
	if (!(g->penetrationDepth > 0)) {
		if (!neverErase) return false;
		// Every output, as a step in contact writes them all: a step on a record writes none.
		p->normalForce = p->shearForce = Vector3r::Zero();
		p->kn = p->ks = 0;
		p->elasticForce = p->dampingForce = p->cohesionForce = 0;
		p->isSliding  = false;
		p->patchOwner = false;
		return true;
	}
	Vector3r xi = p->shearDisp;
	if (b.frame) k::rotateWithFrame(xi, *b.frame);
	else
		g->rotate(xi);
	const Geometry geom { g->normal, g->contactPoint, g->shearIncrement(), g->penetrationDepth, g->radius1, g->radius2 };
	return law<true>(geom, recordOf(*p), xi, b, p, nullptr);
}

bool Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin::contactRecord(const Geometry& g, void* record, const Pair& b)
{
	auto& r = *static_cast<Record*>(record);
	if (!(g.penetrationDepth > 0)) return neverErase; // (no outputs kept: nothing to zero)
	Vector3r xi = r.shearDisp;
	k::rotateWithFrame(xi, *b.frame);
	return law<false>(g, r, xi, b, nullptr, &r);
}

template <bool Objects>
bool Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin::law(const Geometry& g, const Record& c, Vector3r xi, const Pair& b, CohHertzMindlinPhys* p, Record* r)
{
	// Everything is read before anything is written: the force arrays are plain doubles that may
	// alias the geometry, the physics, the record and the motions as far as the compiler knows,
	// so a write in between would make it read them all again (the arithmetic is unchanged).
	const Real       delta = g.penetrationDepth;
	const Real       dt    = scene->dt;
	const Body::id_t id1 = b.id1, id2 = b.id2;
	const Motion&    s1 = *b.m1;
	const Motion&    s2 = *b.m2;
	const Vector3r   n  = g.normal;
	const Real       K = c.K, Estar = c.Estar, Gstar = c.Gstar, Rstar = c.Rstar, mstar = c.mstar, beta = c.beta;
	const Real       muS = c.muS, muR = c.muR, kCoh = c.kCoh;
	[[maybe_unused]] const Real ksOld = Objects ? p->ks : Real(0); // (energy only)
	const k::CohesionPair<Real> pair { c.particleRadius, c.partnerRadius, Rstar };

	const Vector3r relVel   = k::incidentVelocity(g.contactPoint, s1, s2, b.shift2, b.shiftVel);
	const Real     deltaDot = -n.dot(relVel);

	// Normal: Hertz + EDEM damping, then cohesion.
	const auto     fn     = k::hertzNormal(K, Estar, Rstar, mstar, beta, delta, deltaDot, clipRepulsive);
	const Real     fcoh   = kCoh > 0 ? k::cohesionForce(area_, pair, kCoh, delta) : Real(0);
	const Real     fnet   = fn.total() - fcoh;
	[[maybe_unused]] const Real kn = k::normalStiffness(Estar, Rstar, delta); // (an output only)
	const Real     ks     = k::tangentialStiffness(Gstar, Rstar, delta);
	const Vector3r normalForce = fnet * n;

	// Tangential: Mindlin spring in the current tangent plane (xi, rotated by the caller),
	// damping, Coulomb limit.
	[[maybe_unused]] const Vector3r xiOld = xi; // (energy only)
	const Vector3r dxi     = g.shearInc;
	const Vector3r vt      = dxi / dt;
	const Real     ct      = k::dampingCoefficient(beta, ks, mstar);
	const Real     coulomb = muS * std::abs(cohesionReducesFriction ? fnet : fn.total());
	const auto     ft      = k::mindlinTangential(xi, dxi, vt, ks, ct, coulomb);

	// Forces and torques; the arm form avoids contact-point positions, which periodic cells wrap.
	const Vector3r f1   = -(normalForce + ft.force);
	const Real     arm1 = g.radius1 - delta / 2, arm2 = g.radius2 - delta / 2;
	const Vector3r nf1  = n.cross(f1);
	// A sphere on a facet mesh: one contact per flat patch (the facet is body 1, as
	// Ig2_Facet_Sphere_ScGeom orders the pair).
	const bool owner = !facetPatches || c.partnerRadius != 0 || patches_.owns(scene, id1, s2.pos + b.shift2, c.particleRadius);

	if constexpr (Objects) {
		p->patchOwner = owner;
		p->shearDisp  = xi;
		p->isSliding  = ft.sliding;
		if (!owner) {
			p->elasticForce = p->dampingForce = p->cohesionForce = 0;
			p->kn = p->ks = 0;
			p->normalForce = p->shearForce = Vector3r::Zero();
			return true;
		}
		p->elasticForce  = fn.elastic;
		p->dampingForce  = fn.damping;
		p->cohesionForce = fcoh;
		p->kn            = kn;
		p->ks            = ks;
		p->normalForce   = normalForce;
		p->shearForce    = ft.force;
	} else {
		r->shearDisp = xi;
		if (!owner) return true;
	}
	if (b.forces) {
		b.forces[id1] += f1;
		b.forces[id2] += -f1;
		b.torques[id1] += arm1 * nf1;
		b.torques[id2] += arm2 * nf1;
	} else {
		ForceContainer& fc = scene->forces;
		fc.addForce(id1, f1);
		fc.addForce(id2, -f1);
		fc.addTorque(id1, arm1 * nf1);
		fc.addTorque(id2, arm2 * nf1);
	}

	// Rolling friction: this contact's share of each dynamic body's rolling limit; the torques
	// follow per body in finishStep(), once all contacts are known.
	if (muR > 0 && (b.dyn1 || b.dyn2)) {
		const Real    fr = rollingForce_ == RollingForce::Elastic ? fn.elastic : (rollingForce_ == RollingForce::Net ? fnet : fn.total());
		ThreadShares& t  = shares_[b.thread >= 0 ? b.thread : threadIndex()];
		if (t.iter != scene->iter || t.scene != scene) {
			if (t.pending && t.scene == scene) {
				std::cerr << "FATAL Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin: the rolling friction (mu_r > 0) of iteration " << t.iter
				          << " was never applied: use VerletInteractionLoop, or put BoundedRollingFriction() right after InteractionLoop in O.engines"
				          << std::endl;
				std::exit(1);
			}
			t.scene   = scene;
			t.iter    = scene->iter;
			t.pending = true;
			t.body.resize(std::max(t.body.size(), scene->bodies->size()));
		}
		if (rolling_ == Rolling::Standard) {
			if (b.dyn1) t.body[id1].limit += k::rollingLimit(muR, fr, arm1);
			if (b.dyn2) t.body[id2].limit += k::rollingLimit(muR, fr, arm2);
		} else {
			// The spin each body is brought to: the one at which the pair's relative rolling spin
			// (twist about the normal removed: as cdt, twisting is not resisted) stops, sharing the
			// change as the inertias do (a kinematic partner keeps its spin; two equal spheres meet
			// halfway, instead of each taking the other's spin and swapping them every step).
			const Real     m    = k::rollingLimit(muR, fr, Rstar);
			Vector3r       wRel = s1.angVel - s2.angVel;
			wRel -= n.dot(wRel) * n;
			const Real f1 = b.dyn2 ? s2.inertia / (s1.inertia + s2.inertia) : Real(1);
			const Real f2 = b.dyn1 ? s1.inertia / (s1.inertia + s2.inertia) : Real(1);
			if (b.dyn1) {
				t.body[id1].limit += m;
				t.body[id1].partnerSpin += m * (s1.angVel - f1 * wRel);
			}
			if (b.dyn2) {
				t.body[id2].limit += m;
				t.body[id2].partnerSpin += m * (s2.angVel + f2 * wRel);
			}
		}
	}

	if constexpr (Objects) {
		if (scene->trackEnergy) {
			scene->energy->add(k::hertzElasticEnergy(K, delta) + k::tangentialElasticEnergy(xi, ks), "elastPotential", elastPotIx, /*reset*/ true);
			if (kCoh > 0) scene->energy->add(k::cohesionEnergy(area_, pair, kCoh, delta), "cohesionPotential", cohPotIx, /*reset*/ true);
			// A damping force computed from the velocity at t - dt/2 does its work over the step at the
			// mean of that velocity and the next (leapfrog): the part from the next velocity is booked one
			// step later, when it is known (second order in dt instead of first).
			Real normalLate = 0, shearLate = 0;
			if (p->lastEnergyIter == scene->iter - 1) {
				normalLate = Real(0.5) * p->lastDampingForce * (deltaDot - p->lastDeltaDot) * dt;
				shearLate  = Real(0.5) * p->lastShearDamping.dot(vt - p->lastShearVel) * dt;
			}
			p->lastDampingForce = fn.damping;
			p->lastDeltaDot     = deltaDot;
			p->lastShearDamping = ft.sliding ? Vector3r::Zero() : Vector3r(ct * vt);
			p->lastShearVel     = vt;
			p->lastEnergyIter   = scene->iter;
			scene->energy->add(fn.damping * deltaDot * dt + normalLate, "normDampDissip", normDampIx, false);
			scene->energy->add(ft.dampingPower * dt + shearLate, "tangDampDissip", tangDampIx, false);
			// Slip and the spring's change with S_t at fixed xi, split as the leapfrog applies the
			// forces (second order; the slip at the step's own force alone is first order).
			const auto tw = k::tangentialWorkSplit(xiOld, xi, dxi, ksOld, ks);
			scene->energy->add(tw.slip, "frictionDissip", frictionIx, false);
			scene->energy->add(tw.stiffness, "shearStiffnessWork", shearStiffIx, false);
		}
	}
	return true;
}

void Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin::beginStep(Scene* s)
{
	if (facetPatches) patches_.prepare(s);
}

void Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin::finishStep(Scene* s, const BodyArrays* bodies)
{
	patches_.release(); // the facets move before the next step's contacts
	int threads = 0; // the shares written in this step
	for (int t = 0; t < maxThreads; t++)
		if (shares_[t].pending && shares_[t].scene == s && shares_[t].iter == s->iter) threads = t + 1;
	if (threads == 0) return;
	const long        nb      = static_cast<long>(s->bodies->size());
	if (bodies && bodies->count != static_cast<size_t>(nb)) bodies = nullptr;
	ForceContainer&   fc      = s->forces;
	const ForceArrays summed  = summedForceArrays(fc, static_cast<size_t>(nb));
	fc.sync();
	const Real dt       = s->dt;
	const bool relative = rolling_ == Rolling::Relative;
	Real       work     = 0;
#ifdef YADE_OPENMP
#pragma omp parallel for schedule(static, 256) reduction(+ : work)
#endif
	for (long id = 0; id < nb; id++) {
		// Without the arrays each body's objects are apart on the heap: fetch them a few bodies
		// ahead, the body first, its state once the body has arrived.
		if (!bodies) {
			if (id + 8 < nb) __builtin_prefetch((*s->bodies)[id + 8].get());
			if (id + 4 < nb)
				if (const Body* ahead = (*s->bodies)[id + 4].get(); ahead && ahead->state) {
					__builtin_prefetch(&ahead->state->blockedDOFs);
					__builtin_prefetch(&ahead->state->angVel);
					__builtin_prefetch(&ahead->state->inertia);
				}
		}
		RollingShare sum;
		for (int t = 0; t < threads; t++) {
			ThreadShares& sh = shares_[t];
			if (!sh.pending || sh.scene != s || sh.iter != s->iter || id >= static_cast<long>(sh.body.size())) continue;
			sum.limit += sh.body[id].limit;
			sum.partnerSpin += sh.body[id].partnerSpin;
			sh.body[id] = RollingShare();
		}
		if (!(sum.limit > 0)) continue;
		const State* state = nullptr;
		if (bodies) {
			if (bodies->dynamic[id]) state = bodies->states[id];
		} else if (const shared_ptr<Body>& body = (*s->bodies)[id]; body && body->isDynamic())
			state = body->state.get();
		if (!state) continue;
		const State&   st     = *state;
		const auto     i      = static_cast<Body::id_t>(id);
		const Vector3r other  = summed.torques ? summed.torques[id] : fc.getTorque(i);
		const Vector3r target = relative ? Vector3r(sum.partnerSpin / sum.limit) : Vector3r::Zero();
		Vector3r       trial  = k::rollingTrialTorque(st.inertia, st.angVel, target, other, dt);
		// Blocked rotations take no torque: they do not count against the limit either.
		for (int a = 0; a < 3; a++)
			if (st.blockedDOFs & (State::DOF_RX << a)) trial[a] = 0;
		const Vector3r torque = k::boundedRollingTorque(trial, sum.limit);
		if (s->trackEnergy) work += k::rollingStepWork(torque, st.angVel, Vector3r(other + torque), st.inertia, dt);
		if (summed.torques) summed.torques[id] += torque;
		else
			fc.addTorqueUnsynced(i, torque);
	}
	for (int t = 0; t < threads; t++)
		shares_[t].pending = false;
	if (s->trackEnergy) s->energy->add(-work, "rollingDissip", rollingIx, false);
}

void BoundedRollingFriction::action()
{
	for (const auto& e : scene->engines)
		if (const auto* loop = dynamic_cast<const InteractionLoop*>(e.get()); loop && !e->dead)
			FusedLaw::finishSteps(scene, *loop->lawDispatcher, nullptr);
}

} // namespace yade
