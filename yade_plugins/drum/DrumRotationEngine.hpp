// Rigid rotation of a drum shell and its baffles (facets, or any kinematic bodies).
#pragma once
#include <core/PartialEngine.hpp>
#include <vector>

namespace yade {

class DrumRotationEngine : public PartialEngine {
public:
	void action() override;
	// Forget the reference poses: the next step takes the bodies' current poses as angle 0.
	void resetReference();
	Real angleAt(Real time) const;
	Real speedAt(Real time) const;
	Real revolutions() const;
	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS_CTOR_PY(DrumRotationEngine, PartialEngine,
		"Turns the bodies in :yref:`ids<PartialEngine.ids>` rigidly about an axis at a prescribed speed, for a rotating "
		"drum made of facets. Every step sets each body's position and orientation from the analytically integrated angle "
		"(no drift over any number of revolutions), its velocity to omega x (pos - center) and its angular velocity to "
		"omega, so a contact law sees the true wall velocity omega x r at the contact point. Put it before the collider "
		"in :yref:`O.engines<Omega.engines>`; the bodies must be non-dynamic. Works in periodic and aperiodic scenes.",
		((Real, rpm, 10, Attr::triggerPostLoad, "Rotation speed after the ramp [rev/min], > 0; positive is counter-clockwise about :yref:`axis<DrumRotationEngine.axis>`."))
		((Real, rampTime, 0, Attr::triggerPostLoad, "Duration of the linear speed ramp from 0 to :yref:`rpm<DrumRotationEngine.rpm>` [s], >= 0."))
		((Real, startTime, 0, , "Scene time at which rotation starts (t = 0 of the drum) [s]."))
		((Vector3r, axis, Vector3r::UnitY(), Attr::triggerPostLoad, "Rotation axis (normalized on assignment) [-]."))
		((Vector3r, center, Vector3r::Zero(), , "A point on the rotation axis [m]."))
		((Real, angle, 0, Attr::readonly, "Angle turned since :yref:`startTime<DrumRotationEngine.startTime>` [rad]."))
		((Real, omega, 0, Attr::readonly, "Current angular speed [rad/s]."))
		((std::vector<Se3r>, refPose, , Attr::readonly, "Pose (position [m], orientation) of each body at angle 0, taken on the first step."))
		,
		/* ctor */
		,
		.add_property("revolutions", &DrumRotationEngine::revolutions, "Revolutions turned since startTime, angle / 2 pi [-].")
		.def("angleAt", &DrumRotationEngine::angleAt, (boost::python::arg("time")), "Angle [rad] the drum has turned at scene time *time* [s].")
		.def("speedAt", &DrumRotationEngine::speedAt, (boost::python::arg("time")), "Angular speed [rad/s] at scene time *time* [s].")
		.def("resetReference", &DrumRotationEngine::resetReference, "Take the bodies' current poses as angle 0 at the next step (after changing ids).")
	);
	// clang-format on
	void postLoad(DrumRotationEngine&);
};
REGISTER_SERIALIZABLE(DrumRotationEngine);

} // namespace yade
