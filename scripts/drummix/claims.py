"""The paper's claims C1-C4 decided from a campaign's cases, with intervals over seeds.

Per case (cohesion k, baffle length L_b/R; decided only for sweeps with one baffle count and one
speed, see campaign.aggregate) and quantity:
t_R (Lacey above the threshold, censored by the cap), t_half (time to M = 0.5, a fit-free rate,
censored likewise) and the Lacey index at fixed times. The claims, as tested (A < B: A mixes
faster with 95 % intervals apart; see drummix.stats):

- C1 more cohesion, longer mixing: for each pair of swept cohesions above 0 in increasing order
  (the paper's beds are all cohesive: 1500 and 4500 J/m^3), one test over all swept L_b/R: at
  each length a one-sided Welch t-test of t(k_high) > t(k_low) over the seeds (variances with
  the records' resolution, as the intervals), its p-value turned into a normal score, the
  scores combined (Stouffer: Z = sum z / sqrt(lengths)). Supported if Z > 1.96, contradicted if
  Z < -1.96 (2.5 % each way under "no effect at any length"). One test per claim, not one per
  length: "supported only if every length is" made support all but impossible (review, session
  19: at n = 3 and a true effect of 3 standard deviations, P(all 7 apart) ~ 0.23^7), while one
  reversed length decided "contradicted"; and a t-test of the mean difference over the lengths
  would count the effect's real variation with L_b/R as noise. Lengths where a case has fewer
  than two runs are left out; unmixed runs count at the cap (named: an unmixed low cohesion leans
  the test towards "rises", an unmixed high cohesion towards "falls"). The per-length interval
  comparisons are listed, for reading. The cohesionless bed, where swept, is tested alike
  against the lowest cohesion above 0 ("C1, k = 0", not a claim of the paper: does t_R rise
  from k = 0?), apart from C1. What the test rejects is "no effect at any length": one length with
  a clear rise and six with none can decide it (a score is clipped at 7.03, so one length alone
  gives Z <= 2.66). Stouffer's sum assumes the lengths' tests independent; the runs of one seed
  start from the same random cloud at every length, whose trajectories part within the first
  revolution (an assumption, not checked).
- C2 baffles enhance mixing, especially at high cohesion: at the highest cohesion, the fastest
  baffled drum (lowest mean) < no baffles; "especially": the baffles' relative gain, the ratio
  t(best) / t(0), is smaller at the highest cohesion than at the lowest above 0 (the ratios'
  bounds from the intervals' ends; relative, since high cohesion's times are longer: the same
  20 % gain is more seconds there).
- C3 at high cohesion the optimum is L_b/R = 0.5: t(0.5) < t(r) for every other swept r at the
  highest cohesion; contradicted if some r is faster than 0.5. Near a flat optimum this stays
  inconclusive, which is what the data then say of "0.5 is the optimum".
- C4 low-cohesion beds need much shorter baffles: at the lowest cohesion > 0, the fastest baffled
  drum (L_b/R > 0; no baffles is not a short baffle) is shorter than 0.5, the high-cohesion
  optimum of the paper, and t(best) < t(0.5); contradicted if 0.5 is faster than every shorter
  baffle.
"""
from __future__ import annotations

import math
import statistics
from typing import Any

from scipy.stats import f as f_dist
from scipy.stats import norm
from scipy.stats import t as student_t

from .stats import (CONTRADICTED, INCONCLUSIVE, SUPPORTED, Estimate, censored_interval, combine, faster, mean_variance,
                    t_interval)

QUANTITIES = {"t_mix": "t_R", "t_half": "t(M = 0.5)"}


def case_estimates(rows: list[dict], cap: float, fixed_times: tuple[float, ...] = (5.0, 10.0),
                   resolution: float = 0.0) -> dict[tuple[float, float], dict]:
    """rows: one per finished run (cohesion, baffle_ratio, t_mix_lacey, t_half_lacey, and
    lacey_at_<t>s for the fixed times; optionally its own "cap", the time a run that did not get
    there is censored at, else ``cap``); resolution: the record interval the times are read to [s].
    Returns per (cohesion, ratio) the estimates."""
    groups: dict[tuple[float, float], list[dict]] = {}
    for r in rows:
        groups.setdefault((float(r["cohesion"]), float(r["baffle_ratio"])), []).append(r)
    out = {}
    for key, rs in sorted(groups.items()):
        e: dict[str, Any] = dict(n=len(rs), seeds=sorted(int(r["seed"]) for r in rs), resolution=resolution,
                                 caps=[float(r["cap"]) if _num(r.get("cap")) is not None else float(cap) for r in rs])
        for q, column in (("t_mix", "t_mix_lacey"), ("t_half", "t_half_lacey")):
            e[f"{q}_values"] = [_num(r[column]) for r in rs]  # per seed, None: not mixed by the cap (C1's test)
            e[q] = censored_interval(e[f"{q}_values"], e["caps"], resolution=resolution)
        for t in fixed_times:
            vals = [_num(r.get(f"lacey_at_{t:g}s")) for r in rs]
            e[f"M_{t:g}s"] = t_interval([v for v in vals if v is not None])
        out[key] = e
    return out


def _num(v) -> float | None:
    if v is None or v == "":
        return None
    x = float(v)
    return None if math.isnan(x) else x


def difference(a: Estimate, b: Estimate) -> Estimate:
    """a - b with the bounds combined conservatively (each interval's ends)."""
    mean = None if a.mean is None or b.mean is None else a.mean - b.mean
    return Estimate(mean, a.low - b.high, a.high - b.low, min(a.n, b.n), a.censored + b.censored)


def ratio(a: Estimate, b: Estimate) -> Estimate:
    """a / b (times > 0) with the bounds from the intervals' ends (conservative, as difference)."""
    mean = None if a.mean is None or b.mean is None or b.mean <= 0 else a.mean / b.mean
    low = a.low / b.high if b.high > 0 and math.isfinite(b.high) else 0.0
    high = a.high / b.low if b.low > 0 else math.inf
    return Estimate(mean, max(low, 0.0), high, min(a.n, b.n), a.censored + b.censored)


def welch_z(a: list[float], b: list[float], resolution: float = 0.0) -> float | None:
    """Normal score of the one-sided Welch t-test "mean(b) > mean(a)" (positive: b larger), the
    variances with a uniform spread over one record added (as stats.t_interval); None with fewer
    than two values on a side."""
    if len(a) < 2 or len(b) < 2:
        return None
    (ma, va), (mb, vb) = mean_variance(a, resolution), mean_variance(b, resolution)
    se2 = va / len(a) + vb / len(b)
    if se2 <= 0:  # no spread and no resolution (exact values): the sign alone, at the clip
        return 0.0 if mb == ma else math.copysign(Z_CLIP, mb - ma)
    df = se2 ** 2 / ((va / len(a)) ** 2 / (len(a) - 1) + (vb / len(b)) ** 2 / (len(b) - 1))
    # norm.ppf of the t distribution's cdf, clipped so that a huge t stays finite
    return float(norm.ppf(min(max(student_t.cdf((mb - ma) / math.sqrt(se2), df), 1e-12), 1 - 1e-12)))


Z_CLIP = float(norm.ppf(1 - 1e-12))  # 7.03: the largest score one length gives


def _ratio_text(r: Estimate) -> str:
    """A ratio's estimate: mean and bounds, or only the bounds when a case is censored."""
    hi = "inf" if math.isinf(r.high) else f"{r.high:.2f}"
    return (f"{r.mean:.2f} " if r.mean is not None else "") + f"[{r.low:.2f}, {hi}]" + (" (a case not all mixed)" if r.censored else "")


def rises_test(est: dict, pairs: list[tuple[tuple[float, float], tuple[float, float]]], q: str,
               cap: float | None = None) -> tuple[float | None, int, list[str]]:
    """Stouffer's Z over the pairs of cases (one per baffle length) of "t(b) > t(a)", the number
    of lengths in it, and notes: lengths left out (fewer than two runs a side) and lengths with
    unmixed runs, counted at their cap (each run's, from case_estimates; else ``cap``, else the
    largest time seen; an unmixed a leans the test towards "rises", an unmixed b towards "falls":
    a verdict against that lean is conservative)."""
    scores, left_out = [], []
    for a_key, b_key in pairs:
        if a_key not in est or b_key not in est:
            continue
        a, b = est[a_key], est[b_key]
        va, vb = a[f"{q}_values"], b[f"{q}_values"]
        where = f"L_b/R={a_key[1]:g}"
        top = cap if cap is not None else max([v for v in va + vb if v is not None], default=0.0)

        def filled(e: dict, vs: list) -> list[float]:  # an unmixed run at its own cap where known
            caps = e.get("caps") or [top] * len(vs)
            return [c if v is None else v for v, c in zip(vs, caps)]
        z = welch_z(filled(a, va), filled(b, vb), a.get("resolution", 0.0))
        if z is None:
            left_out.append(f"{where} (n < 2)")
            continue
        censored = [f"k={key[0]:g}" for key, v in ((a_key, va), (b_key, vb)) if any(x is None for x in v)]
        if censored:
            left_out.append(f"{where} counted with {' and '.join(censored)}'s unmixed runs at the cap")
        scores.append(z)
    return (sum(scores) / math.sqrt(len(scores)) if scores else None), len(scores), left_out


def _best(est: dict, k: float, ratios: list[float], q: str) -> float | None:
    """The ratio with the lowest mean (censored cases last, by their mean's lower bound)."""
    cands = [(0, e.mean, r) if e.mean is not None else (1, e.least, r)
             for r in ratios if (k, r) in est for e in [est[(k, r)][q]]]
    return min(cands)[2] if cands else None


Z_CRITICAL = float(norm.ppf(0.975))  # 1.96: one-sided 2.5 % each way


def verdicts(est: dict, cohesions: list[float], ratios: list[float], cap: float | None = None) -> list[dict]:
    """C1-C4 for each quantity, with the comparisons that decided them; cap: the value a censored
    run counts with in C1's test where the estimates hold no caps of their own (case_estimates
    always stores each run's; None: the largest time seen)."""
    out = []
    ks, rs = sorted(cohesions), sorted(ratios)
    k_hi = ks[-1]
    cohesive = [k for k in ks if k > 0]
    k_lo = cohesive[0] if cohesive else None
    for q, label in QUANTITIES.items():
        def cmp(a_key, b_key, why):
            v = faster(est[a_key][q], est[b_key][q]) if a_key in est and b_key in est else INCONCLUSIVE
            return dict(verdict=v, a=_name(a_key), b=_name(b_key), why=why)
        # C1
        def rises(a: float, b: float) -> list[dict]:
            """t rises from cohesion a to b: the combined test first (it decides), then per length."""
            z, used, left_out = rises_test(est, [((a, r), (b, r)) for r in rs], q, cap)
            v = INCONCLUSIVE if z is None else SUPPORTED if z > Z_CRITICAL else CONTRADICTED if z < -Z_CRITICAL else INCONCLUSIVE
            what = (f"{label}(k={b:g}) > {label}(k={a:g}) over L_b/R (Welch per length, Stouffer): "
                    + (f"Z = {z:+.2f} over {used} lengths" if z is not None else "no length with two runs a side")
                    + (f"; {'; '.join(left_out)}" if left_out else ""))
            pooled = dict(verdict=v, a=f"k={a:g}", b=f"k={b:g}", why=what, decides=True, z=z, lengths=used)
            return [pooled] + [cmp((a, r), (b, r), f"{label}(k={a:g}) < {label}(k={b:g}) at L_b/R={r:g}") for r in rs]
        c1 = [c for a, b in zip(cohesive, cohesive[1:]) for c in rises(a, b)]
        out.append(dict(claim="C1", quantity=q, verdict=combine(c["verdict"] for c in c1 if c.get("decides")), comparisons=c1))
        if 0.0 in ks and k_lo is not None:
            c0 = rises(0.0, k_lo)
            out.append(dict(claim="C1, k = 0", quantity=q, verdict=c0[0]["verdict"], comparisons=c0))
        # C2
        baffled = [r for r in rs if r > 0]
        c2 = []
        best = _best(est, k_hi, baffled, q) if 0.0 in rs and baffled else None
        if best is not None:  # (None: no baffled case of that cohesion has finished yet)
            c2.append(cmp((k_hi, best), (k_hi, 0.0), f"best baffles {label}(L_b/R={best:g}) < no baffles at k={k_hi:g}"))
            best_lo = _best(est, k_lo, baffled, q) if k_lo is not None else None
            if best_lo is not None and k_lo != k_hi and all(key in est for key in ((k_lo, 0.0), (k_hi, 0.0))):
                r_hi = ratio(est[(k_hi, best)][q], est[(k_hi, 0.0)][q])
                r_lo = ratio(est[(k_lo, best_lo)][q], est[(k_lo, 0.0)][q])
                v = SUPPORTED if r_hi.high < r_lo.low else CONTRADICTED if r_lo.high < r_hi.low else INCONCLUSIVE
                c2.append(dict(verdict=v, a=f"ratio at k={k_hi:g}", b=f"ratio at k={k_lo:g}",
                               why=(f"relative gain larger at k={k_hi:g}: {label}(best)/{label}(0) = {_ratio_text(r_hi)} "
                                    f"below k={k_lo:g}'s {_ratio_text(r_lo)}")))
        out.append(dict(claim="C2", quantity=q, verdict=combine(c["verdict"] for c in c2), comparisons=c2))
        # C3
        c3 = [cmp((k_hi, 0.5), (k_hi, r), f"{label}(L_b/R=0.5) < {label}(L_b/R={r:g}) at k={k_hi:g}") for r in rs if r != 0.5]
        out.append(dict(claim="C3", quantity=q, verdict=combine(c["verdict"] for c in c3) if 0.5 in rs else INCONCLUSIVE,
                        comparisons=c3))
        # C4
        c4: list[dict] = []
        verdict = INCONCLUSIVE
        if k_lo is not None and 0.5 in rs:
            shorter = [r for r in rs if 0 < r < 0.5]
            best = _best(est, k_lo, [r for r in rs if r > 0], q)
            if best is not None and best < 0.5:
                c = cmp((k_lo, best), (k_lo, 0.5), f"{label}(L_b/R={best:g}) < {label}(L_b/R=0.5) at k={k_lo:g}")
                c4.append(c)
                verdict = SUPPORTED if c["verdict"] == SUPPORTED else INCONCLUSIVE
            against = [dict(cmp((k_lo, 0.5), (k_lo, r), f"{label}(L_b/R=0.5) < {label}(L_b/R={r:g}) at k={k_lo:g}"), against=True)
                       for r in shorter]
            c4 += against
            if against and all(c["verdict"] == SUPPORTED for c in against):
                verdict = CONTRADICTED
        out.append(dict(claim="C4", quantity=q, verdict=verdict, comparisons=c4))
    return out


def seed_effects(rows: list[dict]) -> dict:
    """Is some packing (seed) systematically faster or slower? (A seed may also stand for the code
    it ran at: the study's seed 1 ran at older commits with another collider floor.) Over the
    cases where every seed mixed, ln t_R = case + seed + noise (two-way analysis of variance
    without interaction; logs, since a seed effect would scale the times): one F-test of "no seed
    effect", and each seed's effect as a factor on t_R against the cases' geometric means, with
    95 % t-intervals from the residual variance. Cases with an unmixed run (whose time is
    unknown) or a missing seed are left out and counted."""
    times: dict[tuple[float, float], dict[int, float | None]] = {}
    commits: dict[int, set[str]] = {}
    for r in rows:
        times.setdefault((float(r["cohesion"]), float(r["baffle_ratio"])), {})[int(r["seed"])] = _num(r["t_mix_lacey"])
        if r.get("commit"):
            commits.setdefault(int(r["seed"]), set()).add(str(r["commit"])[:7])
    seeds = sorted({s for by in times.values() for s in by})
    used = [by for by in times.values() if set(by) == set(seeds) and all(t is not None and t > 0 for t in by.values())]
    out: dict[str, Any] = dict(seeds=seeds, cases=len(used), unmixed=sum(any(t is None for t in by.values()) for by in times.values()),
                               incomplete=sum(set(by) != set(seeds) for by in times.values()), F=None, p=None, df=None,
                               effects=[], commits={s: sorted(commits.get(s, ())) for s in seeds})
    c, k = len(used), len(seeds)
    if c < 2 or k < 2:
        return out
    y = [[math.log(by[s]) for s in seeds] for by in used]
    grand = sum(map(sum, y)) / (c * k)
    case_mean = [sum(row) / k for row in y]
    seed_mean = [sum(y[i][j] for i in range(c)) / c for j in range(k)]
    ss_seed = c * sum((m - grand) ** 2 for m in seed_mean)
    ss_res = sum((y[i][j] - case_mean[i] - seed_mean[j] + grand) ** 2 for i in range(c) for j in range(k))
    df_seed, df_res = k - 1, (c - 1) * (k - 1)
    ms_res = ss_res / df_res
    out.update(df=(df_seed, df_res))
    if ms_res > 0:
        out.update(F=(ss_seed / df_seed) / ms_res, p=float(f_dist.sf((ss_seed / df_seed) / ms_res, df_seed, df_res)))
    half = float(student_t.ppf(0.975, df_res)) * math.sqrt(ms_res * (k - 1) / (k * c))
    out["effects"] = [dict(seed=s, factor=math.exp(m - grand), low=math.exp(m - grand - half), high=math.exp(m - grand + half))
                      for s, m in zip(seeds, seed_mean)]
    return out


def seed_effects_text(e: dict) -> list[str]:
    """The seed effects as report lines (one per seed, then the F-test)."""
    if not e["effects"]:
        return [f"- too few cases mixed at every seed ({e['cases']}) to compare the seeds"]
    lines = [f"- seed {x['seed']}" + (f" (runs at {', '.join(e['commits'][x['seed']])})" if e["commits"].get(x["seed"]) else "")
             + f": {100 * (x['factor'] - 1):+.1f} % [{100 * (x['low'] - 1):+.1f}, {100 * (x['high'] - 1):+.1f}]"
             for x in e["effects"]]
    left = (f"; left out: {e['unmixed']} with an unmixed run, {e['incomplete']} not run at every seed"
            if e["unmixed"] or e["incomplete"] else "")
    if e["F"] is None:
        lines.append(f"- over {e['cases']} cases{left}: no residual spread, no test")
    else:
        seen = "**a seed effect**" if e["p"] < 0.05 else "**no seed effect seen**"
        lines.append(f"- over {e['cases']} cases{left}: F = {e['F']:.2f} on ({e['df'][0]}, {e['df'][1]}) df, p = {e['p']:.2g}: {seen}")
    return lines


SEED_EFFECTS_HEAD = ("Packings against each other (t_R of each seed as a factor on the cases' geometric mean, 95 % interval; "
                     "one F-test of any seed effect: two-way analysis of variance of ln t_R, cases x seeds; `claims.seed_effects`):")


def cost_text(rows: list[dict]) -> str:
    """The runs' summed wall time, per seed, and the range of their lengths and speeds."""
    timed = [r for r in rows if _num(r.get("wall_time")) is not None]
    hours = sum(float(r["wall_time"]) for r in timed) / 3600
    text = f"Cost: the {len(rows)} runs' wall times (build, settle and rotation, one core each) sum to {hours:.1f} h"
    seeds = sorted({int(r["seed"]) for r in timed})
    if len(seeds) > 1:
        text += " (" + ", ".join(f"seed {s}: {sum(float(r['wall_time']) for r in timed if int(r['seed']) == s) / 3600:.1f} h"
                                 for s in seeds) + ")"
    if timed:
        minutes = sorted(float(r["wall_time"]) / 60 for r in timed)
        text += f"; a run took {minutes[0]:.0f}–{minutes[-1]:.0f} min"
    rates = sorted(x for x in (_num(r.get("particle_steps_per_second")) for r in timed) if x is not None)
    if rates:
        text += f" at {rates[0] / 1e6:.2f}–{rates[-1] / 1e6:.2f}e6 particle-steps/s (median {statistics.median(rates) / 1e6:.2f}e6)"
    return text + "."


def evidence(c: dict) -> int:
    """A comparison's weight for its claim: +1 for, -1 against, 0 inconclusive (a comparison marked
    `against` states the claim's opposite: C4's "0.5 beats a shorter baffle")."""
    v = {SUPPORTED: 1, CONTRADICTED: -1}.get(c["verdict"], 0)
    return -v if c.get("against") else v


def _name(key: tuple[float, float]) -> str:
    return f"k={key[0]:g}, L_b/R={key[1]:g}"


def markdown(est: dict, results: list[dict], rows: list[dict] | None = None) -> str:
    """Tables of the estimates and the verdicts, and (rows given) each seed's offset from the others."""
    lines = ["| k [J/m³] | L_b/R | n | t_R | t(M = 0.5) | M at 5 s | M at 10 s |", "|---|---|---|---|---|---|---|"]
    for (k, r), e in sorted(est.items()):
        lines.append(f"| {k:g} | {r:g} | {e['n']} | {e['t_mix'].text()} | {e['t_half'].text()} | "
                     f"{e['M_5s'].text('', 2)} | {e['M_10s'].text('', 2)} |")
    lines += ["", "| claim | quantity | verdict | comparisons (A < B: A faster, 95 % intervals apart) |", "|---|---|---|---|"]
    for v in results:
        comps = "; ".join(f"{c['why']}: {c['verdict']}" for c in v["comparisons"]) or "none possible"
        lines.append(f"| {v['claim']} | {QUANTITIES[v['quantity']]} | **{v['verdict']}** | {comps} |")
    if any(v["claim"] == "C1, k = 0" for v in results):
        lines += ["", "C1 compares the cohesive beds only, as the paper's (1500 and 4500 J/m³); \"C1, k = 0\" asks the "
                  "same of the cohesionless bed against the lowest cohesion: not a claim of the paper."]
    if rows:
        lines += ["", SEED_EFFECTS_HEAD, "", *seed_effects_text(seed_effects(rows))]
    return "\n".join(lines) + "\n"


def _seed_cell(rs: list[dict], cap: float, seeds: list[int]) -> str:
    """t_R of each packing of a case, one place per seed ("–": not run yet; "> cap" in bold:
    not mixed), up to the last seed that has a run."""
    by = {int(r["seed"]): _num(r["t_mix_lacey"]) for r in rs}
    last = max((s for s in seeds if s in by), default=0)
    return "; ".join("–" if s not in by else f"**> {cap:g}**" if by[s] is None else f"{by[s]:.1f}" for s in seeds if s <= last)


def _estimate_cell(e: Estimate) -> str:
    if e.n == 0:
        return ""
    if e.mean is None:
        return f"> {e.least:.1f} ({e.n})"
    if math.isinf(e.high):
        return f"{e.mean:.1f} ({e.n})"
    return f"{e.mean:.1f} [{e.low:.1f}, {e.high:.1f}] ({e.n})"


def report_section(rows: list[dict], est: dict, results: list[dict], cap: float, cases: int, how: str) -> str:
    """The generated part of a study report: each packing's t_R per case, the means with their
    intervals, the verdicts counted, and the runs' summed wall time. `how`: the command and
    commits, one line."""
    ks = sorted({k for k, _ in est})
    rs = sorted({r for _, r in est})
    groups: dict[tuple[float, float], list[dict]] = {}
    for row in rows:
        groups.setdefault((float(row["cohesion"]), float(row["baffle_ratio"])), []).append(row)
    head = "| k [J/m³] | " + " | ".join(f"L_b/R {r:g}" if i == 0 else f"{r:g}" for i, r in enumerate(rs)) + " |"
    rule = "|---" * (len(rs) + 1) + "|"
    all_seeds = sorted({int(row["seed"]) for row in rows})
    seeds = [head, rule] + [f"| {k:g} | " + " | ".join(_seed_cell(groups.get((k, r), []), cap, all_seeds) for r in rs) + " |"
                            for k in ks]
    means = [head, rule] + [f"| {k:g} | " + " | ".join(_estimate_cell(est[(k, r)]["t_mix"]) if (k, r) in est else "" for r in rs)
                            + " |" for k in ks]
    lines = [f"{len(rows)} of {cases} runs finished. {how}", "",
             f"t_R [s] (Lacey ≥ 0.9) of each packing, seed {'; '.join(map(str, all_seeds))} (–: not run yet; "
             "**> cap**: not mixed by the cap):", "", *seeds, "",
             "Mean t_R [s] and 95 % interval over the packings (n); \"> x\": some packing not mixed by the cap, x the "
             "mean with those at the cap, a lower bound of the mean (`study/claims.md`, `drummix.stats`):", "", *means, "",
             "Verdicts (every comparison in `study/claims.md`):", ""]
    for v in results:
        pooled = [c for c in v["comparisons"] if c.get("decides")]
        single = [c for c in v["comparisons"] if not c.get("decides")]
        sense = [evidence(c) for c in single]
        tally = f"{sense.count(1)} for it, {sense.count(-1)} against"
        if pooled and pooled[0].get("z") is not None:
            n = pooled[0]["lengths"]
            what = f"Z = {pooled[0]['z']:+.2f} over {n} length{'s' if n != 1 else ''}; intervals apart at single lengths: {tally}"
        else:
            what = f"{len(single)} comparisons of intervals: {tally}"
        lines.append(f"- {v['claim']}, {QUANTITIES[v['quantity']]}: **{v['verdict']}** ({what})")
    lines += ["", SEED_EFFECTS_HEAD, "", *seed_effects_text(seed_effects(rows))]
    lines += ["", cost_text(rows)]
    return "\n".join(lines) + "\n"
