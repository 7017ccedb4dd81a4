// Cohesive Hertz-Mindlin contact law, equivalent to EDEM's Hertz-Mindlin (no slip) +
// Linear Cohesion (F = k A) + rolling friction. The classes are thin YADE adapters; every
// force term lives in kernels/ (one term, one header), which the C++ unit tests exercise.
#pragma once
#include "physics/FacetPatches.hpp"
#include "physics/FusedLaw.hpp"
#include "physics/kernels/cohesion.hpp"
#include "physics/kernels/contact_kinematics.hpp"
#include <core/Dispatching.hpp>
#include <core/GlobalEngine.hpp>
#include <core/State.hpp>
#include <pkg/common/ElastMat.hpp>
#include <pkg/common/MatchMaker.hpp>
#include <pkg/dem/FrictPhys.hpp>
#include <pkg/dem/ScGeom.hpp>
#include <string>

namespace yade {

class CohHertzMindlinMat : public FrictMat {
public:
	virtual ~CohHertzMindlinMat() = default;
	// Empty when every attribute is in range, else "attribute=value (allowed range)".
	std::string validationError() const;
	void        postLoad(CohHertzMindlinMat&);
	Real        rayleighTime(Real radius) const;
	Real        shearModulus() const;
	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS_CTOR_PY(CohHertzMindlinMat, FrictMat,
		"Material of the cohesive Hertz-Mindlin law (:yref:`Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin`): "
		"EDEM's Hertz-Mindlin (no slip) with Linear Cohesion and rolling friction. Elastic constants are "
		":yref:`young<ElastMat.young>` [Pa] and :yref:`poisson<ElastMat.poisson>` [-] as usual (use "
		"``drummix.materials`` to convert a shear modulus); the static friction coefficient is "
		"tan(:yref:`frictionAngle<FrictMat.frictionAngle>`). Attributes are checked on construction and "
		"whenever one of this class's own attributes is set; a value out of range raises ValueError naming it.",
		((Real, restitution, 0.5, Attr::triggerPostLoad, "Coefficient of restitution e [-], in (0, 1]; sets the EDEM damping ratio beta = ln e / sqrt(ln^2 e + pi^2)."))
		((Real, rollingFriction, 0.0, Attr::triggerPostLoad, "Rolling friction coefficient mu_r [-], >= 0 (dimensionless lever arm: torque = mu_r |F_n| r)."))
		((Real, cohesionEnergyDensity, 0.0, Attr::triggerPostLoad, "Cohesion energy density k [J/m^3], >= 0, of EDEM's Linear Cohesion: attractive force F = k A while in contact."))
		,
		createIndex();
		,
		.def("rayleighTime", &CohHertzMindlinMat::rayleighTime, (boost::python::arg("radius")),
			"Rayleigh critical time step [s] of a sphere of this material with the given radius [m]: pi R sqrt(rho/G) / (0.1631 nu + 0.8766).")
		.add_property("shear", &CohHertzMindlinMat::shearModulus, "Shear modulus G = E / (2 (1 + nu)) [Pa] (read-only).")
	);
	// clang-format on
	REGISTER_CLASS_INDEX(CohHertzMindlinMat, FrictMat);
};
REGISTER_SERIALIZABLE(CohHertzMindlinMat);

class CohHertzMindlinPhys : public FrictPhys {
public:
	virtual ~CohHertzMindlinPhys() = default;
	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS_CTOR(CohHertzMindlinPhys, FrictPhys,
		"Per-contact constants and state of :yref:`Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin`, computed once by "
		":yref:`Ip2_CohHertzMindlinMat_CohHertzMindlinMat_CohHertzMindlinPhys`. :yref:`kn<NormPhys.kn>` and "
		":yref:`ks<NormShearPhys.ks>` hold the current tangent stiffnesses S_n, S_t [N/m]; "
		":yref:`normalForce<NormPhys.normalForce>` and :yref:`shearForce<NormShearPhys.shearForce>` [N] are the forces on body 2.",
		((Real, Estar, 0, Attr::readonly, "Effective Young modulus E* [Pa]: 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2."))
		((Real, Gstar, 0, Attr::readonly, "Effective shear modulus G* [Pa]: 1/G* = (2-nu1)/G1 + (2-nu2)/G2."))
		((Real, Rstar, 0, Attr::readonly, "Effective radius R* [m]; the particle radius against a facet or wall."))
		((Real, mstar, 0, Attr::readonly, "Effective mass m* [kg]; the dynamic body's mass against a kinematic one."))
		((Real, K, 0, Attr::readonly, "Hertz coefficient K = 4/3 E* sqrt(R*) [N/m^1.5]."))
		((Real, restitution, 0, Attr::readonly, "Pair coefficient of restitution e [-]."))
		((Real, beta, 0, Attr::readonly, "Damping ratio beta = ln e / sqrt(ln^2 e + pi^2) [-] (<= 0)."))
		((Real, rollingFriction, 0, Attr::readonly, "Pair rolling friction coefficient mu_r [-]."))
		((Real, cohesionEnergyDensity, 0, Attr::readonly, "Pair cohesion energy density k [J/m^3]."))
		((Real, particleRadius, 0, Attr::readonly, "Radius of the (first) spherical particle [m], as the cohesion area law uses it."))
		((Real, partnerRadius, 0, Attr::readonly, "Radius of the other sphere [m]; 0 when the partner is geometry (facet, wall, box)."))
		((Vector3r, shearDisp, Vector3r::Zero(), , "Accumulated elastic tangential displacement xi of body 2 relative to body 1 [m], in the current tangent plane."))
		((Real, elasticForce, 0, Attr::readonly, "Hertz elastic normal force F_e of the last step [N] (>= 0)."))
		((Real, dampingForce, 0, Attr::readonly, "Normal viscous force of the last step [N] (> 0 while approaching)."))
		((Real, cohesionForce, 0, Attr::readonly, "Cohesive force magnitude k A of the last step [N] (attractive)."))
		((bool, isSliding, false, Attr::readonly, "Whether the Coulomb limit was reached in the last step [bool]."))
		((Real, lastDampingForce, 0, (Attr::hidden | Attr::noSave), "Energy tracing: the normal damping force of the last step [N]."))
		((Real, lastDeltaDot, 0, (Attr::hidden | Attr::noSave), "Energy tracing: the approach speed of the last step [m/s]."))
		((Vector3r, lastShearDamping, Vector3r::Zero(), (Attr::hidden | Attr::noSave), "Energy tracing: c_t v_t of the last step (zero while sliding) [N]."))
		((Vector3r, lastShearVel, Vector3r::Zero(), (Attr::hidden | Attr::noSave), "Energy tracing: the tangential velocity v_t of the last step [m/s]."))
		((long, lastEnergyIter, -2, (Attr::hidden | Attr::noSave), "Energy tracing: the iteration the four values above are from [-]."))
		((bool, patchOwner, true, Attr::readonly, "Whether this contact carried force in the last step [bool]: false while not overlapping (a contact kept by :yref:`neverErase<Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin.neverErase>`: every output is then zero and the spring is kept as it was), and false for a facet contact whose closest point lies on an edge or vertex shared with a neighbouring facet that is closer to the sphere (or as close and of smaller id), which then carries the contact (one contact per flat patch, see :yref:`facetPatches<Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin.facetPatches>`). Such a facet contact goes on accumulating its tangential spring, so that it takes over smoothly; its forces are zero."))
		,
		createIndex();
	);
	// clang-format on
	REGISTER_CLASS_INDEX(CohHertzMindlinPhys, FrictPhys);
};
REGISTER_SERIALIZABLE(CohHertzMindlinPhys);

class Ip2_CohHertzMindlinMat_CohHertzMindlinMat_CohHertzMindlinPhys : public IPhysFunctor {
public:
	void go(const shared_ptr<Material>& m1, const shared_ptr<Material>& m2, const shared_ptr<Interaction>& I) override;
	FUNCTOR2D(CohHertzMindlinMat, CohHertzMindlinMat);
	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS(Ip2_CohHertzMindlinMat_CohHertzMindlinMat_CohHertzMindlinPhys, IPhysFunctor,
		"Computes the constants of a :yref:`CohHertzMindlinPhys` once per contact: E*, G*, R*, m*, beta, mu_s, mu_r, k. "
		"Against a non-spherical body (facet, wall, box) R* is the particle radius; against a non-dynamic body m* is the "
		"dynamic body's mass. EDEM sets restitution, friction, rolling friction and cohesion per pair: each can be given "
		"here as a :yref:`MatchMaker` over material ids (a number works too); without one the smaller of the two material "
		"values is used. A material or pair value out of range stops the run with a message naming it.",
		((shared_ptr<MatchMaker>, restitution, , , "Pair coefficient of restitution e [-], in (0, 1]; None: min of the materials'."))
		((shared_ptr<MatchMaker>, frictionCoefficient, , , "Pair static friction coefficient mu_s [-], >= 0; None: min of tan(frictionAngle)."))
		((shared_ptr<MatchMaker>, rollingFriction, , , "Pair rolling friction coefficient mu_r [-], >= 0; None: min of the materials'."))
		((shared_ptr<MatchMaker>, cohesionEnergyDensity, , , "Pair cohesion energy density k [J/m^3], >= 0; None: min of the materials'."))
	);
	// clang-format on
};
REGISTER_SERIALIZABLE(Ip2_CohHertzMindlinMat_CohHertzMindlinMat_CohHertzMindlinPhys);

class Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin : public LawFunctor, public FusedLaw {
public:
	enum class Rolling { Standard, Relative };
	enum class RollingForce { ElasticDamping, Elastic, Net };
	bool go(shared_ptr<IGeom>& ig, shared_ptr<IPhys>& ip, Interaction* I) override;
	// FusedLaw: what an interaction loop needs to compute this law's contacts without dispatch.
	bool              fuses(const IPhys& phys, const IPhysFunctor& ip2) const override;
	bool              contact(ScGeom* g, IPhys* p, const Pair& b) override; // the law itself, on an up-to-date ScGeom
	void              beginStep(Scene* scene) override; // the facets' vertices of the step (facetPatches)
	void              finishStep(Scene* scene, const BodyArrays* bodies) override; // rolling torques per body (kernels/rolling_friction.hpp)
	shared_ptr<IPhys> copyPhys(const IPhys& p, const std::shared_ptr<drummix::Arena>& arena) const override;
	size_t            physBytes() const override { return sizeof(CohHertzMindlinPhys); }
	// The compact state's record: the tangential spring and the per-contact constants, as
	// contact() reads them from CohHertzMindlinPhys (112 bytes against the object's 336).
	struct Record {
		Vector3r shearDisp;
		Real     K, Estar, Gstar, Rstar, mstar, beta, muS, muR, kCoh, particleRadius, partnerRadius;
	};
	size_t recordBytes() const override { return sizeof(Record); }
	void   loadRecord(const IPhys& p, void* record) const override;
	void   storeRecord(const void* record, IPhys& p) const override;
	bool   contactRecord(const Geometry& g, void* record, const Pair& b) override;
	void postLoad(Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin&);
	FUNCTOR2D(ScGeom, CohHertzMindlinPhys);
	drummix::kernels::AreaLaw area_ = drummix::kernels::AreaLaw::EdemV1;
	Rolling                   rolling_ = Rolling::Standard;
	RollingForce              rollingForce_ = RollingForce::ElasticDamping;
	// What the contacts of one thread add to each body's rolling resistance in a step.
	struct RollingShare {
		Real     limit = 0;                     // sum of mu_r |F_n| arm [N m]
		Vector3r partnerSpin = Vector3r::Zero(); // relative model: sum of limit x the partner's spin [N m rad/s]
	};
	struct alignas(64) ThreadShares {
		const Scene*              scene   = nullptr;
		long                      iter    = -1;
		bool                      pending = false; // written in this step, not yet applied
		std::vector<RollingShare> body;            // by id
	};
	static constexpr int      maxThreads = 256;
	std::vector<ThreadShares> shares_ = std::vector<ThreadShares>(maxThreads);
	FacetPatches              patches_;
	// The law once the spring is in this step's tangent plane (xi) and the overlap is positive:
	// on the objects (Objects: writes every output of p, and the energies) or on a record r
	// (writes its spring only). One body of arithmetic for contact() and contactRecord().
	template <bool Objects> bool law(const Geometry& g, const Record& c, Vector3r xi, const Pair& b, CohHertzMindlinPhys* p, Record* r);
	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS_CTOR(Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin, LawFunctor,
		"EDEM-equivalent cohesive Hertz-Mindlin law on :yref:`ScGeom`: Hertz normal force with EDEM damping "
		"(-2 sqrt(5/6) beta sqrt(S_n m*) v_n), incremental Mindlin tangential force with damping and a Coulomb limit "
		"(no damping while sliding), rolling friction, and linear cohesion F = k A(delta) active only in contact "
		"(no hysteresis). Rolling friction is applied per body once all contacts of the step are known: "
		":yref:`VerletInteractionLoop` does it at the end of its step; with YADE's :yref:`InteractionLoop`, put "
		":yref:`BoundedRollingFriction` right after it (a law with mu_r > 0 stops the run with a message otherwise). "
		"With :yref:`Scene.trackEnergy` on, adds 'elastPotential' and 'cohesionPotential' (state, "
		"reset every step) and 'normDampDissip', 'tangDampDissip', 'frictionDissip', 'rollingDissip' (the energy the rolling "
		"torques take out of the bodies' spins), 'shearStiffnessWork' (minus the change of the tangential springs' energy "
		"1/2 S_t |xi|^2 as S_t follows the overlap; accumulated) to :yref:`Scene.energy` [J].",
		((std::string, areaLaw, "EdemV1", Attr::triggerPostLoad, "Cohesion contact-area law: 'EdemV1' (default; A = 4 pi R* delta between particles, 2 pi R delta against geometry; the one for which the paper's k values mean low/high cohesion), 'EdemV2' (pi R* delta), 'ExactDisc' (exact intersection disc)."))
		((std::string, rollingModel, "standard", Attr::triggerPostLoad, "'standard' (default, EDEM): each body's own spin is resisted by a torque of at most M = sum over its contacts of mu_r |F_n| r_i (r_i its centre's distance to the contact point); 'relative' (as LIGGGHTS cdt, EDEM RVD): its spin is brought towards the M-weighted mean, over its contacts, of the spin at which that pair's relative rolling stops (twist about the normal not resisted; a kinematic partner keeps its spin, two dynamic spheres share the change as their inertias do), with M = sum of mu_r |F_n| R*. Applied per body after all contacts of the step: the torque that stops that spin in this step if it is at most M, else M along it (no chatter at rest; while rolling, EDEM's constant torque)."))
		((std::string, rollingNormalForce, "elastic+damping", Attr::triggerPostLoad, "Which |F_n| feeds rolling friction: 'elastic+damping' (default, the Hertz model's force with its damping), 'elastic' (F_e only: LIGGGHTS' rolling_friction cdt takes k_n delta, this force) or 'net' (with cohesion)."))
		((bool, clipRepulsive, false, , "Clip elastic + damping normal force at zero so damping never pulls (YADE's choice). Default false, as LIGGGHTS."))
		((bool, cohesionReducesFriction, false, , "If true the Coulomb limit uses the net normal force including the cohesive pull (LIGGGHTS tangential_reduce); default false: mu_s |F_e + F_d|."))
		((bool, neverErase, false, , "Keep interactions whose overlap became negative (forces zero); only for use together with another law that needs them."))
		((bool, facetPatches, true, , "One contact per flat patch of a facet mesh: a sphere touching the edge or vertex shared by neighbouring facets (the diagonal of a quad, a vertex of six triangles, a convex edge) gets the force of the one facet that owns that point of the surface, not of each facet (see :yref:`patchOwner<CohHertzMindlinPhys.patchOwner>`); facets are neighbours when they share a vertex (to 1e-6 of the shortest facet edge; in an orthogonal periodic cell also across the period). False: YADE's behaviour, one full contact per facet [bool]."))
		((int, elastPotIx, -1, (Attr::hidden | Attr::noSave), "Energy index (elastPotential)."))
		((int, cohPotIx, -1, (Attr::hidden | Attr::noSave), "Energy index (cohesionPotential)."))
		((int, normDampIx, -1, (Attr::hidden | Attr::noSave), "Energy index (normDampDissip)."))
		((int, tangDampIx, -1, (Attr::hidden | Attr::noSave), "Energy index (tangDampDissip)."))
		((int, frictionIx, -1, (Attr::hidden | Attr::noSave), "Energy index (frictionDissip)."))
		((int, rollingIx, -1, (Attr::hidden | Attr::noSave), "Energy index (rollingDissip)."))
		((int, shearStiffIx, -1, (Attr::hidden | Attr::noSave), "Energy index (shearStiffnessWork)."))
		,
		/* ctor */
	);
	// clang-format on
};
REGISTER_SERIALIZABLE(Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin);

class BoundedRollingFriction : public GlobalEngine {
public:
	void action() override;
	// clang-format off
	YADE_CLASS_BASE_DOC(BoundedRollingFriction, GlobalEngine,
		"Applies the rolling friction of :yref:`Law2_ScGeom_CohHertzMindlinPhys_CohHertzMindlin` for YADE's own "
		":yref:`InteractionLoop`: put it right after the loop (before the integrator) in :yref:`O.engines<Omega.engines>`. "
		"Per body, with every contact of the step known: the torque that would stop its spin in this step (given all torques "
		"added so far) if within its rolling limit, else the limit along it. :yref:`VerletInteractionLoop` does the same by "
		"itself; this engine then finds nothing left to do.");
	// clang-format on
};
REGISTER_SERIALIZABLE(BoundedRollingFriction);

} // namespace yade
