"""IQM and stratified bootstrap on hand-computed cases."""

import numpy as np
import pytest

from reports.stats import (
    aggregate,
    fisher_exact,
    iqm,
    smallest_fisher_p,
    stratified_bootstrap_ci,
)


def test_iqm_hand_computed():
    assert iqm([1, 2, 3, 4]) == 2.5  # cut 1 per end: mean(2, 3)
    assert iqm([0, 1, 2, 3, 100]) == 2.0  # cut 1 per end: mean(1, 2, 3)
    assert iqm([4, 1, 3, 2, 8, 7, 6, 5]) == 4.5  # cut 2 per end: mean(3, 4, 5, 6)
    assert iqm([7.0]) == 7.0 and np.isnan(iqm([]))
    assert iqm([1, np.nan, 3]) == 2.0  # cut 0 of 2


def test_iqm_matches_scipy_trim_mean():
    scipy_stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(0)
    for n in range(1, 30):
        x = rng.normal(size=n)
        assert iqm(x) == pytest.approx(scipy_stats.trim_mean(x, 0.25))


def test_bootstrap_ci_constant_and_two_point_cases():
    assert stratified_bootstrap_ci({"a": np.full(4, 0.8)}) == (0.8, 0.8)
    # Two runs {0, 1}: each resample's IQM (n=2, no cut) is its mean, in {0, 0.5, 1} with
    # probabilities 1/4, 1/2, 1/4; the 2.5% and 97.5% quantiles are 0 and 1.
    assert stratified_bootstrap_ci({"a": np.array([0.0, 1.0])}, reps=4000) == (0.0, 1.0)


def test_bootstrap_is_stratified_and_deterministic():
    runs = {"lift": np.array([0.0, 0.0, 0.0, 0.0]), "can": np.array([1.0, 1.0, 1.0, 1.0])}
    # Within-task resampling keeps 4 zeros and 4 ones in every resample: the IQM is always 0.5.
    assert stratified_bootstrap_ci(runs) == (0.5, 0.5)
    a = stratified_bootstrap_ci({"x": np.arange(6.0)}, seed=3)
    assert a == stratified_bootstrap_ci({"x": np.arange(6.0)}, seed=3)
    assert a[0] <= iqm(np.arange(6.0)) <= a[1]


def test_aggregate_mean_sd_over_seeds():
    out = aggregate([1.0, 2.0, 3.0, 4.0])
    assert (
        out["n"] == 4
        and out["mean"] == 2.5
        and out["sd"] == pytest.approx(np.std([1, 2, 3, 4], ddof=1))
    )
    assert out["iqm"] == 2.5 and out["iqm_ci_low"] <= 2.5 <= out["iqm_ci_high"]
    assert np.isnan(aggregate([5.0])["sd"])


def test_performance_profile_hand_computed():
    from reports.stats import performance_profile

    point, lo, hi = performance_profile(
        {"a": np.array([0.0, 0.5, 1.0]), "b": np.array([1.0, 1.0])},
        np.array([-0.1, 0.25, 0.75, 1.0]),
    )
    # task a: 3/3, 2/3, 1/3, 0/3 above each tau; task b: 1, 1, 1, 0; the mean over tasks
    assert np.allclose(point, [1.0, (2 / 3 + 1) / 2, (1 / 3 + 1) / 2, 0.0])
    assert (lo <= point + 1e-12).all() and (point <= hi + 1e-12).all()
    assert lo[0] == hi[0] == 1.0 and lo[-1] == hi[-1] == 0.0  # every resample agrees at the ends


def test_probability_of_improvement_hand_computed():
    from reports.stats import probability_of_improvement

    assert probability_of_improvement({"t": [1.0, 1.0]}, {"t": [0.0, 0.0]})[0] == 1.0
    assert probability_of_improvement({"t": [0.5, 0.5]}, {"t": [0.5]})[0] == 0.5  # ties count half
    # task t: x=0.2 beats none of y=[0.4], x=0.6 beats it -> 1/2; task u: 1 vs [1, 0] -> (0.5 + 1)/2
    p, lo, hi = probability_of_improvement(
        {"t": [0.2, 0.6], "u": [1.0], "only_x": [1.0]}, {"t": [0.4], "u": [1.0, 0.0]}
    )
    assert p == (0.5 + 0.75) / 2 and lo <= p <= hi
    assert np.isnan(probability_of_improvement({"t": [1.0]}, {"u": [0.0]})[0])  # no task in common
    # one run of each: every resample is the point, so no interval is claimed
    p, lo, hi = probability_of_improvement({"t": [1.0]}, {"t": [0.0]})
    assert p == 1.0 and np.isnan(lo) and np.isnan(hi)
    p, lo, hi = probability_of_improvement({"t": [1.0]}, {"t": [0.0, 1.0]})  # y resamples
    assert p == 0.75 and lo < hi


def test_across_datasets_names_a_one_run_comparison_without_an_interval():
    import pandas as pd

    from reports.tables import across_datasets

    cells = pd.DataFrame(
        {
            "label": ["a", "b", "c", "c"],
            "dataset": ["d"] * 4,
            "final_success": [1.0, 0.0, 0.0, 1.0],
        }
    )
    _, pairs = across_datasets(cells)
    text = dict(zip(zip(pairs["X"], pairs["Y"]), pairs["P(X > Y) [95% CI]"]))
    assert text[("a", "b")] == "1.00, CI n/a (1 run each)"
    assert text[("a", "c")].startswith("0.75 [")  # c's two runs resample


def test_fisher_exact_hand_computed():
    # 4/4 against 0/4: of the C(8, 4) = 70 ways to place 4 'yes' among 8 cells, only 4|0 and
    # its mirror 0|4 are as unlikely (1/70 each): p = 2/70.
    assert fisher_exact(4, 4, 0, 4) == pytest.approx(2 / 70)
    # 3/4 against 0/4: P(3|0) = C(4,3) C(4,0) / C(8,3) = 4/56, as unlikely as 0|3; 4/56 each.
    assert fisher_exact(3, 4, 0, 4) == pytest.approx(8 / 56)
    assert fisher_exact(2, 4, 2, 4) == pytest.approx(1.0) and fisher_exact(0, 3, 0, 5) == 1.0
    assert smallest_fisher_p(4, 4) == pytest.approx(2 / 70)  # the README's power statement
    assert smallest_fisher_p(4, 2) == pytest.approx(2 / 30)  # 4 vs 2 seeds never reach 0.05
    assert smallest_fisher_p(8, 8) == pytest.approx(2 / 12870)


def test_fisher_exact_matches_scipy():
    scipy_stats = pytest.importorskip("scipy.stats")
    for n1, n2 in [(4, 4), (4, 2), (3, 5), (1, 1), (8, 8)]:
        for k1 in range(n1 + 1):
            for k2 in range(n2 + 1):
                want = scipy_stats.fisher_exact([[k1, n1 - k1], [k2, n2 - k2]])[1]
                assert fisher_exact(k1, n1, k2, n2) == pytest.approx(want, abs=1e-12)
