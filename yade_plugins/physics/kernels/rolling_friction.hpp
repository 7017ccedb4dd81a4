// Bounded rolling friction, applied per body after all contacts of a step are known.
//
// Each contact only adds to its bodies' rolling limit M = sum mu_r |F_n| r (and, for the relative
// model, the weights of the partners' spins). Then, per body, the trial torque is the one that
// stops its spin (relative to its partners, for the relative model) in this step given every
// other torque on it; it is applied when |trial| <= M (the body stops: static rolling
// resistance), else M along it. While a sphere rolls on a plane the trial is antiparallel to its
// spin and the torque is EDEM's constant -mu_r |F_n| r w/|w|; at rest nothing chatters, because
// no torque larger than what stops the spin is ever applied (Kratos DEM's bounded rolling
// friction has this form). Nothing depends on how many interactions a body has.
// Vec is any Eigen-like 3-vector.
#pragma once
#include <cmath>

namespace drummix::kernels {

// One contact's share of a body's rolling limit mu_r |F_n| arm   [N m]
// arm: the standard model's distance from the body's centre to the contact point, the
// relative model's R*   [m]
template <typename Real> Real rollingLimit(Real muR, Real Fn, Real arm) { return muR * std::abs(Fn) * arm; }

// The torque that makes the body's spin equal targetSpin after this step, given the other
// torques on it: -(I (w - w_target) / dt + otherTorque), I the principal inertia (per axis)
// [N m]. Standard model: targetSpin = 0; relative model: the limit-weighted mean of the partners'
// spins.
template <typename Vec, typename Real> Vec rollingTrialTorque(const Vec& inertia, const Vec& angVel, const Vec& targetSpin, const Vec& otherTorque, Real dt)
{
	return -(inertia.cwiseProduct(angVel - targetSpin) / dt + otherTorque);
}

// The trial torque if within the limit, else the limit along it   [N m]
template <typename Vec, typename Real> Vec boundedRollingTorque(const Vec& trial, Real limit)
{
	const Real t = trial.norm();
	if (!(t > limit)) return trial;
	return (limit / t) * trial;
}

// Work done on the body by the rolling torque in one leapfrog step [J] (<= 0 when it brakes):
// tau . (w_old + w_new) / 2 dt with w_new = w_old + dt totalTorque / I, which is the rolling
// torque's exact share of the rotational kinetic energy change 1/2 I (w_new^2 - w_old^2).
template <typename Vec, typename Real> Real rollingStepWork(const Vec& torque, const Vec& angVel, const Vec& totalTorque, const Vec& inertia, Real dt)
{
	const Vec mid = angVel + (Real(0.5) * dt) * totalTorque.cwiseQuotient(inertia);
	return torque.dot(mid) * dt;
}

} // namespace drummix::kernels
