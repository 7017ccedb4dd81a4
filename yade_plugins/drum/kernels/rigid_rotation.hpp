// Prescribed rigid rotation about a fixed axis with an optional linear ramp-up of the speed.
// The angle is integrated analytically, so the pose after any number of revolutions has no
// accumulated drift (a velocity-only kinematic engine grows the radius by (w dt)^2/2 a step).
#pragma once
#include <algorithm>
#include <cmath>

namespace drummix::kernels {

inline double rpmToRadPerSec(double rpm) { return rpm * 2.0 * M_PI / 60.0; }

// Angular speed [rad/s] at time t [s] since the start: omega * min(t / ramp, 1); 0 before start.
inline double rampedSpeed(double omega, double ramp, double t)
{
	if (t <= 0) return 0;
	return (ramp > 0 && t < ramp) ? omega * t / ramp : omega;
}

// Angle [rad] turned by time t: the integral of rampedSpeed.
inline double rampedAngle(double omega, double ramp, double t)
{
	if (t <= 0) return 0;
	if (ramp > 0 && t < ramp) return 0.5 * omega * t * t / ramp;
	return omega * (t - 0.5 * std::max(ramp, 0.0));
}

} // namespace drummix::kernels
