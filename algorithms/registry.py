"""Learners by name: what `algorithm:` in a config selects. A learner is a config dataclass, the
preset (a config delta) and a class behind the Agent protocol; adding one is a line here and a
file beside td3.py, with no change to the training loop."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from algorithms.agent import Agent
from algorithms.bc import BC, BCConfig
from algorithms.calql import CQL, CQLConfig
from algorithms.calql import PRESETS as CQL_PRESETS
from algorithms.ibrl import IBRL, IBRLConfig
from algorithms.sac import PRESETS as SAC_PRESETS
from algorithms.sac import SAC, SACConfig
from algorithms.td3 import PRESETS, TD3, TD3Config


@dataclass(frozen=True)
class Learner:
    config: type
    """The learner's settings (a frozen dataclass with a docstring per field)."""
    make: Callable[..., Agent]
    """(config, obs_dim, act_dim, obs_mean, obs_std, box, seed=, device=) -> Agent."""
    preset: dict[str, Any] = field(default_factory=dict)
    """The algorithm's delta on the config's defaults."""


LEARNERS: dict[str, Learner] = {
    **{name: Learner(TD3Config, TD3, delta) for name, delta in PRESETS.items()},
    "bc": Learner(BCConfig, BC),
    **{name: Learner(SACConfig, SAC, delta) for name, delta in SAC_PRESETS.items()},
    "ibrl": Learner(IBRLConfig, IBRL),
    **{name: Learner(CQLConfig, CQL, delta) for name, delta in CQL_PRESETS.items()},
}


def learner_keys() -> dict[str, set[str]]:
    """algorithm -> the keys its `learner:` mapping may set."""
    from dataclasses import fields

    return {name: {f.name for f in fields(spec.config)} for name, spec in LEARNERS.items()}
