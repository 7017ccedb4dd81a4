// Which facets of a scene share vertices, so that a sphere touching several facets of one flat
// patch gets one contact (kernels/facet_patch.hpp has the rule).
#pragma once
#include <core/Body.hpp>
#include <lib/base/Math.hpp>
#include <array>
#include <memory>
#include <mutex>
#include <vector>

namespace yade {

class Scene;
class Facet;

class FacetPatches {
public:
	// Whether the contact of facet `facet` with a sphere of radius `radius` centred at `centre`
	// (the image that touches it, global coordinates) carries force. Thread-safe; the adjacency
	// is found from the facets' positions when first needed and again when the number of bodies
	// changes (facets moved apart from Python later keep their old neighbours).
	bool owns(const Scene* scene, Body::id_t facet, const Vector3r& centre, Real radius);
	// Each facet's global vertices for the contacts of one step, computed once here instead of
	// for each contact (the same arithmetic: the same bits). On one thread, before the contacts;
	// valid in this iteration until release() (call it once the step's contacts are done: the
	// facets may move before the next). Only once owns() has found the adjacency for the current
	// bodies: found earlier, from the facets of another step, it could differ.
	void prepare(const Scene* scene);
	void release() { preparedIter_ = -1; }

	struct Neighbour {
		Body::id_t    id;
		unsigned char mine, theirs; // one shared vertex: its index in this facet and in the neighbour
	};
	struct Adjacency {
		const Scene*                        scene  = nullptr;
		size_t                              bodies = 0;
		std::vector<std::vector<Neighbour>> neighbours; // by body id
		std::vector<Body::id_t>             facets;     // the bodies that were facets
	};
	static std::shared_ptr<const Adjacency> build(const Scene* scene);

private:
	std::shared_ptr<const Adjacency> current(const Scene* scene);
	struct Triangle {
		const Facet*            facet = nullptr; // null: no longer a facet (owns() reads the body)
		std::array<Vector3r, 3> v;
	};
	// The facet of a prepared step, or its body's shape and vertices now; false: not a facet.
	bool triangle(const Scene* scene, Body::id_t id, bool prepared, std::array<Vector3r, 3>& v) const;
	std::vector<Triangle>            triangles_; // the prepared step's, one per facet of preparedAdjacency_
	std::vector<int>                 slot_;      // by body id: its index in triangles_, or -1
	long                             preparedIter_ = -1; // for preparedAdjacency_->scene
	std::shared_ptr<const Adjacency> preparedAdjacency_;
	std::shared_ptr<const Adjacency> adjacency_; // replaced whole (atomic_load/store), never changed
	std::mutex                       buildMutex_;
};

} // namespace yade
