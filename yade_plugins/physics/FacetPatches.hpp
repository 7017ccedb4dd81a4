// Which facets of a scene share vertices, so that a sphere touching several facets of one flat
// patch gets one contact (kernels/facet_patch.hpp has the rule).
#pragma once
#include <core/Body.hpp>
#include <lib/base/Math.hpp>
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

	struct Neighbour {
		Body::id_t    id;
		unsigned char mine, theirs; // one shared vertex: its index in this facet and in the neighbour
	};
	struct Adjacency {
		const Scene*                        scene  = nullptr;
		size_t                              bodies = 0;
		std::vector<std::vector<Neighbour>> neighbours; // by body id
	};
	static std::shared_ptr<const Adjacency> build(const Scene* scene);

private:
	std::shared_ptr<const Adjacency> current(const Scene* scene);
	std::shared_ptr<const Adjacency> adjacency_; // replaced whole (atomic_load/store), never changed
	std::mutex                       buildMutex_;
};

} // namespace yade
