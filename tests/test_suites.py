"""Suite validation: every mistake is one clear line with file, line and key."""

import textwrap

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from harness.errors import HarnessError
from harness.run.suites import load_suite

GOOD = {
    "name": "t",
    "base": {"dataset_demos": 2, "budget": {"pretrain_steps": 10, "env_steps": 20}},
    "matrix": {"algorithm": ["td3", "ubtd3"], "dataset": ["lift-ph", "can-mg"], "seed": [0, 15]},
    "budget": {"wall_seconds": 60},
}


def write(tmp_path, data, name="suite.yaml"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return path


def test_matrix_expands_with_stable_readable_ids(tmp_path):
    suite = load_suite(write(tmp_path, GOOD))
    ids = [c.id for c in suite.cells]
    assert len(ids) == 8 and ids[0] == "td3__lift-ph__seed0" and ids[-1] == "ubtd3__can-mg__seed15"
    assert [c.id for c in load_suite(write(tmp_path, GOOD, "again.yaml")).cells] == ids
    cell = suite.cells[-1]
    assert cell.config.task.name == "can" and cell.config.budget.wall_seconds == 60
    assert cell.config.learner["random_pairs"] is True and cell.config.seed == 15


def test_preset_scoped_keys_include_and_exclude(tmp_path):
    data = {
        **GOOD,
        "matrix": {"algorithm": ["td3", "ubtd3"], "ubtd3.k_state": [1.0, 2.0], "seed": [0]},
        "include": [{"algorithm": "btd3", "seed": 7}],
        "exclude": [{"algorithm": "ubtd3", "ubtd3.k_state": 1.0}],
    }
    suite = load_suite(write(tmp_path, data))
    assert [c.id for c in suite.cells] == [
        "td3__seed0",  # td3 never took ubtd3.k_state: not in its name
        "ubtd3__k_state=2.0__seed0",
        "btd3__seed7",
    ]
    assert (
        suite.cells[1].config.learner["k_state"] == 2.0
        and suite.cells[0].config.learner["k_state"] == 1.0
    )


SUITE_TEXT = """\
name: t
base:
  budget: {pretrain_steps: 10, env_steps: 20}
matrix:
  algorithm: [td3, ubtd3]
  seed: [0]
"""


@pytest.mark.parametrize(
    "edit, pattern",
    [
        (
            ("name: t", "name: t\nexecutr: {}"),
            r":2: suite: unknown key 'executr' \(did you mean 'executor'\?\)",
        ),
        (
            ("algorithm: [td3, ubtd3]", "algorithm: [td3, utd3]"),
            r":5: cell \{algorithm: utd3, seed: 0\}: "
            r"algorithm 'utd3' is not one of .*did you mean 'ubtd3'",
        ),
        (("  seed: [0]", "  seed: [zero]"), r":6: .*seed: expected a whole number, got 'zero'"),
        (("  seed: [0]", "  seed: []"), r":6: matrix.seed is empty"),
        (
            ("  seed: [0]", "  learner.k_stat: [1]"),
            r":6: matrix: unknown key 'learner.k_stat' \(did you mean 'k_state'\?\)",
        ),
        (("  seed: [0]", "  sed: [1]"), r":6: matrix: unknown key 'sed' \(did you mean 'seed'\?\)"),
        (
            ("  seed: [0]", "  dataset: [lift-hm]"),
            r"dataset 'lift-hm' is neither a generated dataset",
        ),
        (
            ("env_steps: 20", "env_step: 20"),
            r"unknown key 'env_step' \(did you mean 'env_steps'\?\)",
        ),
        (
            ("name: t", "name: t\ninclude: [{algorithm: td3, seed: 0}]"),
            r":2: duplicate cells: \{algorithm: td3, seed: 0\} is the same run as",
        ),
        (("name: t", "name: t\nexclude: [{seed: 0}]"), r"the suite has no cells"),
        (
            ("  seed: [0]", "  seed: [0, 0, 1]"),
            r":6: matrix.seed: 0 is given twice \(items 1 and 2\)",
        ),
        (
            ("  seed: [0]", "  seed:\n    - 0\n    - 1\n    - 0"),
            r":9: matrix.seed: 0 is given twice \(items 1 and 3\); give each value once",
        ),
        (
            ("name: t", "name: t\nexclude:\n  - {algorithm: td3, seed: 1}"),
            r":3: exclude\[0\]: no cell has seed 1, so the rule drops none; give one of "
            r"matrix.seed: 0$",
        ),
        (
            ("name: t", "name: t\nexclude: [{dataset: lift-mh}]"),
            r":2: exclude\[0\]: dataset is not a matrix key, so the rule drops no cell",
        ),
        (("name: t", "name: 'a/b'"), r":1: name 'a/b' must start"),
        (("  seed: [0]", "  seed: [0\n"), r"not valid YAML"),
        (("name: t", "name: !!python/object/apply:os.system ['echo pwned']"), r"not valid YAML"),
    ],
)
def test_each_mistake_is_one_clear_line(tmp_path, edit, pattern):
    path = write(tmp_path, SUITE_TEXT.replace(*edit))
    with pytest.raises(HarnessError, match=pattern) as err:
        load_suite(path)
    assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


def test_missing_and_non_mapping_files(tmp_path):
    with pytest.raises(HarnessError, match="no such suite file"):
        load_suite(tmp_path / "nope.yaml")
    with pytest.raises(HarnessError, match="a suite is a mapping"):
        load_suite(write(tmp_path, "- just\n- a list\n"))


def test_shipped_suites_validate():
    from pathlib import Path

    for path in sorted(Path(__file__).parent.parent.glob("suites/*.yaml")):
        assert load_suite(path).cells, path


# Property: whatever a user writes, the loader answers with a suite or one clean error line.
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-5, 10**6),
    st.floats(allow_nan=True),
    st.text(max_size=12),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=10), inner, max_size=3)
    ),
    max_leaves=6,
)
keys = st.sampled_from(
    [
        "name",
        "base",
        "matrix",
        "include",
        "exclude",
        "budget",
        "executor",
        "description",
        "seed",
        "algorithm",
        "base.budget",
        "base.task",
        "base.learner",
        "matrix.algorithm",
        "matrix.seed",
        "matrix.dataset",
        "matrix.learner.k_state",
        "matrix.ubtd3.k_state",
        "base.budget.env_steps",
        "executor.kind",
        "base.algorithm",
    ]
)


def _put(d, dotted, value):
    parts = dotted.split(".")
    for p in parts[:-1]:
        if not isinstance(d.get(p), dict):
            d[p] = {}
        d = d[p]
    d[parts[-1]] = value


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(edits=st.lists(st.tuples(keys, values), min_size=1, max_size=3))
@example(edits=[("matrix", {"\n": None})])  # found by hypothesis: a matrix key with a newline
@example(edits=[("matrix.seed", ["\n"])])  # and values: a seed, a dataset, an algorithm
@example(edits=[("matrix.dataset", ["\n"])])
@example(edits=[("matrix.algorithm", ["\n"])])
def test_malformed_suites_always_get_a_clean_error(tmp_path, edits):
    data = yaml.safe_load(yaml.safe_dump(GOOD))
    for k, v in edits:
        _put(data, k, v)
    try:
        text = yaml.safe_dump(data)
    except yaml.YAMLError:
        return
    path = write(tmp_path, text, "prop.yaml")
    try:
        load_suite(path)
    except HarnessError as err:
        assert str(err).startswith(str(path)) and "\n" not in str(err)


def test_dry_run_prints_cells_and_budgets(tmp_path, capsys):
    from harness.cli import main

    path = write(tmp_path, textwrap.dedent(SUITE_TEXT))
    assert main(["run", str(path), "--dry-run", "--runs-dir", str(tmp_path / "runs")]) == 0
    out = capsys.readouterr().out
    assert "2 cells" in out and "td3: pretrain 10, env_steps 20" in out
    assert "None" not in out and "memory no limit" in out  # unset limits read as what they mean
    assert not (tmp_path / "runs").exists()


def test_seeds_first_puts_include_cells_with_their_seed(tmp_path):
    """Matrix led by seed: an include rule's cell runs with its seed's cells, not after them all;
    a matrix led by another axis keeps include rules last."""
    include = [{"algorithm": "btd3", "seed": 15}, {"algorithm": "btd3", "seed": 0}]
    seeds_first = {**GOOD, "matrix": {"seed": [0, 15], "algorithm": ["td3"]}, "include": include}
    ids = [c.id for c in load_suite(write(tmp_path, seeds_first)).cells]
    assert ids == ["td3__seed0", "btd3__seed0", "td3__seed15", "btd3__seed15"]
    algo_first = {**seeds_first, "matrix": {"algorithm": ["td3"], "seed": [0, 15]}}
    ids = [c.id for c in load_suite(write(tmp_path, algo_first, "b.yaml")).cells]
    assert ids == ["td3__seed0", "td3__seed15", "btd3__seed15", "btd3__seed0"]


def test_numbers_in_exponent_form_read_as_numbers(tmp_path):
    # YAML 1.1 (PyYAML) reads 3e-4 and 1e4 as text: a learning rate so written was refused
    text = "name: t\nbase:\n  learner: {pi_lr: 3e-4}\n  budget: {env_steps: 1e4}\nmatrix:\n"
    suite = load_suite(write(tmp_path, text + "  seed: [0]\n"))
    cfg = suite.cells[0].config
    assert cfg.learner["pi_lr"] == 3e-4 and cfg.budget.env_steps == 10_000


def test_a_key_given_twice_is_refused_with_its_line(tmp_path):
    path = write(tmp_path, "name: t\nmatrix:\n  seed: [0]\n  seed: [1]\n")
    with pytest.raises(HarnessError, match=r"suite.yaml:4: key 'seed' is given twice"):
        load_suite(path)


def test_a_suite_nested_too_deeply_is_one_line(tmp_path):
    path = write(tmp_path, "base: " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(HarnessError, match="nested too deeply") as err:
        load_suite(path)
    assert "\n" not in str(err.value)
