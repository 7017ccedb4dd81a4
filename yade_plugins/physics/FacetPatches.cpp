#include "physics/FacetPatches.hpp"
#include "physics/kernels/facet_patch.hpp"
#include <core/Scene.hpp>
#include <pkg/common/Facet.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <unordered_map>

namespace yade {

namespace k = drummix::kernels;

namespace {
	std::array<Vector3r, 3> globalVertices(const Body& b, const Facet& f)
	{
		const Se3r& se3 = b.state->se3;
		return { se3.position + se3.orientation * f.vertices[0], se3.position + se3.orientation * f.vertices[1],
			 se3.position + se3.orientation * f.vertices[2] };
	}
	const Facet* facetOf(const shared_ptr<Body>& b) { return b && b->shape && b->state ? dynamic_cast<const Facet*>(b->shape.get()) : nullptr; }

	struct KeyHash {
		size_t operator()(const std::array<long long, 3>& k) const
		{
			return static_cast<size_t>(k[0] * 73856093LL ^ k[1] * 19349663LL ^ k[2] * 83492791LL);
		}
	};
}

// Vertices are matched on a grid of cells of 10x the matching tolerance (each vertex looked up in
// the 27 cells around its own), in an orthogonal periodic cell after wrapping into the period,
// so that a ring's vertices at y = L meet the next ring's at y = 0.
std::shared_ptr<const FacetPatches::Adjacency> FacetPatches::build(const Scene* scene)
{
	auto         adj = std::make_shared<Adjacency>();
	auto&        bodies = *scene->bodies;
	adj->scene          = scene;
	adj->bodies         = bodies.size();
	adj->neighbours.resize(bodies.size());
	struct Vertex {
		Body::id_t    id;
		unsigned char index;
		Vector3r      p;
	};
	std::vector<Vertex> vertices;
	Real                minEdge = std::numeric_limits<Real>::infinity();
	for (const auto& b : bodies) {
		const Facet* f = facetOf(b);
		if (!f) continue;
		adj->facets.push_back(b->id);
		const auto v = globalVertices(*b, *f);
		for (unsigned char i = 0; i < 3; i++) {
			vertices.push_back({ b->id, i, v[i] });
			minEdge = std::min(minEdge, (v[(i + 1) % 3] - v[i]).norm());
		}
	}
	if (vertices.empty() || !(minEdge > 0)) return adj;
	const Real tol       = 1e-6 * minEdge;
	const Real cell      = 10 * tol;
	const bool orthogonal = scene->isPeriodic && scene->cell->hSize.isDiagonal();
	auto       canonical = [&](Vector3r p) {
                if (!orthogonal) return p;
                p                   = scene->cell->wrapPt(p);
                const Vector3r size = scene->cell->getSize();
                for (int a = 0; a < 3; a++)
                        if (size[a] - p[a] < tol) p[a] -= size[a];
                return p;
	};
	std::unordered_map<std::array<long long, 3>, std::vector<size_t>, KeyHash> grid;
	std::vector<std::array<long long, 3>>                                       keys(vertices.size());
	for (size_t i = 0; i < vertices.size(); i++) {
		vertices[i].p = canonical(vertices[i].p);
		for (int a = 0; a < 3; a++)
			keys[i][a] = std::llround(vertices[i].p[a] / cell);
		grid[keys[i]].push_back(i);
	}
	for (size_t i = 0; i < vertices.size(); i++) {
		const Vertex& v    = vertices[i];
		auto&         list = adj->neighbours[v.id];
		for (int dx = -1; dx <= 1; dx++)
			for (int dy = -1; dy <= 1; dy++)
				for (int dz = -1; dz <= 1; dz++) {
					const auto it = grid.find({ keys[i][0] + dx, keys[i][1] + dy, keys[i][2] + dz });
					if (it == grid.end()) continue;
					for (const size_t j : it->second) {
						const Vertex& w = vertices[j];
						if (w.id == v.id || (w.p - v.p).norm() > tol) continue;
						if (std::none_of(list.begin(), list.end(), [&](const Neighbour& n) { return n.id == w.id; }))
							list.push_back({ w.id, v.index, w.index });
					}
				}
	}
	// A fixed order (by id) for any hash layout.
	for (auto& list : adj->neighbours)
		std::sort(list.begin(), list.end(), [](const Neighbour& a, const Neighbour& b) { return a.id < b.id; });
	return adj;
}

std::shared_ptr<const FacetPatches::Adjacency> FacetPatches::current(const Scene* scene)
{
	auto adj = std::atomic_load(&adjacency_);
	if (adj && adj->scene == scene && adj->bodies == scene->bodies->size()) return adj;
	const std::lock_guard<std::mutex> lock(buildMutex_);
	adj = std::atomic_load(&adjacency_);
	if (adj && adj->scene == scene && adj->bodies == scene->bodies->size()) return adj;
	adj = build(scene);
	std::atomic_store(&adjacency_, adj);
	return adj;
}

void FacetPatches::prepare(const Scene* scene)
{
	preparedIter_ = -1;
	const auto adj = std::atomic_load(&adjacency_);
	if (!adj || adj->scene != scene || adj->bodies != scene->bodies->size()) return;
	if (adj != preparedAdjacency_) {
		preparedAdjacency_ = adj;
		slot_.assign(adj->bodies, -1);
		for (size_t i = 0; i < adj->facets.size(); i++)
			slot_[adj->facets[i]] = static_cast<int>(i);
		triangles_.resize(adj->facets.size());
	}
	for (size_t i = 0; i < adj->facets.size(); i++) {
		const shared_ptr<Body>& b = Body::byId(adj->facets[i], const_cast<Scene*>(scene));
		triangles_[i].facet       = facetOf(b);
		if (triangles_[i].facet) triangles_[i].v = globalVertices(*b, *triangles_[i].facet);
	}
	preparedIter_ = scene->iter;
}

bool FacetPatches::triangle(const Scene* scene, Body::id_t id, bool prepared, std::array<Vector3r, 3>& v) const
{
	if (prepared && id >= 0 && static_cast<size_t>(id) < slot_.size() && slot_[id] >= 0 && triangles_[slot_[id]].facet) {
		v = triangles_[slot_[id]].v;
		return true;
	}
	const shared_ptr<Body>& b = Body::byId(id, const_cast<Scene*>(scene));
	const Facet*            f = facetOf(b);
	if (!f) return false;
	v = globalVertices(*b, *f);
	return true;
}

bool FacetPatches::owns(const Scene* scene, Body::id_t facet, const Vector3r& centre, Real radius)
{
	// (prepare() ran for this step: the facets and the adjacency without a body read or an atomic load)
	const bool              prepared = preparedIter_ == scene->iter && preparedAdjacency_->scene == scene;
	std::array<Vector3r, 3> v;
	if (!triangle(scene, facet, prepared, v)) return true;
	const auto cp  = k::closestPointOnTriangle(centre, v[0], v[1], v[2]);
	const Real tol = 1e-6 * radius;
	if (cp.interior && !k::nearBoundary(cp.point, v[0], v[1], v[2], tol)) return true;
	const std::shared_ptr<const Adjacency> fetched = prepared ? nullptr : current(scene);
	const Adjacency&                       adj     = prepared ? *preparedAdjacency_ : *fetched;
	if (static_cast<size_t>(facet) >= adj.neighbours.size()) return true;
	const Real distance = (centre - cp.point).norm();
	for (const Neighbour& n : adj.neighbours[facet]) {
		std::array<Vector3r, 3> w;
		if (!triangle(scene, n.id, prepared, w)) continue;
		// The neighbour's image that touches this facet (a periodic cell: across the period). A
		// shift of rounding size is not applied, so that this facet and the neighbour see each
		// other's triangle with the same bits and a tie has exactly one owner.
		const Vector3r shift = v[n.mine] - w[n.theirs];
		if (shift.norm() > tol)
			for (auto& p : w)
				p += shift;
		if ((cp.point - k::closestPointOnTriangle(cp.point, w[0], w[1], w[2]).point).norm() > tol) continue;
		const Real other = (centre - k::closestPointOnTriangle(centre, w[0], w[1], w[2]).point).norm();
		if (k::yieldsTo(distance, facet, other, n.id)) return false;
	}
	return true;
}

} // namespace yade
