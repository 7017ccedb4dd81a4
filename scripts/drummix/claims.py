"""The paper's claims C1-C4 decided from a campaign's cases, with intervals over seeds.

Per case (cohesion k, baffle length L_b/R; decided only for sweeps with one baffle count and one
speed, see campaign.aggregate) and quantity:
t_R (Lacey above the threshold, censored by the cap), t_half (time to M = 0.5, a fit-free rate,
censored likewise) and the Lacey index at fixed times. The claims, as tested (A < B: A mixes
faster with 95 % intervals apart; see drummix.stats):

- C1 more cohesion, longer mixing: at every L_b/R, t(k_low) < t(k_high) for each pair of
  swept cohesions above 0 in increasing order (the paper's beds are all cohesive: 1500 and 4500
  J/m^3); contradicted if the reverse holds anywhere. The cohesionless bed, where swept, is
  compared with the lowest cohesion above 0 apart ("C1, k = 0", not a claim of the paper: does
  t_R rise from k = 0?), so that it neither decides C1 nor is hidden in it.
- C2 baffles enhance mixing, especially at high cohesion: at the highest cohesion, the fastest
  baffled drum (lowest mean) < no baffles; "especially": its gain t(0) - t(best) exceeds the
  gain at the lowest cohesion above 0 (interval of the difference of gains above 0).
- C3 at high cohesion the optimum is L_b/R = 0.5 and longer baffles slow mixing again: at the
  highest cohesion, t(0.5) < t(r) for every other swept r.
- C4 low-cohesion beds need much shorter baffles: at the lowest cohesion > 0, the fastest
  L_b/R (lowest mean) is shorter than 0.5 and t(best) < t(0.5); contradicted if 0.5 is faster
  than every shorter baffle.
"""
from __future__ import annotations

import math
from typing import Any

from .stats import (CONTRADICTED, INCONCLUSIVE, SUPPORTED, Estimate, censored_interval, combine, faster, t_interval)

QUANTITIES = {"t_mix": "t_R", "t_half": "t(M = 0.5)"}


def case_estimates(rows: list[dict], cap: float, fixed_times: tuple[float, ...] = (5.0, 10.0),
                   resolution: float = 0.0) -> dict[tuple[float, float], dict]:
    """rows: one per finished run (cohesion, baffle_ratio, t_mix_lacey, t_half_lacey, and
    lacey_at_<t>s for the fixed times); resolution: the record interval the times are read to [s].
    Returns per (cohesion, ratio) the estimates."""
    groups: dict[tuple[float, float], list[dict]] = {}
    for r in rows:
        groups.setdefault((float(r["cohesion"]), float(r["baffle_ratio"])), []).append(r)
    out = {}
    for key, rs in sorted(groups.items()):
        e: dict[str, Any] = dict(n=len(rs), seeds=sorted(int(r["seed"]) for r in rs),
                                 t_mix=censored_interval([_num(r["t_mix_lacey"]) for r in rs], cap, resolution=resolution),
                                 t_half=censored_interval([_num(r["t_half_lacey"]) for r in rs], cap, resolution=resolution))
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


def _best(est: dict, k: float, ratios: list[float], q: str) -> float | None:
    """The ratio with the lowest mean (censored cases last, by their mean's lower bound)."""
    cands = [(0, e.mean, r) if e.mean is not None else (1, e.least, r)
             for r in ratios if (k, r) in est for e in [est[(k, r)][q]]]
    return min(cands)[2] if cands else None


def verdicts(est: dict, cohesions: list[float], ratios: list[float]) -> list[dict]:
    """C1-C4 for each quantity, with the comparisons that decided them."""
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
        c1 = [cmp((a, r), (b, r), f"{label}(k={a:g}) < {label}(k={b:g}) at L_b/R={r:g}")
              for r in rs for a, b in zip(cohesive, cohesive[1:])]
        out.append(dict(claim="C1", quantity=q, verdict=combine(c["verdict"] for c in c1), comparisons=c1))
        if 0.0 in ks and k_lo is not None:
            c0 = [cmp((0.0, r), (k_lo, r), f"{label}(k=0) < {label}(k={k_lo:g}) at L_b/R={r:g}") for r in rs]
            out.append(dict(claim="C1, k = 0", quantity=q, verdict=combine(c["verdict"] for c in c0), comparisons=c0))
        # C2
        baffled = [r for r in rs if r > 0]
        c2 = []
        best = _best(est, k_hi, baffled, q) if 0.0 in rs and baffled else None
        if best is not None:  # (None: no baffled case of that cohesion has finished yet)
            c2.append(cmp((k_hi, best), (k_hi, 0.0), f"best baffles {label}(L_b/R={best:g}) < no baffles at k={k_hi:g}"))
            best_lo = _best(est, k_lo, baffled, q) if k_lo is not None else None
            if best_lo is not None and k_lo != k_hi and all(key in est for key in ((k_lo, 0.0), (k_hi, 0.0))):
                gain_hi = difference(est[(k_hi, 0.0)][q], est[(k_hi, best)][q])
                gain_lo = difference(est[(k_lo, 0.0)][q], est[(k_lo, best_lo)][q])
                d = difference(gain_hi, gain_lo)
                v = SUPPORTED if d.low > 0 else CONTRADICTED if d.high < 0 else INCONCLUSIVE
                c2.append(dict(verdict=v, a=f"gain at k={k_hi:g}", b=f"gain at k={k_lo:g}",
                               why=f"gain {label}(0) - {label}(best) larger at k={k_hi:g} than at k={k_lo:g}"))
        out.append(dict(claim="C2", quantity=q, verdict=combine(c["verdict"] for c in c2), comparisons=c2))
        # C3
        c3 = [cmp((k_hi, 0.5), (k_hi, r), f"{label}(L_b/R=0.5) < {label}(L_b/R={r:g}) at k={k_hi:g}") for r in rs if r != 0.5]
        out.append(dict(claim="C3", quantity=q, verdict=combine(c["verdict"] for c in c3) if 0.5 in rs else INCONCLUSIVE,
                        comparisons=c3))
        # C4
        c4: list[dict] = []
        verdict = INCONCLUSIVE
        if k_lo is not None and 0.5 in rs:
            shorter = [r for r in rs if r < 0.5]
            best = _best(est, k_lo, rs, q)
            if best is not None and best < 0.5:
                c = cmp((k_lo, best), (k_lo, 0.5), f"{label}(L_b/R={best:g}) < {label}(L_b/R=0.5) at k={k_lo:g}")
                c4.append(c)
                verdict = SUPPORTED if c["verdict"] == SUPPORTED else INCONCLUSIVE
            against = [cmp((k_lo, 0.5), (k_lo, r), f"{label}(L_b/R=0.5) < {label}(L_b/R={r:g}) at k={k_lo:g}") for r in shorter]
            c4 += against
            if against and all(c["verdict"] == SUPPORTED for c in against):
                verdict = CONTRADICTED
        out.append(dict(claim="C4", quantity=q, verdict=verdict, comparisons=c4))
    return out


def _name(key: tuple[float, float]) -> str:
    return f"k={key[0]:g}, L_b/R={key[1]:g}"


def markdown(est: dict, results: list[dict]) -> str:
    """Tables of the estimates and the verdicts."""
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
    return "\n".join(lines) + "\n"


def _seed_cell(rs: list[dict], cap: float) -> str:
    """t_R of each packing of a case, in seed order: "> cap" (bold) where the run did not mix."""
    vals = [_num(r["t_mix_lacey"]) for r in sorted(rs, key=lambda r: int(r["seed"]))]
    return "; ".join(f"**> {cap:g}**" if v is None else f"{v:.1f}" for v in vals)


def _estimate_cell(e: Estimate) -> str:
    if e.n == 0:
        return ""
    if e.mean is None:
        lo = e.at_least if e.at_least is not None else e.low
        return f"> {lo:.1f} ({e.n})"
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
    seeds = [head, rule] + [f"| {k:g} | " + " | ".join(_seed_cell(groups.get((k, r), []), cap) for r in rs) + " |" for k in ks]
    means = [head, rule] + [f"| {k:g} | " + " | ".join(_estimate_cell(est[(k, r)]["t_mix"]) if (k, r) in est else "" for r in rs)
                            + " |" for k in ks]
    hours = sum(float(r["wall_time"]) for r in rows if r.get("wall_time") not in (None, "")) / 3600
    lines = [f"{len(rows)} of {cases} runs finished. {how}", "",
             "t_R [s] (Lacey ≥ 0.9) of each packing, seed 1; 2; 3 (**> cap**: not mixed by the cap):", "", *seeds, "",
             "Mean t_R [s] and 95 % interval over the packings (n); \"> x\": some packing not mixed by the cap, x the "
             "mean with those at the cap, a lower bound of the mean (`study/claims.md`, `drummix.stats`):", "", *means, "",
             "Verdicts (every comparison in `study/claims.md`):", ""]
    for v in results:
        counts = {x: sum(c["verdict"] == x for c in v["comparisons"]) for x in (SUPPORTED, CONTRADICTED)}
        lines.append(f"- {v['claim']}, {QUANTITIES[v['quantity']]}: **{v['verdict']}** ({counts[SUPPORTED]} of "
                     f"{len(v['comparisons'])} comparisons supported, {counts[CONTRADICTED]} contradicted)")
    lines += ["", f"Cost: the {len(rows)} runs' wall times (build, settle and rotation, one core each) sum to {hours:.1f} h."]
    return "\n".join(lines) + "\n"
