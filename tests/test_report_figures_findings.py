"""Hand cases for the curve aggregation over seeds and the computed findings."""

import numpy as np
import pandas as pd

from reports.figures import FIGURES, over_seeds, series_colors, t975, trailing_mean
from reports.findings import findings
from reports.tables import summary


def _evals(rows):
    return pd.DataFrame(
        [{"seed": s, "env_step": e, "episode": ep, "value": v} for s, e, ep, v in rows]
    )


def test_env_step_curves_hold_each_seed_and_stop_where_one_ends():
    part = _evals(
        [
            (0, 0, 0, 0.0),
            (0, 100, 5, 0.5),
            (0, 250, 10, 1.0),
            (1, 0, 0, 0.0),
            (1, 150, 5, 1.0),
            (1, 300, 10, 1.0),
        ]
    )
    xs, mean, lo, hi = over_seeds(part, "env_step", "sd")
    assert xs.tolist() == [0, 100, 150, 250]
    assert mean.tolist() == [0.0, 0.25, 0.75, 1.0]
    assert np.allclose(
        hi - mean, [0.0, np.std([0.5, 0.0], ddof=1), np.std([0.5, 1.0], ddof=1), 0.0]
    )


def test_episode_curves_only_where_every_seed_has_a_value_and_the_t_interval():
    part = _evals([(0, 0, 0, 0.0), (0, 0, 5, 1.0), (0, 0, 10, 1.0), (1, 0, 0, 0.0), (1, 0, 5, 0.0)])
    xs, mean, lo, hi = over_seeds(part, "episode", "ci95")
    assert xs.tolist() == [0, 5]  # episode 10 has one seed: a mean of survivors is not drawn
    assert mean.tolist() == [0.0, 0.5]
    assert np.isclose(hi[1] - mean[1], 12.706 * np.std([1.0, 0.0], ddof=1) / np.sqrt(2))
    assert t975(3) == 3.182 and t975(11) == 2.179 and t975(100) == 1.96


def test_test_curves_are_each_seeds_trailing_mean_in_its_own_env_step_order():
    part = _evals([(1, 20, 2, 1.0), (0, 30, 3, 0.2), (0, 10, 1, 0.0), (0, 20, 2, 1.0)])
    out = trailing_mean(part, 2)
    assert out["seed"].tolist() == [0, 0, 0, 1]
    assert out["env_step"].tolist() == [10, 20, 30, 20]
    assert np.allclose(out["value"], [0.0, 0.5, 0.6, 1.0])  # a seed's first: fewer than 2
    smoothed = {f.name for f in FIGURES if f.smooth}
    assert smoothed == {
        "fig_7_4_test_return",
        "fig_7_4_test_return_env_steps",
        "fig_test_success",
        "fig_test_success_env_steps",
    }  # evaluations only: the critic's extremes are never averaged away


def test_a_diverging_critic_goes_on_a_symlog_axis_a_return_above_20_does_not():
    import matplotlib.pyplot as plt

    from reports.figures import _axes

    spec = {f.name: f for f in FIGURES}
    values = pd.DataFrame({"value": [0.0, 5.0, 22.4]})  # 22.4: an interrupted hold (>20)
    scales = {}
    for name in ("fig_7_4_test_return", "fig_7_1_batch_q_minmax"):
        fig, ax = plt.subplots()
        _axes(ax, "can-mg", values, spec[name])
        scales[name] = ax.get_yscale()
        plt.close(fig)
    assert scales == {"fig_7_4_test_return": "linear", "fig_7_1_batch_q_minmax": "symlog"}


def test_variants_of_one_algorithm_never_share_a_colour():
    m = pd.DataFrame(
        {
            "algorithm": ["td3", "td3", "btd3", "mine"],
            "label": ["td3[a=1]", "td3[a=0]", "btd3", "mine"],
        }
    )
    colors = series_colors(m)
    assert (
        list(colors) == ["td3[a=1]", "td3[a=0]", "btd3", "mine"] and len(set(colors.values())) == 4
    )
    assert colors["td3[a=1]"] == "#1f77b4"  # the first td3 variant in cell order keeps td3's colour


def _cells(spec):
    rows = []
    for label, ds, finals in spec:
        for seed, f in enumerate(finals):
            rows.append(
                {
                    "cell": f"{label}-{ds}-{seed}",
                    "algorithm": label,
                    "variant": "",
                    "label": label,
                    "dataset": ds,
                    "seed": seed,
                    "status": "done" if f is not None else "failed",
                    "final_success": f if f is not None else np.nan,
                    "best_success": f if f is not None else np.nan,
                    "final_return": 0.0,
                    "best_return": 0.0,
                    "env_steps_to_50": 1000.0 if f is not None and f >= 0.5 else np.nan,
                    "env_steps_to_80": np.nan,
                    "env_steps_to_100": np.nan,
                    "env_steps": 2000,
                }
            )
    return pd.DataFrame(rows)


def test_findings_name_the_best_variant_and_whether_its_ci_is_clear():
    cells = _cells(
        [
            ("btd3", "lift-mg", [1.0, 1.0, 0.8, 1.0]),
            ("td3", "lift-mg", [0.0, 0.2, 0.0, 0.0]),
            ("btd3", "can-mg", [0.6, 0.0, 0.2, 0.4]),
            ("td3", "can-mg", [0.4, 0.2, 0.0, None]),
        ]
    )
    lines = findings(summary(cells), cells)
    assert lines[0].startswith(
        "lift-mg: highest final test success (IQM over seeds) is btd3 at 1.00; "
        "its 95% CI is clear of every other variant's."
    )
    assert "btd3 4/4 cells (median 1000 env steps)" in lines[0]
    assert lines[1].startswith(
        "can-mg: highest final test success (IQM over seeds) is btd3 at 0.30; "
        "its 95% CI overlaps td3's"
    )
    assert any("td3-can-mg-3" in ln and "left out" in ln for ln in lines)
    assert any(ln.startswith("Not finished: 1 of 16 cells (1 failed)") for ln in lines)


def test_findings_say_a_first_crossing_at_env_step_0_is_the_end_of_pretraining():
    cells = _cells([("ubtd3", "lift-mh", [0.8, 0.6]), ("td3", "lift-mh", [0.0, 0.0])])
    cells["env_steps_to_50"] = [0.0, 0.0, np.nan, np.nan]  # a pretraining-only suite
    lines = findings(summary(cells), cells)
    assert "ubtd3 2/2 cells (median at the end of pretraining, 0 env steps)" in lines[0]
    assert lines[0].endswith(
        "Reached 50% test success at some evaluation: "
        "ubtd3 2/2 cells (median at the end of pretraining, 0 env steps)."
    )


def test_findings_do_not_call_a_suite_with_some_success_a_suite_with_none():
    cells = _cells(
        [
            ("td3", "lift-mg", [0.0, 0.0, 0.0, 0.4]),
            ("btd3", "lift-mg", [0.0, 0.0, 0.0, 0.0]),
            ("td3", "lift-ph", [0.0, 0.0]),
            ("btd3", "lift-ph", [0.0, 0.0]),
        ]
    )
    lines = findings(summary(cells), cells)
    assert lines[0].startswith(
        "lift-mg: every variant's final test success IQM is 0; "
        "cells with some final success: td3-lift-mg-3 (0.40)."
    )
    assert lines[1] == (
        "No cell succeeds at its last evaluation on lift-ph (2 variants): "
        "final test success 0 everywhere."
    )


def test_the_datasets_where_no_cell_succeeds_are_said_once_where_the_first_stood():
    cells = _cells(
        [
            ("td3", "lift-ph", [0.0]),
            ("bc", "lift-ph", [0.0]),
            ("td3", "lift-mh", [0.0, 1.0]),
            ("td3", "can-mg", [0.0]),
            ("bc", "can-mg", [0.0]),
        ]
    )
    lines = findings(summary(cells), cells)
    assert lines == [
        "No cell succeeds at its last evaluation on lift-ph (2 variants), can-mg (2 variants): "
        "final test success 0 everywhere.",
        "lift-mh: highest final test success (IQM over seeds) is td3 at 0.50 (the only variant). "
        "Reached 50% test success at some evaluation: td3 1/2 cells (median 1000 env steps).",
    ]
    # a rule that holds for some cell gives its dataset a headline of its own
    cells["not_pretrained"] = ["yes", "", "no", "no", "no", ""]
    lines = findings(summary(cells), cells)
    assert lines[0] == "lift-ph: no cell succeeds at its last evaluation."
    assert lines[1] == (
        "lift-ph, cells the rules hold for (docs/protocol.md, Critic rules): "
        "could not be pretrained td3 1/1."
    )
    assert lines[2].startswith("lift-mh: highest") and lines[3].startswith("No cell succeeds")
    assert "can-mg (2 variants)" in lines[3] and "lift-ph" not in lines[3]


def test_findings_give_each_datasets_rule_counts_where_a_rule_was_read():
    cells = _cells([("td3", "lift-mh", [0.0, 0.0, 0.0]), ("btd3", "lift-mh", [0.0, 0.0])])
    cells["not_pretrained"] = ["yes", "yes", "no", "no", ""]  # the last: not read yet
    cells["unstable_online"] = ""  # a pretraining-only suite
    cells["learned"] = ""
    lines = findings(summary(cells), cells)
    assert lines[1] == (
        "lift-mh, cells the rules hold for (docs/protocol.md, Critic rules): "
        "could not be pretrained td3 2/3, others 0."
    )
    cells["not_pretrained"] = ["no", "no", "no", "no", ""]  # a rule held for no cell: no words
    assert not any("rules hold" in ln for ln in findings(summary(cells), cells))
    assert not any(
        "rules hold" in ln
        for ln in findings(summary(_cells([("td3", "x", [0.0])])), _cells([("td3", "x", [0.0])]))
    )


def test_findings_test_the_rule_counts_of_finished_cells_only():
    cells = _cells([("ubtd3", "lift-mh", [1.0] * 4), ("td3", "lift-mh", [0.0] * 4)])
    cells["learned"] = ["yes"] * 4 + ["no"] * 4
    cells["not_pretrained"] = ["no"] * 4 + ["yes", "yes", "no", "no"]
    cells["unstable_online"] = ""
    lines = findings(summary(cells), cells)
    assert lines[2] == (
        "lift-mh, Fisher's exact test on those counts (two-sided): "
        "learned ubtd3 4/4 vs td3 0/4: p = 0.029 (the smallest p these cell counts allow: 0.029)."
    )
    # two cells still running: their 'learned' is no result yet. 2/2 against 0/4: of the
    # C(6, 2) = 15 placements only 2|0 is as unlikely as the split seen (0|2 has 6 in 15)
    # (rule_tests.csv keeps every pair and its smallest p possible; the findings name p < 0.05)
    cells.loc[[2, 3], "status"] = "running"
    lines = findings(summary(cells), cells)
    assert not any("Fisher" in ln for ln in lines), lines


def test_a_one_seed_variant_is_named_not_compared_and_does_not_hide_the_others_cis():
    cells = _cells(
        [
            ("ubtd3", "lift-mh", [0.8, 0.6, 0.8, 0.6]),
            ("td3", "lift-mh", [0.0, 0.0, 0.0, 0.0]),
            ("plain", "lift-mh", [0.0]),  # one seed: no CI of its own
        ]
    )
    line = findings(summary(cells), cells)[0]
    assert line.startswith(
        "lift-mh: highest final test success (IQM over seeds) is ubtd3 at 0.70; "
        "its 95% CI is clear of every other variant's (one seed, no CI: plain)."
    ), line
    alone = cells[cells["label"] != "td3"]
    line = findings(summary(alone), alone)[0]
    assert "; no other variant has the seeds for a CI." in line, line
    best_alone = cells[cells["label"] != "ubtd3"].assign(
        final_success=lambda c: np.where(c["label"] == "plain", 1.0, c["final_success"])
    )
    line = findings(summary(best_alone), best_alone)[0]
    assert "is plain at 1.00; too few seeds for a CI." in line, line


def test_findings_name_every_variant_tied_for_the_best():
    cells = _cells(
        [("td3", "lift-mg", [0.6]), ("btd3", "lift-mg", [0.6]), ("ubtd3", "lift-mg", [0.0])]
    )
    lines = findings(summary(cells), cells)
    assert lines[0].startswith(
        "lift-mg: highest final test success (IQM over seeds) is td3 at 0.60, tied with btd3; "
        "too few seeds for a CI."
    )
