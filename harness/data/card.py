"""`harness demos card NAME|FILE`: a demonstration file's dataset card (harness/dataset_card.py),
its figures read from the file and, on request, its actions replayed on this install."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from harness.data.action_replay import replay_actions
from harness.data.catalogue import DATASET_NAMES
from harness.data.datasets import dataset_facts, load_demonstrations, read_obs_keys
from harness.data.demos import resolve_dataset
from harness.dataset_card import PUBLIC, card_rows, measured_bc, render
from harness.env.controller_differences import controller_differences
from harness.errors import HarnessError

# The fidelity suite's measured BC success per generated dataset (docs/datasets.md).
BC_EVIDENCE = Path(__file__).resolve().parents[2] / "results" / "dataset-fidelity" / "bc.json"


def dataset_card(
    spec: str,
    demos: int | None = None,
    seed: int = 0,
    like: str | None = None,
    replay: int = 0,
    engine: str = "fast",
) -> str:
    """The card's text. `like` names the public file a foreign file stands for (a generated
    file names its own); `replay` demos have their actions replayed (0: none)."""
    if like is not None and like not in PUBLIC:
        raise HarnessError(f"--like '{like}': not a public dataset; one of {', '.join(PUBLIC)}")
    path = resolve_dataset(spec, demos, seed, generate=False)
    keys = tuple(read_obs_keys(path))
    if not keys:
        raise HarnessError(f"{path}: its first demo has no obs group (not a robomimic dataset)")
    loaded = load_demonstrations(path, keys)
    facts = dataset_facts(loaded, path)
    name = like or facts.get("generator") or (spec if spec in DATASET_NAMES else None)
    public = PUBLIC.get(name) if name else None
    bc = measured_bc(BC_EVIDENCE, name, facts.get("generator_version")) if name else None
    replayed = asdict(replay_actions(path, replay, engine)) if replay else None
    version = facts.get("generator_version")
    made = f"generated {facts['generator']} v{version}" if facts.get("generator") else "a file"
    title = f"{path}  ({made}; {facts['env']})"
    if public is not None:
        title += f"\n  beside the public robomimic {name} (robomimic's docs and paper, Table 1)"
    rows = card_rows(facts, public, bc, replayed)
    differences = controller_differences(loaded.env_args)
    rows.append(
        (
            "controller",
            "; ".join(differences) if differences else "robosuite's default for its robot",
            "",
        )
    )
    return render(title, rows, public is not None)


def card_cli(args) -> int:
    print(
        dataset_card(args.file, args.demos, args.seed, args.like, args.replay, args.engine),
        flush=True,
    )
    return 0
