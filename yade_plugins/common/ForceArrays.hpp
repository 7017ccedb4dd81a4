// O.forces' summed force and torque arrays, read and added to directly by the fused loop and the
// lean integrator (ForceContainer's per-call getForce/addForce go into libyade every time).
#pragma once
#include <core/ForceContainer.hpp>
#include <cstddef>

namespace yade {

struct ForceArrays {
	Vector3r* forces  = nullptr; // null: not available, use the container's calls
	Vector3r* torques = nullptr;
};

// The arrays that addForceUnsynced adds to and getForce reads after sync(), sized for bodies
// 0..nb-1 first; given only when the last body's entries lie where the first's say. They are the
// container's own (not const): getForceUnsynced is how it lends them.
inline ForceArrays summedForceArrays(ForceContainer& fc, size_t nb)
{
	if (nb == 0) return {};
	const auto last = static_cast<Body::id_t>(nb - 1);
	fc.addMaxId(last);
	fc.syncSizesOfContainers();
	auto* f0 = const_cast<Vector3r*>(&fc.getForceUnsynced(0));
	auto* t0 = const_cast<Vector3r*>(&fc.getTorqueUnsynced(0));
	if (&fc.getForceUnsynced(last) != f0 + last || &fc.getTorqueUnsynced(last) != t0 + last) return {};
	return { f0, t0 };
}

} // namespace yade
