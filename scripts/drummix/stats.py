"""Statistics over packings (seeds) for the study: means with 95 % t-intervals, runs censored by
the time cap, and verdicts on claims from comparisons of intervals.

A mixing time t_R is *censored* when the run hit the cap before mixing: all we know is t_R > cap.
It is never averaged as the cap. An estimate keeps the interval's bounds:

- all seeds mixed: mean +- t(0.975, n-1) s / sqrt(n) (n >= 2; with n = 1 the interval is unbounded),
  where a time read off records (the first record at or past a threshold: the crossing lies within
  the record interval before it) adds the variance of a uniform offset over one interval, res^2 / 12,
  to the sample variance: seeds that cross within the same interval would otherwise give s = 0 and
  an interval of zero width (conservative where the values differ: their spread already holds some
  of it);
- some or all censored: the lower bound is the t-interval's with the censored values set to their
  cap, at least 0; the upper bound is infinite. Each true value is larger, which raises the mean,
  but its spread is unknown and a wider one would lower the bound: it is the bound of the data
  as far as they go, not a guaranteed one. With one run (censored or not) there is no interval,
  as for any n = 1 (a single unmixed run is no stronger evidence than a single mixed one). The
  mean with the censored values at their caps is a hard lower bound of the seeds' mean, and is
  what the text shows first (with two seeds the interval's bound is often 0).

A comparison "A is faster than B" is *supported* when A's upper bound is below B's lower bound,
*contradicted* when B's upper bound is below A's lower bound, *inconclusive* otherwise.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

from scipy.stats import t as student_t

CONFIDENCE = 0.95


@dataclass(frozen=True)
class Estimate:
    """A quantity over seeds: mean (None if censored values make it unknown) and 95 % bounds."""

    mean: float | None
    low: float
    high: float
    n: int
    censored: int = 0
    at_least: float | None = None  # censored runs: the mean with each at its cap (the seeds' mean is larger)

    @property
    def least(self) -> float:
        """What the mean is known to reach at least: with censored runs the mean with each at its
        cap, else the interval's lower bound."""
        return self.at_least if self.at_least is not None else self.low

    def text(self, unit: str = "s", digits: int = 1) -> str:
        f = f"{{:.{digits}f}}"
        u = f" {unit}" if unit else ""
        if self.n == 0:
            return "no runs"
        if self.mean is None:
            bound = f"; 95 % lower bound {f.format(self.low)}" if self.n > 1 else ""
            return f"mean > {f.format(self.least)}{u} ({self.censored} of {self.n} not mixed by the cap{bound})"
        if math.isinf(self.high):
            return f"{f.format(self.mean)}{u} (n = {self.n}; no interval from one run)"
        return f"{f.format(self.mean)}{u} [{f.format(self.low)}, {f.format(self.high)}] (95 %, n = {self.n})"


def mean_variance(values: Sequence[float], resolution: float = 0.0) -> tuple[float, float]:
    """Mean and sample variance of two or more values read to ``resolution``: the variance of a
    uniform spread over one record, res^2 / 12, added (see above)."""
    m = sum(values) / len(values)
    return m, sum((v - m) ** 2 for v in values) / (len(values) - 1) + resolution ** 2 / 12


def t_interval(values: Sequence[float], confidence: float = CONFIDENCE, resolution: float = 0.0) -> Estimate:
    """Mean and t-interval of uncensored values, read to ``resolution`` (0: exact; see above)."""
    n = len(values)
    if n == 0:
        return Estimate(None, -math.inf, math.inf, 0)
    if n == 1:
        return Estimate(float(values[0]), -math.inf, math.inf, 1)
    m, var = mean_variance(values, resolution)
    h = student_t.ppf(0.5 + confidence / 2, n - 1) * math.sqrt(var) / math.sqrt(n)
    return Estimate(m, m - h, m + h, n)


def censored_interval(values: Sequence[float | None], cap: float | Sequence[float], confidence: float = CONFIDENCE,
                      resolution: float = 0.0) -> Estimate:
    """Times (>= 0) over seeds, None for a run that ended before reaching it (> its cap; one cap
    for all runs or one per run), read to ``resolution`` (the record interval). The lower bound is
    never below 0 (see the module's text for censored runs)."""
    n = len(values)
    caps = [float(cap)] * n if isinstance(cap, (int, float)) else [float(c) for c in cap]
    k = sum(v is None for v in values)
    if k == 0:
        e = t_interval([float(v) for v in values], confidence, resolution)
        return Estimate(e.mean, max(e.low, 0.0), e.high, e.n)
    filled = [c if v is None else float(v) for v, c in zip(values, caps)]
    return Estimate(None, max(t_interval(filled, confidence, resolution).low, 0.0), math.inf, n, k, sum(filled) / n)


SUPPORTED, CONTRADICTED, INCONCLUSIVE = "supported", "contradicted", "inconclusive"


def faster(a: Estimate, b: Estimate) -> str:
    """Is the quantity of A smaller than B's (A mixes faster)?"""
    if a.n == 0 or b.n == 0:
        return INCONCLUSIVE
    if a.high < b.low:
        return SUPPORTED
    if b.high < a.low:
        return CONTRADICTED
    return INCONCLUSIVE


def larger(a: Estimate, b: Estimate) -> str:
    """Is A's quantity larger than B's (e.g. Lacey index at a fixed time)?"""
    return faster(b, a)


def combine(verdicts: Iterable[str]) -> str:
    """All of several comparisons at once: contradicted if any is, supported if all are."""
    v = list(verdicts)
    if not v:
        return INCONCLUSIVE
    if CONTRADICTED in v:
        return CONTRADICTED
    return SUPPORTED if all(x == SUPPORTED for x in v) else INCONCLUSIVE
