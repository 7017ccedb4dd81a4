#include "drum/DrumRotationEngine.hpp"
#include "drum/kernels/rigid_rotation.hpp"
#include <core/Scene.hpp>
#include <cmath>
#include <stdexcept>
#include <string>

namespace yade {

YADE_PLUGIN((DrumRotationEngine));

namespace k = drummix::kernels;

void DrumRotationEngine::postLoad(DrumRotationEngine&)
{
	if (!(rpm > 0) || !std::isfinite(rpm)) throw std::invalid_argument("DrumRotationEngine: rpm=" + std::to_string(rpm) + " (allowed: > 0 rev/min)");
	if (!(rampTime >= 0) || !std::isfinite(rampTime))
		throw std::invalid_argument("DrumRotationEngine: rampTime=" + std::to_string(rampTime) + " (allowed: >= 0 s)");
	if (!(axis.norm() > 0) || !axis.allFinite()) throw std::invalid_argument("DrumRotationEngine: axis must be a finite non-zero vector");
	axis.normalize();
}

Real DrumRotationEngine::angleAt(Real time) const { return k::rampedAngle(k::rpmToRadPerSec(rpm), rampTime, time - startTime); }
Real DrumRotationEngine::speedAt(Real time) const { return k::rampedSpeed(k::rpmToRadPerSec(rpm), rampTime, time - startTime); }
Real DrumRotationEngine::revolutions() const { return angle / (2 * M_PI); }

void DrumRotationEngine::resetReference()
{
	refPose.clear();
}

void DrumRotationEngine::action()
{
	const Real theta = angleAt(scene->time);
	if (refPose.size() != ids.size()) {
		// Reference = current pose turned back to angle 0, so a late start is consistent.
		const Quaternionr back(AngleAxisr(-theta, axis));
		refPose.resize(ids.size());
		for (size_t i = 0; i < ids.size(); ++i) {
			const shared_ptr<Body>& b = Body::byId(ids[i], scene);
			if (!b) throw std::invalid_argument("DrumRotationEngine: no body with id " + std::to_string(ids[i]));
			if (b->isDynamic()) throw std::invalid_argument("DrumRotationEngine: body " + std::to_string(ids[i]) + " is dynamic; drum bodies must be fixed");
			refPose[i].position    = center + back * (b->state->pos - center);
			refPose[i].orientation = back * b->state->ori;
		}
	}
	angle = theta;
	omega = speedAt(scene->time);
	const Quaternionr rot(AngleAxisr(theta, axis));
	const Vector3r    w = omega * axis;
	// Each body's pose is its own: the bodies are shared among the threads.
#ifdef YADE_OPENMP
#pragma omp parallel for schedule(static)
#endif
	for (long i = 0; i < static_cast<long>(ids.size()); ++i) {
		State* s  = Body::byId(ids[i], scene)->state.get();
		s->pos    = center + rot * (refPose[i].position - center);
		s->ori    = (rot * refPose[i].orientation).normalized();
		s->vel    = w.cross(s->pos - center);
		s->angVel = w;
	}
}

} // namespace yade
