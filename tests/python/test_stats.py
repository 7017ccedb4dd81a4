"""Intervals over seeds, censoring by the time cap, and the verdicts on C1-C4."""
from __future__ import annotations

import math

import pytest

from drummix import claims, stats


def test_t_interval_matches_the_t_distribution():
    # n = 3, s = 1: half-width t(0.975, 2) / sqrt(3) = 4.3027 / 1.7321
    e = stats.t_interval([1.0, 2.0, 3.0])
    assert e.mean == 2.0 and e.n == 3
    assert e.high - e.mean == pytest.approx(4.302653 / math.sqrt(3), rel=1e-6)
    one = stats.t_interval([4.0])
    assert one.mean == 4.0 and math.isinf(one.low) and math.isinf(one.high)
    assert "no interval" in one.text()


def test_censored_runs_are_never_averaged_as_the_cap():
    e = stats.censored_interval([5.0, None, 7.0], cap=10.0)
    assert e.mean is None and e.censored == 1 and math.isinf(e.high)
    assert e.low == pytest.approx(stats.t_interval([5.0, 10.0, 7.0]).low)
    # the seeds' mean is above (5 + 10 + 7) / 3 = 7.33 whatever the censored run's true value
    assert e.at_least == pytest.approx(22 / 3)
    assert e.text().startswith("mean > 7.3 s") and "1 of 3 not mixed" in e.text() and "lower bound" in e.text()
    two = stats.censored_interval([49.4, None], cap=60.0)  # the study's k = 0 case: the t bound is 0
    assert two.low == 0.0 and "mean > 54.7 s" in two.text()
    allc = stats.censored_interval([None, None], cap=60.0)
    assert (allc.low, allc.high, allc.mean) == (60.0, math.inf, None)


def test_verdicts_from_intervals():
    fast, slow = stats.t_interval([5.0, 5.2, 4.9]), stats.t_interval([9.0, 9.3, 8.8])
    assert stats.faster(fast, slow) == stats.SUPPORTED
    assert stats.faster(slow, fast) == stats.CONTRADICTED
    wide = stats.t_interval([4.0, 10.0, 7.0])
    assert stats.faster(fast, wide) == stats.INCONCLUSIVE
    never = stats.censored_interval([None, None, None], cap=60.0)
    assert stats.faster(slow, never) == stats.SUPPORTED  # mixed by 9.3 s, the other not by 60 s
    assert stats.combine([stats.SUPPORTED, stats.INCONCLUSIVE]) == stats.INCONCLUSIVE
    assert stats.combine([stats.SUPPORTED, stats.CONTRADICTED]) == stats.CONTRADICTED


def rows_for(table: dict[tuple[float, float], list[float | None]], cap: float = 60.0) -> list[dict]:
    out = []
    for (k, r), ts in table.items():
        for s, t in enumerate(ts, 1):
            out.append(dict(cohesion=k, baffle_ratio=r, seed=s, t_mix_lacey=t, t_half_lacey=None if t is None else t / 2,
                            lacey_at_5s=0.5, lacey_at_10s=0.8))
    return out


def by_claim(v):
    return {(x["claim"], x["quantity"]): x["verdict"] for x in v}


def test_claims_as_the_paper_states_them_are_supported():
    # high cohesion: slow without baffles, best at 0.5, slower again at 0.75; low cohesion: best at 0.25
    table = {(1500.0, 0.0): [12, 12.5, 11.8], (1500.0, 0.25): [8, 8.2, 7.9], (1500.0, 0.5): [11, 11.3, 10.8],
             (1500.0, 0.75): [14, 14.2, 13.7],
             (4500.0, 0.0): [None, None, None], (4500.0, 0.25): [30, 31, 29], (4500.0, 0.5): [20, 20.5, 19.6],
             (4500.0, 0.75): [26, 27, 25.5]}
    est = claims.case_estimates(rows_for(table), cap=60.0)
    v = by_claim(claims.verdicts(est, [1500.0, 4500.0], [0.0, 0.25, 0.5, 0.75]))
    for c in ("C1", "C2", "C3", "C4"):
        assert v[(c, "t_mix")] == stats.SUPPORTED, (c, v)
    md = claims.markdown(est, claims.verdicts(est, [1500.0, 4500.0], [0.0, 0.25, 0.5, 0.75]))
    assert "mean > 60.0 s (3 of 3 not mixed by the cap; 95 % lower bound" in md and "**supported**" in md


def test_claims_contradicted_and_inconclusive():
    # high cohesion mixes faster than low (C1 reversed), 0.75 clearly beats 0.5 (C3 contradicted),
    # at low cohesion 0.5 beats every shorter baffle (C4 contradicted); a noisy case: inconclusive
    table = {(1500.0, 0.0): [20, 21, 19], (1500.0, 0.25): [18, 18.5, 17.5], (1500.0, 0.5): [10, 10.2, 9.9],
             (1500.0, 0.75): [10, 30, 20],
             (4500.0, 0.0): [15, 15.5, 14.6], (4500.0, 0.25): [12, 12.5, 11.8], (4500.0, 0.5): [9, 9.2, 8.9],
             (4500.0, 0.75): [5, 5.1, 4.9]}
    est = claims.case_estimates(rows_for(table), cap=60.0)
    v = by_claim(claims.verdicts(est, [1500.0, 4500.0], [0.0, 0.25, 0.5, 0.75]))
    assert v[("C1", "t_mix")] == stats.CONTRADICTED
    assert v[("C3", "t_mix")] == stats.CONTRADICTED
    assert v[("C4", "t_mix")] == stats.CONTRADICTED
    one_seed = claims.case_estimates(rows_for({(1500.0, 0.0): [10], (4500.0, 0.0): [20]}), cap=60.0)
    assert by_claim(claims.verdicts(one_seed, [1500.0, 4500.0], [0.0]))[("C1", "t_mix")] == stats.INCONCLUSIVE


def test_a_partial_study_gives_inconclusive_claims_not_a_crash():
    """After the first piece of a study (no baffled case at high cohesion yet, one cohesion
    missing), every claim is decided as far as the cases allow, without an error."""
    table = {(1500.0, 0.0): [12.0], (1500.0, 0.25): [8.0], (4500.0, 0.0): [None]}
    est = claims.case_estimates(rows_for(table), cap=60.0)
    v = claims.verdicts(est, [0.0, 1500.0, 4500.0], [0.0, 0.25, 0.5])
    assert {x["claim"] for x in v} == {"C1", "C1, k = 0", "C2", "C3", "C4"}
    assert all(x["verdict"] == stats.INCONCLUSIVE for x in v)


def test_censored_lower_bounds_are_per_run_and_never_negative():
    e = stats.censored_interval([1.0, None], cap=[60.0, 25.0])  # the second run lasted 25 s
    assert e.low >= 0.0 and e.mean is None
    # every run censored: the same t bound with the runs at their caps (32.5 +- 12.7 x 10.6 / sqrt(2): 0),
    # their mean a hard lower bound; one censored run, like one mixed run, gives no interval
    both = stats.censored_interval([None, None], cap=[40.0, 25.0])
    assert both.low == 0.0 and both.at_least == 32.5 and both.least == 32.5
    one = stats.censored_interval([None], cap=60.0)
    assert one.low == 0.0 and one.least == 60.0
    assert stats.faster(stats.censored_interval([10.0, 10.2], 60.0, resolution=0.1), one) == stats.INCONCLUSIVE
    assert stats.faster(stats.censored_interval([10.0, 10.2, 10.1], 60.0), stats.censored_interval([None] * 3, 60.0)) == stats.SUPPORTED


def test_censored_cases_rank_by_their_means_lower_bound():
    """Among cases not all mixed, the one whose mean is bounded lower ranks first; the t bound (0
    with two seeds, a tie broken by the shorter baffle) must not decide: here 0.125 (40 and > 60,
    mean > 50) beats 0 (50 and > 60, mean > 55)."""
    from drummix.claims import _best
    est = {(0.0, 0.0): {"t_mix": stats.censored_interval([50.0, None], cap=60.0)},
           (0.0, 0.125): {"t_mix": stats.censored_interval([40.0, None], cap=60.0)}}
    assert est[(0.0, 0.0)]["t_mix"].low == est[(0.0, 0.125)]["t_mix"].low == 0.0
    assert _best(est, 0.0, [0.0, 0.125], "t_mix") == 0.125
    est[(0.0, 0.25)] = {"t_mix": stats.censored_interval([58.0, 59.0], cap=60.0)}
    assert _best(est, 0.0, [0.0, 0.125, 0.25], "t_mix") == 0.25  # a mixed case before any censored one


def test_times_read_off_records_keep_their_resolution():
    """Two seeds crossing at the same 0.1 s record (the study's k = 0, L_b/R = 0.125: 24.7 and
    24.7 s): without the resolution the interval has zero width. With it, s = 0.1 / sqrt(12) =
    0.02887 s and the half-width is t(0.975, 1) 12.706 x 0.02887 / sqrt(2) = 0.2594 s (hand
    calculation). Where the values differ, the variance adds: s^2 = 0.5 + 0.01 / 12 for 1 and 2 s."""
    bare = stats.t_interval([24.7, 24.7])
    assert bare.low == bare.high == pytest.approx(24.7)
    e = stats.censored_interval([24.7, 24.7], cap=60.0, resolution=0.1)
    assert e.high - e.mean == pytest.approx(0.2594, abs=1e-4) and e.mean - e.low == pytest.approx(0.2594, abs=1e-4)
    d = stats.t_interval([1.0, 2.0], resolution=0.1)
    assert d.high - d.mean == pytest.approx(12.706 * math.sqrt(0.5 + 0.01 / 12) / math.sqrt(2), rel=1e-4)
    part = stats.censored_interval([24.7, None], cap=60.0, resolution=0.1)  # the censored bound takes it too
    assert part.low == pytest.approx(max(0.0, stats.t_interval([24.7, 60.0], resolution=0.1).low))


def test_the_cohesionless_bed_is_compared_apart_from_c1():
    """The paper's C1 is about cohesive beds (1500 -> 4500 J/m^3). A cohesionless bed slower than
    the low-cohesion one (as in our study without baffles) must not contradict C1; it is reported
    as "C1, k = 0", here contradicted (t_R falls from k = 0 to 1500), while C1 is supported."""
    table = {(0.0, 0.0): [40, 41, 39.5], (0.0, 0.5): [20, 20.4, 19.8],
             (1500.0, 0.0): [12, 12.5, 11.8], (1500.0, 0.5): [11, 11.3, 10.8],
             (4500.0, 0.0): [30, 31, 29], (4500.0, 0.5): [20.5, 21, 20.6]}
    est = claims.case_estimates(rows_for(table), cap=60.0, resolution=0.1)
    results = claims.verdicts(est, [0.0, 1500.0, 4500.0], [0.0, 0.5])
    v = by_claim(results)
    assert v[("C1", "t_mix")] == stats.SUPPORTED
    assert v[("C1, k = 0", "t_mix")] == stats.CONTRADICTED
    c1 = next(x for x in results if x["claim"] == "C1" and x["quantity"] == "t_mix")
    # the combined test (it decides), then the two lengths' interval comparisons, none of them k = 0
    assert all("k=0)" not in c["why"] for c in c1["comparisons"]) and len(c1["comparisons"]) == 3
    assert c1["comparisons"][0]["decides"] and "Stouffer" in c1["comparisons"][0]["why"]
    md = claims.markdown(est, results)
    assert "| C1, k = 0 | t_R | **contradicted** |" in md and "not a claim of the paper" in md
    # without a cohesionless case there is no such row
    only = {k: v for k, v in table.items() if k[0] > 0}
    assert "C1, k = 0" not in {x["claim"] for x in claims.verdicts(claims.case_estimates(rows_for(only), 60.0), [1500.0, 4500.0], [0.0, 0.5])}


def test_report_section_tables_and_counts():
    """Two cases of two cohesions at one length, three packings each, one of them not mixed by
    the cap: each packing's t_R in seed order ("> 60" bold where censored), the means with their
    intervals (hand: 10, 11, 12 s give 11.0 +- 4.303 x 1 / sqrt(3) with s^2 = 1 + 0.01/12:
    [8.5, 13.5]; 30, > 60, 40: mean > 43.3), the verdicts counted, and the summed wall time (3 x 1800 + 3 x 3600 s = 4.5 h)."""
    table = {(1500.0, 0.5): [10.0, 11.0, 12.0], (4500.0, 0.5): [30.0, None, 40.0]}
    rows = rows_for(table)
    for r in rows:
        r["wall_time"] = 1800.0 if r["cohesion"] == 1500.0 else 3600.0
    est = claims.case_estimates(rows, cap=60.0, resolution=0.1)
    results = claims.verdicts(est, [1500.0, 4500.0], [0.5], 60.0)
    text = claims.report_section(rows, est, results, 60.0, 6, "How.")
    assert text.startswith("6 of 6 runs finished. How.")
    assert "| 1500 | 10.0; 11.0; 12.0 |" in text and "| 4500 | 30.0; **> 60**; 40.0 |" in text
    assert "| 1500 | 11.0 [8.5, 13.5] (3) |" in text and "| 4500 | > 43.3 (3) |" in text
    # C1 at one length: Welch t = 32.3 / 8.84 = 3.66 with 2.0 df, one-sided p 0.033, z = 1.84 < 1.96;
    # the intervals overlap too (the censored case's bound, 43.3 - 4.303 x 15.28 / sqrt(3) = 5.4 s)
    assert "- C1, t_R: **inconclusive** (Z = +1.84 over 1 length; intervals apart at single lengths: 0 for it, 0 against)" in text
    assert text.rstrip().endswith("sum to 4.5 h (seed 1: 1.5 h, seed 2: 1.5 h, seed 3: 1.5 h); a run took 30–60 min.")
    for r in rows:
        r["particle_steps_per_second"] = 1.0e6 if r["seed"] == 1 else 2.0e6
    assert claims.cost_text(rows).endswith("at 1.00–2.00e6 particle-steps/s (median 2.00e6).")
    # a case with seeds 1 and 3 only: a place kept for seed 2
    gap = [r for r in rows if not (r["cohesion"] == 1500.0 and r["seed"] == 2)]
    est = claims.case_estimates(gap, cap=60.0, resolution=0.1)
    assert "| 1500 | 10.0; –; 12.0 |" in claims.report_section(gap, est, claims.verdicts(est, [1500.0, 4500.0], [0.5], 60.0),
                                                               60.0, 6, "How.")


def test_c1_combines_the_lengths_and_welch_by_hand():
    """welch_z against a hand calculation (10, 11, 12 s against 30, 60, 40 s, 0.1 s records:
    t = 3.658, 2.017 df, z = 1.836); C1 over lengths whose effect varies (+30, +12, +9, +4 s,
    each seed spread 0.3 s): every length alone is apart, and the combined Z is large: supported,
    where a t-test of the mean difference over the lengths (11 +- 3.18 x 11.2 / 2) would not be.
    One reversed length among six that rise does not make it contradicted."""
    assert claims.welch_z([10, 11, 12], [30, 60, 40], 0.1) == pytest.approx(1.836, abs=2e-3)
    assert claims.welch_z([10], [30, 31], 0.1) is None
    # exact values without spread: the sign alone, at the clip (no division by zero)
    assert claims.welch_z([10, 10], [12, 12]) == pytest.approx(7.03, abs=0.01)
    assert claims.welch_z([12, 12], [10, 10]) == pytest.approx(-7.03, abs=0.01) and claims.welch_z([1, 1], [1, 1]) == 0.0
    lo = {0.0: 12, 0.25: 8, 0.5: 11, 0.75: 14}
    effect = {0.0: 30, 0.25: 12, 0.5: 9, 0.75: 4}
    table = {}
    for r, t0 in lo.items():
        table[(1500.0, r)] = [t0 - 0.3, t0, t0 + 0.3]
        table[(4500.0, r)] = [t0 + effect[r] - 0.3, t0 + effect[r], t0 + effect[r] + 0.3]
    est = claims.case_estimates(rows_for(table), cap=60.0, resolution=0.1)
    v = by_claim(claims.verdicts(est, [1500.0, 4500.0], list(lo), 60.0))
    assert v[("C1", "t_mix")] == stats.SUPPORTED
    mixed = {}
    for i, r in enumerate((0.0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75)):
        d = -2.0 if i == 3 else 2.0  # one length reversed
        mixed[(1500.0, r)] = [10.0, 10.1, 10.2]
        mixed[(4500.0, r)] = [10.0 + d, 10.1 + d, 10.2 + d]
    est = claims.case_estimates(rows_for(mixed), cap=60.0, resolution=0.1)
    results = claims.verdicts(est, [1500.0, 4500.0], [r for _, r in mixed if _ == 1500.0], 60.0)
    c1 = next(x for x in results if x["claim"] == "C1" and x["quantity"] == "t_mix")
    assert c1["verdict"] == stats.SUPPORTED
    assert [c["verdict"] for c in c1["comparisons"][1:]].count(stats.CONTRADICTED) == 1  # listed, not deciding


def test_c4_looks_at_baffled_drums_only_and_c2_at_relative_gains():
    """C4: at low cohesion no baffles (8 s) beats every baffled drum, whose best is 0.25 (11 s)
    against 0.5 (12 s), overlapping: inconclusive, not supported by the unbaffled drum. C2: both
    cohesions gain 20 % (12 -> 9.6 s, 30 -> 24 s): the gain is larger in seconds at high cohesion,
    not relatively: 'especially' is not supported."""
    table = {(1500.0, 0.0): [7.8, 8.0, 8.2], (1500.0, 0.25): [10.0, 11.0, 12.0], (1500.0, 0.5): [11.0, 12.0, 13.0],
             (4500.0, 0.0): [29.8, 30.0, 30.2], (4500.0, 0.25): [23.8, 24.0, 24.2], (4500.0, 0.5): [25.8, 26.0, 26.2]}
    table[(1500.0, 0.0)] = [11.8, 12.0, 12.2]
    table[(1500.0, 0.25)] = [9.4, 9.6, 9.8]
    est = claims.case_estimates(rows_for(table), cap=60.0, resolution=0.1)
    results = claims.verdicts(est, [1500.0, 4500.0], [0.0, 0.25, 0.5], 60.0)
    c2 = next(x for x in results if x["claim"] == "C2" and x["quantity"] == "t_mix")
    assert c2["comparisons"][0]["verdict"] == stats.SUPPORTED  # baffles help at high cohesion
    assert c2["comparisons"][1]["verdict"] == stats.INCONCLUSIVE and c2["verdict"] == stats.INCONCLUSIVE
    slow = dict(table)
    slow[(1500.0, 0.0)] = [7.8, 8.0, 8.2]
    slow[(1500.0, 0.25)] = [10.0, 11.0, 12.0]
    est = claims.case_estimates(rows_for(slow), cap=60.0, resolution=0.1)
    c4 = next(x for x in claims.verdicts(est, [1500.0, 4500.0], [0.0, 0.25, 0.5], 60.0)
              if x["claim"] == "C4" and x["quantity"] == "t_mix")
    assert c4["verdict"] == stats.INCONCLUSIVE and "L_b/R=0.25" in c4["comparisons"][0]["why"]


def test_seed_effects_by_hand():
    """ln t_R = case + seed + residual with seed effects -0.1, 0, +0.1, case effects 1, 2, 3 and
    residuals [[.01, -.02, .01], [-.02, .04, -.02], [.01, -.02, .01]] (rows and columns sum to 0,
    so the seed means give the effects exactly). By hand: SS_seed = 3 x 0.02 = 0.06 on 2 df,
    SS_res = 4 x 1e-4 + 4 x 4e-4 + 16e-4 = 0.0036 on 4 df: F = 0.03 / 0.0009 = 33.3 (p = 0.0032);
    each effect +- t(0.975, 4) sqrt(0.0009 x 2 / 9) = 2.7764 x 0.014142 = 0.03926 in ln t, so seed 3
    is a factor exp(0.1) = 1.105 [exp(0.0607), exp(0.1393)] = [1.063, 1.149]. A fourth case with a
    run not mixed by the cap is left out and counted."""
    res = [[0.01, -0.02, 0.01], [-0.02, 0.04, -0.02], [0.01, -0.02, 0.01]]
    table = {(1500.0, r): [math.exp(case + seed + res[i][j]) for j, seed in enumerate((-0.1, 0.0, 0.1))]
             for i, (r, case) in enumerate(((0.0, 1.0), (0.25, 2.0), (0.5, 3.0)))}
    table[(4500.0, 0.0)] = [30.0, None, 40.0]
    rows = rows_for(table)
    for r in rows:
        r["commit"] = "d3e1612aaaa" if r["seed"] == 1 else "0682141bbbb"
    e = claims.seed_effects(rows)
    assert (e["cases"], e["unmixed"], e["df"]) == (3, 1, (2, 4))
    assert e["F"] == pytest.approx(0.03 / 0.0009, rel=1e-9)
    from scipy.stats import f
    assert e["p"] == pytest.approx(f.sf(0.03 / 0.0009, 2, 4), rel=1e-9) and e["p"] < 0.01
    three = e["effects"][2]
    assert three["factor"] == pytest.approx(math.exp(0.1), rel=1e-9)
    half = 2.776445 * math.sqrt(0.0009 * 2 / 9)
    assert (three["low"], three["high"]) == (pytest.approx(math.exp(0.1 - half), rel=1e-6), pytest.approx(math.exp(0.1 + half), rel=1e-6))
    text = claims.seed_effects_text(e)
    assert text[0] == "- seed 1 (runs at d3e1612): -9.5 % [-13.0, -5.9]"
    assert text[-1].startswith("- over 3 cases; left out: 1 with an unmixed run, 0 not run at every seed: F = 33.33 on (2, 4) df")
    assert text[-1].endswith("**a seed effect**")
    # the same cases without the seed effect: F = 0, no effect seen
    flat = rows_for({(1500.0, r): [math.exp(case + res[i][j]) for j in range(3)]
                     for i, (r, case) in enumerate(((0.0, 1.0), (0.25, 2.0), (0.5, 3.0)))})
    e0 = claims.seed_effects(flat)
    assert e0["F"] == pytest.approx(0.0, abs=1e-9) and claims.seed_effects_text(e0)[-1].endswith("**no seed effect seen**")
    # and it reaches the report section and claims.md
    est = claims.case_estimates(rows, cap=60.0, resolution=0.1)
    results = claims.verdicts(est, [1500.0, 4500.0], [0.0, 0.25, 0.5], 60.0)
    assert text[0] in claims.report_section(rows, est, results, 60.0, 12, "How.")
    assert text[0] in claims.markdown(est, results, rows)
    assert claims.seed_effects_text(claims.seed_effects(rows_for({(0.0, 0.0): [1.0, 2.0]}))) == [
        "- too few cases mixed at every seed (1) to compare the seeds"]


def test_a_run_with_its_own_cap_is_censored_there():
    """Rows may carry their own cap (drummix.sensitivity: a run that ended before mixing at another
    setting is censored at its end): the mean's lower bound and C1's test use it, not the sweep's."""
    rows = rows_for({(1500.0, 0.0): [5.0, 6.0], (4500.0, 0.0): [None, None]})
    for r in rows:
        if r["cohesion"] == 4500.0:
            r["cap"] = 12.0
    est = claims.case_estimates(rows, cap=60.0, resolution=0.1)
    assert est[(4500.0, 0.0)]["t_mix"].at_least == pytest.approx(12.0)
    assert est[(1500.0, 0.0)]["caps"] == [60.0, 60.0]
    z, used, _ = claims.rises_test(est, [((1500.0, 0.0), (4500.0, 0.0))], "t_mix", cap=60.0)
    # Welch by hand on 5, 6 against 12, 12 (s^2 = 0.5 + 0.01/12 and 0.01/12): t = 6.5 / 0.5008, 1.0 df
    from scipy.stats import norm
    from scipy.stats import t as student_t
    va, vb = 0.5 + 0.01 / 12, 0.01 / 12
    se2 = va / 2 + vb / 2
    df = se2 ** 2 / ((va / 2) ** 2 + (vb / 2) ** 2)
    assert used == 1 and z == pytest.approx(norm.ppf(student_t.cdf(6.5 / se2 ** 0.5, df)), rel=1e-9)


def test_the_report_counts_evidence_for_and_against_each_claim():
    """C4 at k = 1500: 0.125 beats 0.5 (for the claim; so is "0.5 beats 0.125" contradicted) but 0.5
    beats 0.25 (against it, though that comparison's own verdict reads "supported")."""
    table = {(1500.0, 0.0): [11.3, 11.4, 11.5], (1500.0, 0.125): [10.0, 10.1, 10.2], (1500.0, 0.25): [12.0, 12.1, 12.2],
             (1500.0, 0.5): [11.0, 11.1, 11.2]}
    rows = rows_for(table)
    est = claims.case_estimates(rows, cap=60.0, resolution=0.1)
    results = claims.verdicts(est, [1500.0, 4500.0], [0.0, 0.125, 0.25, 0.5], 60.0)
    assert by_claim(results)[("C4", "t_mix")] == stats.SUPPORTED
    text = claims.report_section(rows, est, results, 60.0, 12, "How.")
    assert "- C4, t_R: **supported** (3 comparisons of intervals: 2 for it, 1 against)" in text
