"""Issue 46's probes each change one open choice of the thesis against one common arm, so a
probe's suite must differ from suites/probe-baseline-lift-mh.yaml in that choice and nowhere
else (a stray change would make the comparison read a second factor)."""

from dataclasses import asdict
from pathlib import Path

import pytest

from harness.run.suites import load_suite

SUITES = Path(__file__).parent.parent / "suites"

# probe suite -> the resolved config fields (dotted) it may change against the baseline
PROBES = {
    "probe-k-lift-mh": {"learner.k_state", "learner.k_action"},
    "probe-box-replay-lift-mh": {"learner.box_from"},
    "probe-obs-lift-mh": {"task.obs_keys"},
    "probe-td3-unpretrained-lift-mh": {"budget.pretrain_steps"},
    "probe-schedule-lift-mh": {"start_steps", "update_after", "update_every"},
}


def flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out |= flat(v, f"{prefix}{k}.")
        else:
            out[f"{prefix}{k}"] = v
    return out


def by_algorithm_and_seed(name: str, pretrained_only: bool = False) -> dict:
    """(algorithm, seed) -> flat config of the suite's main arms (C4's extra K arm left out)."""
    suite = load_suite(SUITES / f"{name}.yaml")
    return {
        (c.config.algorithm, c.config.seed): flat(asdict(c.config))
        for c in suite.cells
        if (not pretrained_only or c.config.budget.pretrain_steps)
        and "learner.k_state" not in c.keys
    }


@pytest.mark.parametrize("probe", sorted(PROBES))
def test_a_probe_changes_its_choice_and_nothing_else(probe):
    baseline = by_algorithm_and_seed("probe-baseline-lift-mh")
    cells = by_algorithm_and_seed(probe)
    for (algorithm, seed), cfg in cells.items():
        base = baseline[(algorithm, 0)]  # the common arm has seed 0 only
        changed = {k for k in cfg.keys() | base.keys() if cfg.get(k) != base.get(k)}
        changed -= {"seed"} if seed != 0 else set()
        assert changed and changed <= PROBES[probe], (probe, algorithm, seed, changed)


def test_every_probe_suite_is_listed():
    shipped = {p.stem for p in SUITES.glob("probe-*-lift-mh.yaml")} - {"probe-baseline-lift-mh"}
    assert shipped - {"probe-pretrain-length-lift-mh", "probe-random-pairs-lift-mh"} == set(PROBES)


CUT_SHORT = {"budget.env_steps", "budget.wall_seconds", "budget.memory_mb"}


@pytest.mark.parametrize(
    "suite, also", [("probe-baseline-lift-mh", set()), ("probe-lift-ph", {"dataset"})]
)
def test_c4_cut_short(suite, also):
    """The common arm, and the lift-ph probe, are C4's cells with a smaller budget."""
    c4 = by_algorithm_and_seed("thesis-lift-mh", pretrained_only=True)  # td3 runs both ways
    for (algorithm, seed), cfg in by_algorithm_and_seed(suite).items():
        full = c4[(algorithm, seed)]
        changed = {k for k in cfg.keys() | full.keys() if cfg.get(k) != full.get(k)}
        assert changed <= CUT_SHORT | also, changed


def test_the_random_pair_probe_is_c4s_pretraining_alone():
    """Its z-score cells must be C4's seed-0 pretraining (the probe's readings hang on that)."""
    c4 = by_algorithm_and_seed("thesis-lift-mh", pretrained_only=True)
    cells = by_algorithm_and_seed("probe-random-pairs-lift-mh")
    assert set(cells) == {("btd3", 0), ("ubtd3", 0)}
    for key, cfg in cells.items():
        changed = {k for k in cfg.keys() | c4[key].keys() if cfg.get(k) != c4[key].get(k)}
        assert changed <= CUT_SHORT | {"budget.grad_steps", "record"}, changed
        assert cfg["budget.pretrain_steps"] == cfg["budget.grad_steps"] == 20_000


def test_c4s_extra_arm_is_ubtd3_with_its_k_and_nothing_else():
    """C4's one extra variant (issue 48, item 2) is the K probe's reading, on seeds 0 and 15."""
    suite = load_suite(SUITES / "thesis-lift-mh.yaml")
    main = by_algorithm_and_seed("thesis-lift-mh", pretrained_only=True)
    extra = [c for c in suite.cells if "learner.k_state" in c.keys]
    assert sorted(c.config.seed for c in extra) == [0, 15]
    for c in extra:
        cfg = flat(asdict(c.config))
        base = main[("ubtd3", c.config.seed)]
        changed = {k: cfg[k] for k in cfg if cfg[k] != base.get(k)}
        assert changed == {"learner.k_state": 1.5, "learner.k_action": 1.5}, changed
