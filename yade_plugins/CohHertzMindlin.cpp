#include "CohHertzMindlin.hpp"
#include "kernels/effective.hpp"
#include "kernels/hertz_normal.hpp"
#include "kernels/mindlin_tangential.hpp"
#include "kernels/rolling_friction.hpp"
#include <core/Omega.hpp>
#include <core/Scene.hpp>
#include <pkg/common/Sphere.hpp>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <stdexcept>

namespace yade {

YADE_PLUGIN((CohHertzMindlinMat)(CohHertzMindlinPhys)(Ip2_CohHertzMindlinMat_CohHertzMindlinMat_CohHertzMindlinPhys)(
        Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin));

namespace k = drummix::kernels;

thread_local Vector3r* Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin::sinkForces  = nullptr;
thread_local Vector3r* Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin::sinkTorques = nullptr;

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
	const Body* b1 = Body::byId(I->getId1(), scene).get();
	const Body* b2 = Body::byId(I->getId2(), scene).get();
	// A body's interaction count (potential ones included) bounds its contacts, for the shared
	// rolling cap; the collider does not change it during the interaction loop.
	const Motion m1 = motion(*b1->state), m2 = motion(*b2->state);
	const Pair   pair { I->getId1(),
                          I->getId2(),
                          &m1,
                          &m2,
                          b1->isDynamic(),
                          b2->isDynamic(),
                          static_cast<int>(b1->intrs.size()),
                          static_cast<int>(b2->intrs.size()),
                          scene->isPeriodic ? scene->cell->intrShiftPos(I->cellDist) : Vector3r::Zero(),
                          scene->isPeriodic ? scene->cell->intrShiftVel(I->cellDist) : Vector3r::Zero(),
                          sinkForces,
                          sinkTorques };
	return contact(static_cast<ScGeom*>(ig.get()), static_cast<CohHertzMindlinPhys*>(ip.get()), pair);
}

bool Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin::contact(ScGeom* g, CohHertzMindlinPhys* p, const Pair& b)
{
	const Real delta = g->penetrationDepth;
	if (!(delta > 0)) {
		if (!neverErase) return false;
		p->normalForce = p->shearForce = Vector3r::Zero();
		p->kn = p->ks = 0;
		return true;
	}
	// Everything is read before anything is written: the force arrays are plain doubles that may
	// alias the geometry, the physics and the motions as far as the compiler knows, so a write in
	// between would make it read them all again (the arithmetic and its order are unchanged).
	const Real       dt  = scene->dt;
	const Body::id_t id1 = b.id1, id2 = b.id2;
	const Motion&    s1 = *b.m1;
	const Motion&    s2 = *b.m2;
	const Vector3r   n  = g->normal;
	const Real       K = p->K, Estar = p->Estar, Gstar = p->Gstar, Rstar = p->Rstar, mstar = p->mstar, beta = p->beta;
	const Real       muS = p->tangensOfFrictionAngle, muR = p->rollingFriction, kCoh = p->cohesionEnergyDensity;
	const k::CohesionPair<Real> pair { p->particleRadius, p->partnerRadius, Rstar };

	const Vector3r relVel   = k::incidentVelocity(g->contactPoint, s1, s2, b.shift2, b.shiftVel);
	const Real     deltaDot = -n.dot(relVel);

	// Normal: Hertz + EDEM damping, then cohesion.
	const auto     fn     = k::hertzNormal(K, Estar, Rstar, mstar, beta, delta, deltaDot, clipRepulsive);
	const Real     fcoh   = kCoh > 0 ? k::cohesionForce(area_, pair, kCoh, delta) : Real(0);
	const Real     fnet   = fn.total() - fcoh;
	const Real     kn     = k::normalStiffness(Estar, Rstar, delta);
	const Real     ks     = k::tangentialStiffness(Gstar, Rstar, delta);
	const Vector3r normalForce = fnet * n;

	// Tangential: Mindlin spring in the current tangent plane, damping, Coulomb limit.
	Vector3r xi = p->shearDisp;
	if (b.frame) k::rotateWithFrame(xi, *b.frame);
	else
		g->rotate(xi);
	const Vector3r dxi     = g->shearIncrement();
	const Vector3r vt      = dxi / dt;
	const Real     ct      = k::dampingCoefficient(beta, ks, mstar);
	const Real     coulomb = muS * std::abs(cohesionReducesFriction ? fnet : fn.total());
	const auto     ft      = k::mindlinTangential(xi, dxi, vt, ks, ct, coulomb);

	// Forces and torques; the arm form avoids contact-point positions, which periodic cells wrap.
	const Vector3r f1   = -(normalForce + ft.force);
	const Real     arm1 = g->radius1 - delta / 2, arm2 = g->radius2 - delta / 2;
	const Vector3r nf1  = n.cross(f1);

	// Rolling friction; only dynamic bodies get a rolling torque (facets and walls are kinematic).
	Vector3r rolling1 = Vector3r::Zero(), rolling2 = Vector3r::Zero();
	bool     rolls1 = false, rolls2 = false;
	Real     rollingPower = 0;
	if (muR > 0) {
		const Real fr = rollingForce_ == RollingForce::Elastic ? fn.elastic : (rollingForce_ == RollingForce::Net ? fnet : fn.total());
		const bool dyn1 = b.dyn1, dyn2 = b.dyn2;
		if (rolling_ == Rolling::Standard) {
			if ((rolls1 = dyn1)) {
				rolling1 = k::rollingTorqueStandard(muR, fr, arm1, s1.angVel, s1.inertia, dt, b.n1);
				rollingPower += rolling1.dot(s1.angVel);
			}
			if ((rolls2 = dyn2)) {
				rolling2 = k::rollingTorqueStandard(muR, fr, arm2, s2.angVel, s2.inertia, dt, b.n2);
				rollingPower += rolling2.dot(s2.angVel);
			}
		} else {
			const Real i1 = dyn1 ? s1.inertia : Real(0), i2 = dyn2 ? s2.inertia : Real(0);
			rolling1 = k::rollingTorqueRelative(muR, fr, Rstar, s1.angVel, s2.angVel, n, k::effectivePair(i1, i2), dt, std::max(b.n1, b.n2));
			rolling2 = -rolling1;
			rolls1 = dyn1, rolls2 = dyn2;
			rollingPower += rolling1.dot(s1.angVel - s2.angVel);
		}
	}

	p->elasticForce  = fn.elastic;
	p->dampingForce  = fn.damping;
	p->cohesionForce = fcoh;
	p->kn            = kn;
	p->ks            = ks;
	p->normalForce   = normalForce;
	p->shearDisp     = xi;
	p->shearForce    = ft.force;
	p->isSliding     = ft.sliding;
	if (b.forces) {
		b.forces[id1] += f1;
		b.forces[id2] += -f1;
		b.torques[id1] += arm1 * nf1;
		b.torques[id2] += arm2 * nf1;
		if (rolls1) b.torques[id1] += rolling1;
		if (rolls2) b.torques[id2] += rolling2;
	} else {
		ForceContainer& fc = scene->forces;
		fc.addForce(id1, f1);
		fc.addForce(id2, -f1);
		fc.addTorque(id1, arm1 * nf1);
		fc.addTorque(id2, arm2 * nf1);
		if (rolls1) fc.addTorque(id1, rolling1);
		if (rolls2) fc.addTorque(id2, rolling2);
	}

	if (scene->trackEnergy) {
		scene->energy->add(k::hertzElasticEnergy(K, delta) + k::tangentialElasticEnergy(xi, ks), "elastPotential", elastPotIx, /*reset*/ true);
		if (kCoh > 0) scene->energy->add(k::cohesionEnergy(area_, pair, kCoh, delta), "cohesionPotential", cohPotIx, /*reset*/ true);
		scene->energy->add(fn.damping * deltaDot * dt, "normDampDissip", normDampIx, false);
		scene->energy->add(ft.dampingPower * dt, "tangDampDissip", tangDampIx, false);
		scene->energy->add(ft.slipWork, "frictionDissip", frictionIx, false);
		scene->energy->add(-rollingPower * dt, "rollingDissip", rollingIx, false);
	}
	return true;
}

} // namespace yade
