"""The Rerun panels and their layout: one place for the cells' recordings (harness/train/
recording.py writes /<panel>/<cell id>/<metric>) and `harness view` (reports/view.py lays a
whole suite out), so the two always agree on the entity paths.

A suite's layout has one tab per dataset: a panel compares the variants on one dataset (the
thesis' figures do), and Q scales differ between datasets. Legends are hidden: with one entry
per cell x metric they covered most of a panel at 15 cells; each line's colour is its
algorithm's (harness/palette.py) and hovering a line names its cell and metric.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

APP_ID = "o2o-harness"
# One scale per panel: a 0-1 rate never shares a y axis with an episode length.
PANELS: dict[str, tuple[str, ...]] = {
    "batch_q_minmax": ("q1_min", "q1_max", "q2_min", "q2_max"),  # Fig. 7-1
    "batch_q_mean": ("q1_mean", "q2_mean"),  # Fig. 7-2
    "random_q": (  # Fig. 7-3
        "rand_q1_min",
        "rand_q1_max",
        "rand_q2_min",
        "rand_q2_max",
        "rand_q1_mean",
        "rand_q2_mean",
    ),
    "test_return": ("eval_return",),  # Fig. 7-4
    "test_success": ("eval_success",),
    "test_length": ("eval_length",),
    "estimation_bias": ("bias_mean", "bias_std"),
    "losses": ("critic_loss", "actor_loss", "random_loss"),
    "td_target": ("target_min", "target_max"),
    "td_target_clipped": ("target_clip_frac",),
    "training_return": ("train_return",),
    "training_success": ("train_success",),
    "training_length": ("train_length",),
    "speed": ("env_steps_per_s",),
}
PANEL_OF = {m: p for p, ms in PANELS.items() for m in ms}
# One point per evaluation: marked as well as joined, so that a cell whose evaluations share one
# step still shows (bc makes no online updates: on the grad_step timeline all of its
# evaluations sit at its last pretraining step, a line of no length).
MARKED = frozenset({"test_return", "test_success", "test_length", "estimation_bias"})
TRAJECTORIES = "trajectories"
TITLES = {
    "batch_q_minmax": "Q min / max on replay batches (Fig. 7-1)",
    "batch_q_mean": "Q mean on replay batches (Fig. 7-2)",
    "random_q": "Q on random box pairs (Fig. 7-3)",
    "test_return": "Average test return (Fig. 7-4)",
    "test_success": "Test success rate",
    "test_length": "Test episode length",
    "estimation_bias": "Estimation bias Q - G on test episodes",
    "losses": "Losses",
    "td_target": "TD target range before clipping",
    "td_target_clipped": "Fraction of TD targets clipped (BTD3, UBTD3)",
    "training_return": "Training episode return",
    "training_success": "Training episode success",
    "training_length": "Training episode length",
    "speed": "Env steps per second",
}


def suite_recording_id(suite: str) -> str:
    """Cells of one suite share a recording id, so their files merge into one recording."""
    return f"{APP_ID}/{suite}"


def cell_contents(root: str, cells: Sequence[str]) -> list[str]:
    """The view query that takes exactly these cells' entities under /<root>/ (a cell id such
    as `ubtd3__k_state=2.0__seed0` is escaped as Rerun stores it)."""
    import rerun as rr

    return [f"+ /{root}/{rr.escape_entity_path_part(c)}/**" for c in cells]


ALL_CELLS = "all cells"


def blueprint(tabs: Mapping[str, Sequence[str]], all_cells: bool = False):
    """One tab per dataset (tab name -> its cells), each the thesis' panels in a grid with the
    test episodes' paths beside them; legends hidden, the first tab open. `all_cells` adds a
    last tab of every cell in the recording, those the tabs do not name included (a cell run by
    hand into a suite folder that a live viewer follows)."""
    import rerun.blueprint as rrb

    if not tabs or not all(tabs.values()):
        raise ValueError("a layout needs at least one tab, and every tab a cell")

    def page(name: str, cells: Sequence[str] | None):
        """cells None: everything under each panel's root."""

        def contents(root: str) -> str | list[str]:
            return "$origin/**" if cells is None else cell_contents(root, cells)

        return rrb.Horizontal(
            rrb.Grid(
                *(
                    rrb.TimeSeriesView(
                        origin=f"/{p}",
                        contents=contents(p),
                        name=TITLES[p],
                        plot_legend=rrb.PlotLegend(visible=False),
                    )
                    for p in PANELS
                )
            ),
            rrb.Spatial3DView(
                origin=f"/{TRAJECTORIES}",
                contents=contents(TRAJECTORIES),
                name="Test episodes: end-effector and object",
            ),
            column_shares=[3, 1],
            name=name,
        )

    pages = [page(name, cells) for name, cells in tabs.items()]
    if all_cells:
        pages.append(page(ALL_CELLS, None))
    return rrb.Blueprint(rrb.Tabs(*pages, active_tab=0), collapse_panels=True)
