"""`harness view`'s layout as a viewer gets it: the merged file of a small fake suite (cells
recorded with CellRecorder, no training) read back, blueprint and all. One tab per dataset,
legends hidden, every cell's entities under its own dataset's tab and no other."""

import json
import re

import pytest
import yaml

from harness import store
from harness.panels import ALL_CELLS, PANELS, blueprint
from harness.train.recording import CellRecorder

PUBLIC = "/data/robomimic/lift/mh/low_dim_v15.hdf5"  # a file: the report labels it lift:...
CELLS = {  # cell -> (algorithm, dataset), in the suite's order
    "td3__lift-ph__seed0": ("td3", "lift-ph"),
    "ubtd3__k_state=2.0__lift-ph__seed0": ("ubtd3", "lift-ph"),  # '=' is escaped by Rerun
    "bc__can-mg__seed0": ("bc", "can-mg"),
    "td3__low_dim_v15__seed0": ("td3", PUBLIC),
    "btd3__can-mg__seed0": ("btd3", "can-mg"),  # in the manifest, not started: no folder yet
}
TABS = {
    "lift-ph": ["td3__lift-ph__seed0", "ubtd3__k_state=2.0__lift-ph__seed0"],
    "can-mg": ["bc__can-mg__seed0", "btd3__can-mg__seed0"],
    "lift:low_dim_v15": ["td3__low_dim_v15__seed0"],
}


def config(algorithm: str, dataset: str) -> dict:
    return {"algorithm": algorithm, "dataset": dataset, "seed": 0, "task": {"name": "lift"}}


@pytest.fixture
def fake_suite(tmp_path):
    suite = tmp_path / "runs" / "fake"
    suite.mkdir(parents=True)
    manifest = {
        "cells": {c: {"config": config(a, d)} for c, (a, d) in CELLS.items()},
        "cell_order": list(CELLS),
    }
    (suite / store.MANIFEST).write_text(json.dumps(manifest))
    for cell, (algorithm, dataset) in list(CELLS.items())[:-1]:
        d = suite / cell
        d.mkdir()
        (d / store.CONFIG).write_text(yaml.safe_dump(config(algorithm, dataset)))
        rec = CellRecorder(d, algorithm, dataset)
        for step in range(3):
            rec.log("pretrain", step, 0, {"q1_max": 0.1 * step, "eval_success": 0.5})
        path = {"eef_pos": [(0, 0, 0), (0, 0, 0.1)], "object_pos": [(0, 0, 0), (0, 0, 0.05)]}
        rec.trajectories(3, 0, [path], [True])
        rec.close()
    return suite


def read_layouts(path) -> list[dict[str, dict]]:
    """Each blueprint in the file: entity path -> {component: value}."""
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    out = []
    for entry in reader.blueprints():
        entities: dict[str, dict] = {}
        for chunk in reader.stream(store=entry):
            rb = chunk.to_record_batch()
            row = entities.setdefault(chunk.entity_path, {})
            for name in rb.schema.names:
                if ":" in name:
                    value = rb.column(name).to_pylist()[-1]  # the last row's batch
                    many = name.endswith((":contents", ":query"))
                    row[name.split(":")[1]] = value if many or not value else value[0]
        out.append(entities)
    return out


def tabs_of(layout: dict[str, dict]) -> dict[str, list[dict]]:
    """Tab name -> the views under it (each with its class, origin, query and legend)."""
    root = layout["/viewport"]["root_container"]
    top = layout[f"/container/{_uuid(root)}"]
    assert top["container_kind"] == 1, "the root is a Tabs container"

    def views(ref: str) -> list[dict]:
        kind, uid = ref.split("/")
        if kind == "view":
            view = dict(layout[f"/view/{uid}"])
            view["query"] = layout.get(f"/view/{uid}/ViewContents", {}).get("query")
            view["legend"] = layout.get(f"/view/{uid}/PlotLegend", {}).get("visible")
            return [view]
        return [v for child in layout[f"/container/{uid}"]["contents"] for v in views(child)]

    return {
        layout[f"/container/{ref.split('/')[1]}"]["display_name"]: views(ref)
        for ref in top["contents"]
    }


def _uuid(raw) -> str:
    import uuid

    return str(uuid.UUID(bytes=bytes(raw))) if not isinstance(raw, str) else raw


def cells_in(query: list[str], root: str) -> set[str]:
    """The cells a view's query takes, unescaped."""
    found = set()
    for line in query:
        m = re.fullmatch(rf"\+ /{root}/(.+)/\*\*", line)
        assert m, line
        found.add(re.sub(r"\\(.)", r"\1", m.group(1)))
    return found


def test_merged_view_has_one_tab_per_dataset_legends_hidden(fake_suite, tmp_path):
    from test_reports import read_recording

    from harness.cli import main

    out = tmp_path / "fake.rrd"
    assert main(["view", str(fake_suite), "--save", str(out)]) == 0
    layouts = read_layouts(out)
    assert len(layouts) == 1, "the cells' own layouts are dropped, the suite's is the one left"
    tabs = tabs_of(layouts[0])
    assert list(tabs) == [*TABS, ALL_CELLS]  # the suite's order, report labels, then all cells
    for name, cells in TABS.items():
        series = [v for v in tabs[name] if v["class_identifier"] == "TimeSeries"]
        assert sorted(v["space_origin"] for v in series) == sorted(f"/{p}" for p in PANELS)
        assert all(v["legend"] is False for v in series), name
        for v in tabs[name]:
            assert cells_in(v["query"], v["space_origin"].strip("/")) == set(cells), (name, v)
    assert all(v["query"] == ["$origin/**"] for v in tabs[ALL_CELLS])
    # The data is all there, under the paths the cells wrote; evaluations marked as points too.
    entities = {p.replace("\\", "") for p in read_recording(out)}
    styles = static_archetypes(out)
    for cell in list(CELLS)[:-1]:
        assert f"/batch_q_minmax/{cell}/q1_max" in entities
        assert f"/test_success/{cell}/eval_success" in entities
        assert styles[f"/test_success/{cell}/eval_success"] == {"SeriesLines", "SeriesPoints"}
        assert styles[f"/batch_q_minmax/{cell}/q1_max"] == {"SeriesLines"}


def static_archetypes(path) -> dict[str, set[str]]:
    """Entity (unescaped) -> the archetypes logged on it as static (the series' styles)."""
    from rerun.chunk import RrdReader

    out: dict[str, set[str]] = {}
    for chunk in RrdReader(path).stream():
        if chunk.is_static:
            names = chunk.to_record_batch().schema.names
            out.setdefault(chunk.entity_path.replace("\\", ""), set()).update(
                n.split(":")[0] for n in names if ":" in n
            )
    return out


def test_a_cells_own_file_opens_on_its_dataset(fake_suite):
    (layout,) = read_layouts(fake_suite / "td3__low_dim_v15__seed0" / store.RECORDING)
    tabs = tabs_of(layout)
    assert list(tabs) == ["low_dim_v15"]
    assert all(
        cells_in(v["query"], v["space_origin"].strip("/")) == {"td3__low_dim_v15__seed0"}
        for v in tabs["low_dim_v15"]
    )


def test_the_layout_takes_only_cells():
    with pytest.raises(ValueError, match="every tab a cell"):
        blueprint({"lift-ph": []})
