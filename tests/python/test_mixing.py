"""Mixing indices and flow diagnostics on synthetic beds with known answers."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binom

from drummix.mixing import (Grid, IndexSettings, active_layer, angle_of_repose, cell_counts, entropy_index,
                            fit_exponential, indices, lacey, mixing_time)

CELL = 0.021  # 3 particle diameters [m]


def bed(n_side=60, spacing=0.0035):
    """A square lattice of particle centres (no drum: the indices only see cells)."""
    i, k = np.meshgrid(np.arange(n_side), np.arange(n_side))
    return (i.ravel() + 0.5) * spacing, (k.ravel() + 0.5) * spacing


def grid_for(x, z):
    return Grid(CELL, 0.0, 0.0, int(math.ceil(x.max() / CELL)), int(math.ceil(z.max() / CELL)))


def test_segregated_layers_score_zero():
    x, z = bed()
    g = grid_for(x, z)
    colors = (z >= 0.105).astype(int)  # the interface lies on a cell boundary (5 cells)
    counts = cell_counts(g, x, z, colors)
    assert lacey(counts) == pytest.approx(0.0, abs=1e-12)
    assert entropy_index(counts) == pytest.approx(0.0, abs=1e-12)


def test_checkerboard_below_cell_scale_is_perfectly_mixed():
    """Alternating colours: every cell holds exactly half of each, so sigma^2 = 0. The entropy
    index is then exactly 1, and Lacey 1/(1 - 1/n_bar), the usual ~1/n_bar excess of Lacey's
    random-mixture normalisation."""
    x, z = bed()
    i, k = np.round(x / 0.0035 - 0.5).astype(int), np.round(z / 0.0035 - 0.5).astype(int)
    colors = (i + k) % 2
    counts = cell_counts(grid_for(x, z), x, z, colors)
    n_bar = counts.sum(axis=1)[counts.sum(axis=1) >= 10].mean()
    assert entropy_index(counts) == pytest.approx(1.0, abs=1e-12)
    assert lacey(counts) == pytest.approx(1 / (1 - 1 / n_bar), rel=1e-12)
    assert abs(lacey(counts) - 1) < 1.5 / n_bar


def test_random_assignment_matches_binomial_expectation():
    """Random colours, p = 1/2, n = 36 per cell, 100 cells. Lacey: E[M] = 1 with standard error
    sqrt(2/cells)/n_bar = 0.0039 (variance of a chi-square mean); tolerance 4 standard errors.
    Entropy: E[S_j] is the binomial average of the cell entropy; its standard error over 100
    cells is below 0.004; tolerance 0.016."""
    rng = np.random.default_rng(7)
    x, z = bed()
    colors = rng.integers(0, 2, len(x))
    counts = cell_counts(grid_for(x, z), x, z, colors)
    n = counts.sum(axis=1)
    assert (n == 36).all()
    assert lacey(counts) == pytest.approx(1.0, abs=4 * math.sqrt(2 / 100) / 36)
    k = np.arange(37)
    xk = k / 36
    h = -(np.where(xk > 0, xk * np.log(np.where(xk > 0, xk, 1)), 0) + np.where(xk < 1, (1 - xk) * np.log(np.where(xk < 1, 1 - xk, 1)), 0))
    expected = float(np.sum(binom.pmf(k, 36, 0.5) * h) / math.log(2))
    assert entropy_index(counts) == pytest.approx(expected, abs=0.016)
    assert expected == pytest.approx(1 - 1 / (2 * 36 * math.log(2)), abs=0.005)  # the reference's rule of thumb


def test_result_does_not_depend_on_particle_order():
    rng = np.random.default_rng(3)
    x, z = bed()
    colors = (rng.random(len(x)) < 0.3 + 0.4 * (x / x.max())).astype(int)
    g = grid_for(x, z)
    s = IndexSettings(cell_size=CELL)
    a = indices(g, s, x, z, colors)
    perm = rng.permutation(len(x))
    b = indices(g, s, x[perm], z[perm], colors[perm])
    assert a == b


def test_cells_below_minimum_are_excluded():
    x, z = bed(30)
    colors = (x > x.mean()).astype(int)
    g = grid_for(x, z)
    base = cell_counts(g, x, z, colors)
    # one extra, very unmixed, sparse cell far away must change nothing at n_min = 10
    extra = np.zeros((1, 2))
    extra[0, 0] = 5
    with_extra = np.vstack([base, extra])
    assert lacey(with_extra, n_min=10) == lacey(base, n_min=10)
    assert entropy_index(with_extra, n_min=10) == entropy_index(base, n_min=10)
    assert lacey(with_extra, n_min=5) != lacey(base, n_min=5)


def test_three_colours_and_equal_weighting():
    x, z = bed()
    g = grid_for(x, z)
    colors = np.minimum((z / (z.max() + 1e-9) * 3).astype(int), 2)
    counts = cell_counts(g, x, z, colors)
    assert 0 <= lacey(counts, weighting="equal") < 0.2
    rng = np.random.default_rng(1)
    mixed = cell_counts(g, x, z, rng.integers(0, 3, len(x)))
    assert lacey(mixed) == pytest.approx(1.0, abs=0.05)
    with pytest.raises(ValueError, match="weighting"):
        lacey(counts, weighting="volume")


def test_mixing_time_and_exponential_fit_recover_tau():
    tau = 4.0
    t = np.linspace(0, 30, 301)
    m = 0.95 - (0.95 - 0.02) * np.exp(-t / tau)
    fit = fit_exponential(t, m)
    assert fit.tau == pytest.approx(tau, rel=1e-6)
    assert fit.m_inf == pytest.approx(0.95, rel=1e-6) and fit.r2 > 0.999999
    # threshold 0.9 first crossed at tau ln((0.95-0.02)/(0.95-0.9)); resolution one 0.1 s sample
    expected = tau * math.log(0.93 / 0.05)
    assert mixing_time(t, m, 0.9) == pytest.approx(expected, abs=0.1)
    assert mixing_time(t[:50], m[:50], 0.9) is None  # honest "not reached"
    dip = m.copy()
    dip[250] = 0.5  # a late dip below the threshold moves t_R after it
    assert mixing_time(t, dip, 0.9) == pytest.approx(t[251])


def test_angle_of_repose_of_a_tilted_bed():
    """Particles filling a disc of R = 0.2 m below a line tilted by 30 deg through the centre."""
    rng = np.random.default_rng(5)
    pts = rng.uniform(-0.2, 0.2, (60000, 2))
    alpha = math.radians(30)
    inside = (np.hypot(pts[:, 0], pts[:, 1]) < 0.2) & (pts[:, 1] < math.tan(alpha) * pts[:, 0])
    x, z = pts[inside, 0], pts[inside, 1]
    # surface points sit at most a particle below the line: 1 deg is the expected accuracy
    assert angle_of_repose(x, z, 0.0, 0.2, bin_width=0.007) == pytest.approx(30.0, abs=1.0)


def test_active_layer_of_a_synthetic_flow():
    """A bed under a 30 deg surface flowing down-slope in its top h = 20 mm and moving up-slope
    (with the drum) below; the measured thickness is h within one particle spacing."""
    rng = np.random.default_rng(9)
    pts = rng.uniform(-0.2, 0.2, (80000, 2))
    alpha = math.radians(30)
    s = np.array([-math.cos(alpha), -math.sin(alpha)])  # down-slope
    nrm = np.array([-math.sin(alpha), math.cos(alpha)])
    inside = (np.hypot(pts[:, 0], pts[:, 1]) < 0.2) & (pts @ nrm < 0)
    p = pts[inside]
    depth = -(p @ nrm)
    h = 0.02
    speed = np.where(depth < h, 0.3 * (1 - depth / h), -0.05)
    v = speed[:, None] * s[None, :]
    al = active_layer(p[:, 0], p[:, 1], v[:, 0], v[:, 1], 0.0, 0.0, 0.2, bin_width=0.0035)
    assert al.max_thickness == pytest.approx(h, abs=0.0035)
    assert al.angle == pytest.approx(30.0, abs=1.0)
    assert al.mean_speed == pytest.approx(np.abs(speed[speed > 0]).mean(), rel=0.05)


def test_snapshot_has_no_draw_order_bias(tmp_path):
    """Two layers seen through the depth: every lower-layer particle has an upper-layer one at
    the same transverse place, listed after it (ids follow the starting height). Drawn in id
    order, the upper colour would cover the lower almost everywhere; in the snapshot's random
    order each colour covers about half of the overlapped discs (between 35 % and 65 %)."""
    from PIL import Image
    from drummix import plots
    rng = np.random.default_rng(3)
    n = 400
    x, z = rng.uniform(-0.1, 0.1, n), rng.uniform(-0.15, 0.0, n)
    xs, zs, colors = np.r_[x, x], np.r_[z, z], np.r_[np.zeros(n, int), np.ones(n, int)]
    plots.snapshot(tmp_path / "s.png", xs, zs, colors, 0.2, 0.007)
    img = np.asarray(Image.open(tmp_path / "s.png").convert("RGB")).astype(int)
    black = np.all(np.abs(img - [26, 26, 26]) < 30, axis=2).sum()
    gold = np.all(np.abs(img - [255, 217, 0]) < 30, axis=2).sum()
    assert black + gold > 1000
    assert 0.35 < gold / (black + gold) < 0.65, (black, gold)


def test_an_empty_panel_says_it_has_no_runs():
    """A partial campaign's panel without data gets a note; one with a curve does not."""
    from drummix import plots
    plt = plots.pyplot()
    fig, (empty, full) = plt.subplots(1, 2)
    full.plot([0, 1], [0, 1])
    assert plots.mark_if_empty(empty) and [t.get_text() for t in empty.texts] == ["no finished runs yet"]
    assert not plots.mark_if_empty(full) and not full.texts
    plt.close(fig)
