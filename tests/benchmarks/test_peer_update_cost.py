"""What one gradient update costs for each peer learner beside TD3 (`make bench`; never part of
`make test`): td3, sac, cql and calql at batch 100 and 256, one thread, obs 19, act 7, MLPs
256x256, each learner's own defaults otherwise (cql/calql: 10 actions per source, max backup),
and the CPU variant suites/peers-lift-mg.yaml runs (calql with 4 actions per source, batch 100).
Rounds alternate between the learners so a busy machine slows them alike (test_speed.paired)."""

from __future__ import annotations

import pytest
import torch
from test_speed import paired, random_buffer, report

pytestmark = pytest.mark.benchmark
OBS, ACT, UPDATES, ROUNDS = 19, 7, 10, 7


def _learner(name: str, batch: int, box, **overrides):
    from algorithms.registry import LEARNERS

    spec = LEARNERS[name]
    cfg = spec.config(**{**spec.preset, "batch_size": batch, "hidden": (256, 256), **overrides})
    return spec.make(cfg, OBS, ACT, None, None, box, seed=0)


@pytest.mark.parametrize("batch", [100, 256])
def test_peer_update_cost(benchmark, batch):
    torch.set_num_threads(1)
    buf = random_buffer(OBS, ACT)
    g = torch.Generator().manual_seed(0)

    def run(name: str, **overrides):
        agent = _learner(name, batch, buf.box(), **overrides)
        mc = agent.needs_mc_return  # random returns: the floor is exercised

        def sample():
            b = buf.sample(batch)
            return b._replace(mc_return=torch.rand(batch, generator=g)) if mc else b

        def updates():
            for _ in range(UPDATES):
                agent.update(sample())

        updates()  # warm: allocator, first-call dispatch
        return updates

    fns = {name: run(name) for name in ("td3", "sac", "cql", "calql")}
    fns["calql[n_actions=4]"] = run("calql", n_actions=4)  # the peers suite's CPU variant at 100
    med = paired(fns, rounds=ROUNDS)
    benchmark.pedantic(fns["calql"], rounds=1)
    ms = {k: 1000 * v / UPDATES for k, v in med.items()}
    report(
        f"ms per update, batch {batch}, 1 thread, fp32 CPU, MLP 256x256, obs {OBS}, act {ACT} "
        f"(median of {ROUNDS} rounds x {UPDATES} updates)",
        [f"{k:18s} {v:8.2f} ms/update  ({v / ms['td3']:.1f}x td3)" for k, v in ms.items()],
    )


# name -> (algorithm, overrides): each at its own defaults (network, batch, ensemble), and the
# cheaper variants a CPU suite runs.
PER_STEP = {
    "td3": ("td3", {}),
    "sac": ("sac", {}),
    "rlpd": ("rlpd", {}),
    "rlpd[updates_per_step=1,policy_delay=1]": ("rlpd", {"updates_per_step": 1, "policy_delay": 1}),
    "ibrl": ("ibrl", {}),
    "ibrl[hidden=256x2,bc_hidden=256x2]": (
        "ibrl",
        {"hidden": (256, 256), "bc_hidden": (256, 256)},
    ),
}


def test_learning_cost_per_env_step(benchmark):
    """ms of gradient steps per online env step: ms per update at the learner's own defaults x
    its updates_per_step (rlpd 20, ibrl 2.5), 20 updates a round so rlpd's one actor step per
    20 and ibrl's per 5 are in it."""
    from algorithms.registry import LEARNERS

    torch.set_num_threads(1)
    buf, n = random_buffer(OBS, ACT), 20

    def run(algorithm: str, overrides: dict):
        spec = LEARNERS[algorithm]
        cfg = spec.config(**{**spec.preset, **overrides})
        agent = spec.make(cfg, OBS, ACT, None, None, buf.box(), seed=0)

        def updates():
            for _ in range(n):
                agent.update(buf.sample(agent.batch_size, demo_fraction=agent.demo_fraction))

        updates()
        return updates, getattr(cfg, "updates_per_step", None) or 1

    built = {name: run(*spec) for name, spec in PER_STEP.items()}
    med = paired({k: v[0] for k, v in built.items()}, rounds=5)
    benchmark.pedantic(built["td3"][0], rounds=1)
    rows = []
    for name, seconds in med.items():
        per_update, u = 1000 * seconds / n, built[name][1]
        rows.append(
            f"{name:40s} {per_update:8.2f} ms/update x {u:4g} = {per_update * u:8.2f} ms/env step"
        )
    report(
        f"learning cost per online env step, 1 thread, fp32 CPU, obs {OBS}, act {ACT} "
        f"(median of 5 rounds x {n} updates)",
        rows,
    )
