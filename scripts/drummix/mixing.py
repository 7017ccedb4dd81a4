"""Mixing indices and flow diagnostics of a drum bed (numpy only; see
docs/reference/mixing-metrics.md for the definitions).

Coordinates: the drum axis is y; the transverse plane is (x, z) with z up. Every function takes
plain arrays of particle centres, colours (integer labels 0..C-1) and, where needed, velocities,
so it works on saved states as well as inside a running YADE session.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np

from .presets import check_range


# --- sampling grid -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Grid:
    """Square cells of ``cell_size`` [m] covering [x0, x0 + nx*cell) x [z0, z0 + nz*cell);
    each cell spans the whole axial length."""

    cell_size: float
    x0: float
    z0: float
    nx: int
    nz: int

    @staticmethod
    def covering(center_x: float, center_z: float, radius: float, cell_size: float) -> "Grid":
        check_range("cell_size", cell_size, 0 < cell_size < 2 * radius, "0 < cell_size < drum diameter m")
        n = int(math.ceil(2 * radius / cell_size))
        half = 0.5 * n * cell_size
        return Grid(cell_size, center_x - half, center_z - half, n, n)

    def cell_index(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Flat cell index of each point, -1 outside the grid."""
        i = np.floor((np.asarray(x) - self.x0) / self.cell_size).astype(int)
        k = np.floor((np.asarray(z) - self.z0) / self.cell_size).astype(int)
        inside = (i >= 0) & (i < self.nx) & (k >= 0) & (k < self.nz)
        return np.where(inside, k * self.nx + i, -1)


def cell_counts(grid: Grid, x: np.ndarray, z: np.ndarray, colors: np.ndarray, n_colors: int | None = None,
                weights: np.ndarray | None = None) -> np.ndarray:
    """(cells, colours) table of particle counts, or of ``weights`` (e.g. volumes) if given."""
    colors = np.asarray(colors, dtype=int)
    n_colors = int(colors.max()) + 1 if n_colors is None else n_colors
    idx = grid.cell_index(x, z)
    ok = idx >= 0
    w = np.ones(len(colors)) if weights is None else np.asarray(weights, dtype=float)
    table = np.zeros((grid.nx * grid.nz, n_colors))
    np.add.at(table, (idx[ok], colors[ok]), w[ok])
    return table


@dataclass(frozen=True)
class IndexSettings:
    """Settings written into every output next to the index values."""

    cell_size: float  # [m]
    n_min: int = 10  # cells with fewer particles are ignored
    weighting: str = "count"  # Lacey variance weights: 'count' (n_j / N) or 'equal'
    volume_weighted: bool = False  # count particle volumes instead of particles

    def validate(self) -> None:
        check_range("n_min", self.n_min, self.n_min >= 1, ">= 1")
        check_range("weighting", self.weighting, self.weighting in ("count", "equal"), "'count' or 'equal'")

    def as_dict(self) -> dict:
        return asdict(self)


def _kept(counts: np.ndarray, n_min: int, particle_counts: np.ndarray | None) -> np.ndarray:
    n = counts.sum(axis=1) if particle_counts is None else particle_counts
    return n >= n_min


def lacey(counts: np.ndarray, n_min: int = 10, weighting: str = "count",
          particle_counts: np.ndarray | None = None) -> float:
    """Lacey index M = (s0^2 - s^2) / (s0^2 - sr^2), averaged over colours (colour i against the
    rest; for two colours both give the same value). 0 segregated, ~1 random.
    ``particle_counts`` (per cell) decides n_min and n-bar when ``counts`` hold volumes."""
    check_range("weighting", weighting, weighting in ("count", "equal"), "'count' or 'equal'")
    counts = np.asarray(counts, dtype=float)
    keep = _kept(counts, n_min, particle_counts)
    c = counts[keep]
    if len(c) == 0:
        return float("nan")
    n = c.sum(axis=1)
    n_bar = (n if particle_counts is None else particle_counts[keep]).mean()
    w = n / n.sum() if weighting == "count" else np.full(len(n), 1.0 / len(n))
    values = []
    for i in range(c.shape[1]):
        p = c[:, i].sum() / n.sum()
        if p <= 0 or p >= 1:
            continue
        s0, sr = p * (1 - p), p * (1 - p) / n_bar
        s2 = float(np.sum(w * (c[:, i] / n - p) ** 2))
        values.append((s0 - s2) / (s0 - sr))
    if c.shape[1] == 2:
        values = values[:1]
    return float(np.mean(values)) if values else float("nan")


def _xlogx(x: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(x > 0, x * np.log(np.where(x > 0, x, 1)), 0.0)


def entropy_index(counts: np.ndarray, n_min: int = 10, particle_counts: np.ndarray | None = None) -> float:
    """Entropy index M_S = S / S_mix with S = sum_j (n_j/N) S_j, S_j = -sum_i x_ij ln x_ij and
    S_mix = -sum_i X_i ln X_i. 0 segregated, 1 perfectly mixed (a random mixture scores below 1)."""
    counts = np.asarray(counts, dtype=float)
    c = counts[_kept(counts, n_min, particle_counts)]
    if len(c) == 0:
        return float("nan")
    n = c.sum(axis=1)
    x = c / n[:, None]
    s = float(np.sum(n / n.sum() * -_xlogx(x).sum(axis=1)))
    big_x = c.sum(axis=0) / c.sum()
    s_mix = float(-_xlogx(big_x).sum())
    return s / s_mix if s_mix > 0 else float("nan")


def indices(grid: Grid, settings: IndexSettings, x, z, colors, volumes=None, n_colors: int | None = None) -> dict:
    """Both indices of one bed state with the settings that produced them."""
    settings.validate()
    pc = cell_counts(grid, x, z, colors, n_colors)
    counts = cell_counts(grid, x, z, colors, n_colors, volumes) if settings.volume_weighted else pc
    per_cell = pc.sum(axis=1)
    return dict(lacey=lacey(counts, settings.n_min, settings.weighting, per_cell),
                entropy=entropy_index(counts, settings.n_min, per_cell),
                cells_used=int((per_cell >= settings.n_min).sum()),
                mean_per_cell=float(per_cell[per_cell >= settings.n_min].mean()) if (per_cell >= settings.n_min).any() else 0.0)


# --- mixing time -------------------------------------------------------------------------------
def mixing_time(t: Sequence[float], m: Sequence[float], threshold: float = 0.9) -> float | None:
    """First time the index reaches ``threshold`` and stays at or above it to the end of the
    series; None when it is not reached (the run ended too early)."""
    t, m = np.asarray(t, dtype=float), np.asarray(m, dtype=float)
    below = np.nonzero(~(m >= threshold))[0]
    if len(below) == 0:
        return float(t[0]) if len(t) else None
    last = below[-1]
    return None if last == len(t) - 1 else float(t[last + 1])


@dataclass(frozen=True)
class ExponentialFit:
    m_inf: float
    m0: float
    tau: float  # [s]
    r2: float  # coefficient of determination [-]

    def __call__(self, t):
        return self.m_inf - (self.m_inf - self.m0) * np.exp(-np.asarray(t) / self.tau)


def fit_exponential(t: Sequence[float], m: Sequence[float]) -> ExponentialFit | None:
    """Least-squares fit of M(t) = M_inf - (M_inf - M0) exp(-t/tau); None if it cannot converge."""
    from scipy.optimize import curve_fit

    t, m = np.asarray(t, dtype=float), np.asarray(m, dtype=float)
    ok = np.isfinite(m)
    t, m = t[ok], m[ok]
    if len(t) < 4 or np.ptp(t) <= 0:
        return None
    f = lambda tt, a, b, tau: a - (a - b) * np.exp(-tt / tau)  # noqa: E731
    # Initial tau: the time to cover 63 % of the observed change.
    target = m[0] + 0.632 * (m[-1] - m[0])
    cross = np.nonzero((m - target) * np.sign(m[-1] - m[0]) >= 0)[0]
    tau0 = max(t[cross[0]] - t[0], np.ptp(t) / 20) if len(cross) else np.ptp(t)
    try:
        (a, b, tau), _ = curve_fit(f, t, m, p0=(m[-1], m[0], tau0), bounds=([-1, -1, 1e-9], [2, 2, 1e6]), maxfev=20000)
    except (RuntimeError, ValueError):
        return None
    resid = m - f(t, a, b, tau)
    ss = np.sum((m - m.mean()) ** 2)
    return ExponentialFit(float(a), float(b), float(tau), float(1 - np.sum(resid**2) / ss) if ss > 0 else float("nan"))


# --- flow diagnostics --------------------------------------------------------------------------
def free_surface(x: np.ndarray, z: np.ndarray, center_x: float, radius: float, bin_width: float,
                 span: float = 0.6) -> tuple[np.ndarray, np.ndarray]:
    """Surface points: the highest particle centre in each vertical bin over the central
    ``span`` of the drum diameter (the ends touch the wall and are not free surface)."""
    x, z = np.asarray(x), np.asarray(z)
    edges = np.arange(center_x - span * radius, center_x + span * radius + 1e-12, bin_width)
    xs, zs = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (x >= lo) & (x < hi)
        if m.sum() >= 2:
            j = np.argmax(np.where(m, z, -np.inf))
            xs.append(x[j])
            zs.append(z[j])
    return np.array(xs), np.array(zs)


def angle_of_repose(x: np.ndarray, z: np.ndarray, center_x: float, radius: float, bin_width: float,
                    span: float = 0.6) -> float:
    """Dynamic angle of repose [deg]: the slope of a straight line through the free surface,
    as a positive angle from the horizontal."""
    xs, zs = free_surface(x, z, center_x, radius, bin_width, span)
    if len(xs) < 3:
        return float("nan")
    slope = np.polyfit(xs, zs, 1)[0]
    return float(math.degrees(math.atan(abs(slope))))


@dataclass(frozen=True)
class ActiveLayer:
    max_thickness: float  # [m], along the surface normal, at mid-chord
    mean_speed: float  # [m/s], mean speed of the active particles
    n_active: int
    angle: float  # [deg], the surface the layer is measured from

    def as_dict(self) -> dict:
        return asdict(self)


def _surface_frame(x, z, center_x: float, radius: float, bin_width: float):
    """Fitted free surface z = slope x + icpt, its unit down-slope direction and up normal."""
    xs, zs = free_surface(x, z, center_x, radius, bin_width)
    if len(xs) < 3:
        return None
    slope, icpt = np.polyfit(xs, zs, 1)
    s = np.array([1.0, slope]) / math.hypot(1.0, slope)
    if s[1] > 0:
        s = -s
    nrm = np.array([-s[1], s[0]])
    if nrm[1] < 0:
        nrm = -nrm
    return slope, icpt, s, nrm


def active_mask(x, z, vx, vz, center_x: float, radius: float, bin_width: float) -> np.ndarray | None:
    """True for particles moving down-slope along the free surface: the active layer, whereas
    the passive bed, turning with the drum, moves up-slope. None without a surface."""
    f = _surface_frame(np.asarray(x), np.asarray(z), center_x, radius, bin_width)
    if f is None:
        return None
    return np.stack([np.asarray(vx), np.asarray(vz)], axis=1) @ f[2] > 0


def active_layer(x, z, vx, vz, center_x: float, center_z: float, radius: float, bin_width: float,
                 strip: float | None = None) -> ActiveLayer:
    """The active (surface flowing) layer of :func:`active_mask`. Its thickness is the depth
    below the fitted surface of the deepest down-slope particle in a strip of width ``strip``
    (default 4 bins) at mid-chord; its speed the mean speed of all active particles."""
    x, z, vx, vz = map(np.asarray, (x, z, vx, vz))
    f = _surface_frame(x, z, center_x, radius, bin_width)
    if f is None:
        return ActiveLayer(float("nan"), float("nan"), 0, float("nan"))
    slope, icpt, s, nrm = f
    active = np.stack([vx, vz], axis=1) @ s > 0
    rel = np.stack([x - center_x, z - (slope * center_x + icpt)], axis=1)
    along, depth = rel @ s, -(rel @ nrm)
    w = 4 * bin_width if strip is None else strip
    sel = (np.abs(along) < w / 2) & active & (depth > -bin_width)
    thick = float(depth[sel].max()) if sel.any() else 0.0
    speed = float(np.hypot(vx[active], vz[active]).mean()) if active.any() else 0.0
    return ActiveLayer(thick, speed, int(active.sum()), float(math.degrees(math.atan(abs(slope)))))


def bed_metrics(x, z, vx, vz, colors, grid: Grid, settings: IndexSettings, radius: float, bin_width: float) -> dict:
    """Every per-state quantity of the time series, from one bed state (drum frame, axis at
    the origin): both indices, cells used, angle of repose, active-layer thickness and speed."""
    idx = indices(grid, settings, x, z, colors)
    al = active_layer(x, z, vx, vz, 0.0, 0.0, radius, bin_width)
    return dict(lacey=idx["lacey"], entropy=idx["entropy"], cells_used=idx["cells_used"],
                mean_per_cell=idx["mean_per_cell"], angle_of_repose=angle_of_repose(x, z, 0.0, radius, bin_width),
                active_thickness=al.max_thickness, active_speed=al.mean_speed)
