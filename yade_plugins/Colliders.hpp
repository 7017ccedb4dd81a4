// The colliders the Verlet path and the lean integrator rely on: they run again as soon as a body
// may have left its bounds (strides through Bound.sweepLength) and count their runs.
#pragma once
#include "GridCollider.hpp"
#include <pkg/common/InsertionSortCollider.hpp>
#include <typeinfo>

namespace yade {

// Runs so far of a known collider (exactly these classes), -1 for any other engine.
inline long colliderRuns(const Engine& e)
{
	const std::type_info& t = typeid(e);
	if (t == typeid(InsertionSortCollider)) return static_cast<const InsertionSortCollider&>(e).numAction;
	if (t == typeid(GridCollider)) return static_cast<const GridCollider&>(e).numAction;
	return -1;
}

} // namespace yade
