"""`harness run SUITE.yaml --from results/<suite>`: a lost store restarted from the published
evidence reruns only what it lacks (harness/run/from_published.py)."""

import json

from test_publish import _files, fake_store

from harness import store
from harness.cli import main
from harness.run.from_published import read_published, take_published
from harness.run.suites import load_suite
from reports.publish import publish
from reports.report import write_report


def test_a_store_started_from_published_cells_reports_as_their_source(tmp_path, capsys):
    source = fake_store(tmp_path)
    out, cells, _ = publish(source, tmp_path / "results" / "pub")
    runs = tmp_path / "again"
    run = ["run", str(tmp_path / "pub.yaml"), "--runs-dir", str(runs), "--from", str(out)]
    assert main(run) == 0  # every cell taken as finished: nothing trains
    assert "took 6 cells, finished," in capsys.readouterr().err
    again = runs / "pub"
    for cell in cells:  # the metrics as the cell wrote them, every bit; the status its own
        assert (again / cell / store.METRICS).read_bytes() == (
            source / cell / store.METRICS
        ).read_bytes()
        assert (again / cell / store.DATASET).read_bytes() == (
            source / cell / store.DATASET
        ).read_bytes()
        theirs, ours = (json.loads((d / cell / store.STATUS).read_text()) for d in (source, again))
        assert ours.pop("published_from") == str(out)
        assert ours == {k: v for k, v in theirs.items() if k not in ("pid", "runner_pid")}
    a = _files(write_report(source, tmp_path / "a"))
    b = _files(write_report(again, tmp_path / "b"))
    for name in ("cells.csv", "summary.csv", "pretrain.csv", "metrics.parquet"):
        assert a[name] == b[name], name
    assert main(run) == 0  # again: the cells are its own now, and nothing is taken twice
    assert "took 0 cells, finished," in capsys.readouterr().err


def test_only_cells_with_equal_configs_and_nothing_of_their_own_are_taken(tmp_path, capsys):
    out, _, _ = publish(fake_store(tmp_path / "a", k=2.0), tmp_path / "results" / "pub")
    mine = fake_store(tmp_path / "b", k=3.0)  # ubtd3 differs in k_state; td3 cells do not
    suite = load_suite(tmp_path / "b" / "pub.yaml")
    target = tmp_path / "runs" / "pub"
    own = target / "td3__seed0"
    own.mkdir(parents=True)
    store.write_status(own, status="interrupted", env_step=30)
    (own / store.METRICS).write_text("phase,grad_step,env_step,episode,metric,value\n")
    taken = take_published(suite, target, out, read_published(out), {c.id for c in suite.cells})
    assert taken == 2  # td3 seeds 1 and 2
    err = capsys.readouterr().err
    assert "3 cells published differ" in err and "ubtd3__seed0 (learner.k_state)" in err
    assert store.read_status(own) == {"status": "interrupted", "env_step": 30}
    assert store.read_status(target / "td3__seed1")["status"] == "done"
    assert not (target / "ubtd3__seed0" / store.METRICS).exists()
    assert store.read_status(target / "ubtd3__seed0")["status"] == "pending"
    assert mine.is_dir()


def test_from_a_folder_that_is_not_published_is_one_line_and_writes_nothing(tmp_path, capsys):
    source = fake_store(tmp_path)
    runs = tmp_path / "again"
    run = ["run", str(tmp_path / "pub.yaml"), "--runs-dir", str(runs), "--from", str(source)]
    assert main(run) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a published store" in err
    assert not runs.exists()
