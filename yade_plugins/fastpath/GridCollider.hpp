// Collider on a uniform grid of cells (linked cells), with InsertionSortCollider's strides.
#pragma once
#include <pkg/common/Collider.hpp>
#include <pkg/dem/NewtonIntegrator.hpp>
#include <vector>

namespace yade {


class GridCollider : public Collider {
public:
	void action() override;
	bool isActivated() override;
	// Called (from several threads) by InteractionContainer::conditionalyEraseNonReal.
	bool               shouldBeErased(Body::id_t id1, Body::id_t id2, Scene*) const;
	void               postLoad(GridCollider&); // checks sortInterval

private:
	// A body whose bounds fit in one grid cell, in the grid's order (by cell, then id).
	struct Box {
		Vector3r   lo, hi; // bounds, on periodic axes moved by whole periods so that lo is in the cell
		Body::id_t id;
	};
	struct NewPair {
		Body::id_t id1, id2;
		Vector3i   cellDist;
	};
	// Bounds of every body (by id) as the last run saw them.
	std::vector<Real>       minima_, maxima_;
	std::vector<char>       bounded_;
	std::vector<mask_t>     mask_;
	std::vector<char>       standalone_;
	std::vector<Box>        boxes_;
	std::vector<int>        cellStart_;   // boxes_ of cell c: [cellStart_[c], cellStart_[c+1])
	std::vector<int>        bodyCell_;    // by id: the cell a binned body is in at this run, -1 for the others
	std::vector<Body::id_t> large_;       // bounds larger than a cell
	std::vector<std::vector<NewPair>> found_; // per chunk of cells, then per chunk of large bodies
	static constexpr int  cellsPerChunk = 64;
	static constexpr long largePerChunk = 8;
	struct PairIds {
		Body::id_t id1, id2; // smaller id first
		bool       erase;
	};
	std::vector<PairIds>    pairIds_;      // the container's pairs, by position
	// The container as the last run left it, by position: each interaction held (so that no
	// address is reused while listed) with its ids, so that a run reads an interaction object
	// only where the container changed or the pair's bounds parted (one cache miss each).
	std::vector<shared_ptr<Interaction>>           seen_;
	std::vector<std::pair<Body::id_t, Body::id_t>> seenIds_; // smaller id first
	std::vector<int>        partnerStart_; // partners_ of id: [partnerStart_[id], partnerStart_[id+1])
	std::vector<Body::id_t> partners_;     // the larger ids of the container's pairs, by the smaller
	bool                    periodic_ = false;
	// The grid is gridSize cells of cellSize (attributes) from lo_.
	Vector3r lo_ = Vector3r::Zero(), invWidth_ = Vector3r::Ones(), size_ = Vector3r::Ones(), invSize_ = Vector3r::Ones();
	bool     strideActive_ = false;
	long     lastRunIter_  = -1; // iteration of this object's last run (-1: none yet)

	bool overlap(Body::id_t id1, Body::id_t id2, Vector3i* cellDist) const; // null: the decision only
	void gatherBounds();
	void buildGrid();
	void findNewPairs(int threads);
	// The cells a box [lo, hi] may share with the boxes of the grid, per axis: first and count.
	void cellRange(int axis, Real lo, Real hi, int& first, int& count) const;
	int  wrapCell(int axis, int c) const;
	void candidate(Body::id_t id1, Body::id_t id2, std::vector<NewPair>& out);
	void scanInteractions(int threads);
	bool exists(Body::id_t id1, Body::id_t id2) const; // id1 < id2
	void sortContainer();

	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS_CTOR_PY(GridCollider, Collider,
		"Collider that finds the overlapping :yref:`Aabb` of bodies on a uniform grid of cells (the linked-cell method) "
		"instead of sorting bounds along the axes. Each run bins every body whose bounds fit in a cell by its lower "
		"corner, tests it against the bodies of the 27 cells around (fewer if the grid has fewer than 3 cells on an "
		"axis) and tests each larger body (a facet, a wall) against the bodies of the cells its bounds cover; every "
		"pair is decided with :yref:`InsertionSortCollider`'s own overlap test (periodic images and "
		":yref:`overlapTolerance<GridCollider.overlapTolerance>` included), so the potential contacts it keeps are the "
		"same pairs, with the same :yref:`cellDist<Interaction.cellDist>`. A run costs the same whatever the bodies "
		"did since the last one: where InsertionSortCollider pays for every bound that passed another (many, in a "
		"flowing bed between strided runs, and serially in periodic cells), this one scans a fixed neighbourhood, in "
		"parallel. New interactions are created in the grid's order (deterministic, the same for any number of "
		"threads), so the container's order, and with it the order in which forces are summed, differs from "
		"InsertionSortCollider's: trajectories agree with that collider's to rounding, not bit for bit.\n\n"
		"Strides are InsertionSortCollider's: bounds are enlarged by :yref:`verletDist<GridCollider.verletDist>` (the "
		":yref:`BoundDispatcher` does it, with the same settings) and the collider runs again when "
		":yref:`NewtonIntegrator` reports a body beyond its :yref:`Bound.sweepLength`, when bodies were added or "
		"removed, when :yref:`O.interactions<Omega.interactions>` was cleared or when a sort is requested. "
		"Periodic cells must not be sheared; no body's bounds may span more than half the cell unless "
		":yref:`allowBiggerThanPeriod<GridCollider.allowBiggerThanPeriod>`.",
		((Real, verletDist, ((void)"Automatically initialized", -.5), , "Length by which bounds are enlarged, so that the collider need not run every step; 0 disables strides; a negative value is replaced at the first run by its magnitude times the smallest sphere's radius (as :yref:`InsertionSortCollider.verletDist`) [m]."))
		((int, targetInterv, 100, , "As :yref:`InsertionSortCollider.targetInterv`: target number of steps between runs, used to give slower bodies a smaller sweep length if > 0; else every body is swept by verletDist [steps]."))
		((Real, updatingDispFactor, -1, , "As :yref:`InsertionSortCollider.updatingDispFactor`: a bound is updated only if updatingDispFactor x displacement > sweep length, when > 0 [-]."))
		((Real, minSweepDistFactor, 0.1, , "As :yref:`InsertionSortCollider.minSweepDistFactor`: the smallest sweep length, as a fraction of verletDist [-]."))
		((Real, maxSweepFactor, 1, , "Largest sweep length as a multiple of verletDist, >= 1 [-]. YADE's bound dispatcher gives each body the sweep it would cross in targetInterv steps at its speed since the last run, capped at verletDist (1, the default, as InsertionSortCollider): the fastest bodies (particles thrown off a baffle) then leave their bounds within a few steps and make the collider run far more often than targetInterv. A larger cap lets them keep targetInterv's sweep too; only bodies that move that fast get the larger bounds, and the smallest sweep (minSweepDistFactor x verletDist) is kept. The cap stays 1 where YADE's dispatcher gives every body the cap (at iteration 0, in a second run within one step, with targetInterv <= 0: sweeps then shrink by at most a tenth a run) and at this collider object's first run (also after a load). A body added later may get the raised cap at its first run."))
		((Real, overlapTolerance, 1e-7, , "As :yref:`InsertionSortCollider.overlapTolerance`: bounds closer than this fraction of the period on a periodic axis count as overlapping [-]."))
		((bool, allowBiggerThanPeriod, false, , "As :yref:`InsertionSortCollider.allowBiggerThanPeriod`: accept bodies whose bounds span more than half the periodic cell (they then overlap every body along that axis, without a period) [bool]."))
		((bool, doSort, false, , "Run at the next step even if no body has left its bounds (all pairs are found anew at every run anyway) [bool]."))
		((Real, fastestBodyMaxDist, 0, Attr::noSave, "Normalised largest displacement since the last run, as :yref:`NewtonIntegrator` reported it (>= 1: a body may have left its bounds) [-]."))
		((shared_ptr<NewtonIntegrator>, newton, shared_ptr<NewtonIntegrator>(), , "The :yref:`NewtonIntegrator` whose displacement report triggers the runs; found in :yref:`O.engines<Omega.engines>` at the first run if not set."))
		((int, numAction, 0, , "Runs so far [count]."))
		((int, sortInterval, 8, (Attr::noSave | Attr::triggerPostLoad), "Every this many runs, put :yref:`O.interactions<Omega.interactions>` in the grid's order: each interaction by the cell of its binned body (the smaller id's if both are; the facets of a full-size drum are the grid's large bodies, so a facet contact goes with its sphere), the cells numbered with the axis of the most cells slowest (in a long drum, slices along its length), stably (the order it had within a cell kept). An interaction loop then visits neighbouring bodies together, so the bodies it reads in a stretch of the container are those of a few cells, not of the whole bed (in a large bed, a cache miss a body otherwise). Between sorts new interactions come last and an erased one's place takes the last. The same container for any number of threads; the loop, InteractionLoop or VerletInteractionLoop, visits it in that order (so the two stay bit-identical), and forces are summed in another order than without sorting (trajectories then agree to rounding). 0: never. Not saved (older saves stay readable): a loaded scene sorts every 8 runs [runs], >= 0."))
		((long, nSorts, 0, (Attr::readonly | Attr::noSave), "Times the container was put in the grid's order (see :yref:`sortInterval<GridCollider.sortInterval>`) [count]."))
		((long, nLarge, 0, (Attr::readonly | Attr::noSave), "Bodies at the last run with bounds larger than a grid cell, tested against the cells they cover [count]."))
		((long, nNew, 0, (Attr::readonly | Attr::noSave), "Interactions created at the last run [count]."))
		((long, nErased, 0, (Attr::readonly | Attr::noSave), "Potential interactions erased at the last run, as their bounds no longer overlap [count]."))
		((Vector3i, gridSize, Vector3i::Zero(), (Attr::readonly | Attr::noSave), "Cells of the grid along x, y, z at the last run [count]."))
		((Vector3r, cellSize, Vector3r::Zero(), (Attr::readonly | Attr::noSave), "Width of a grid cell along x, y, z at the last run (at least the largest extent of the bodies binned in it) [m]."))
		,
		/* ctor */,
		/* py */
		.def_readonly("strideActive", &GridCollider::strideActive_, "Whether strides are active (verletDist > 0 at the last run) [bool].")
	);
	// clang-format on
	DECLARE_LOGGER;
};
REGISTER_SERIALIZABLE(GridCollider);

} // namespace yade
