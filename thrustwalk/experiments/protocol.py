"""The experiment protocols of configs/experiments/*.yaml, as frozen typed structs.

Loaded with the stack's own loader (includes, ``--set``-style overrides, errors that name the
file and field), so an experiment is data, and the eval commands only choose which one to run.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Literal, TypeVar

import msgspec

from shared.config import CONFIGS_DIR
from shared.config.base import Config
from shared.config.loader import load
from shared.config.sim import DomainConfig

Controller = Literal["none", "nominal", "crd"]
CONTROLLERS: tuple[Controller, ...] = ("none", "nominal", "crd")
Direction = Literal["+y", "-y", "+x", "-x"]
Positive = Annotated[float, msgspec.Meta(gt=0.0)]
NonNegative = Annotated[float, msgspec.Meta(ge=0.0)]
Seeds = tuple[Annotated[int, msgspec.Meta(ge=0)], ...]

T = TypeVar("T")


class PushCase(Config, frozen=True, kw_only=True):
    """E2: one force and direction, a few seeds."""

    force_n: Positive = 15.0
    direction: Direction = "+y"
    seeds: Seeds = (0,)


class SweepGrid(Config, frozen=True, kw_only=True):
    """The sweep: every force x direction x seed, for every controller."""

    forces_n: tuple[Positive, ...] = (5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0)
    directions: tuple[Direction, ...] = ("+y", "-y", "+x", "-x")
    seeds: Seeds = (0, 1, 2, 3, 4)


class PushProtocol(Config, frozen=True, kw_only=True):
    """configs/experiments/push.yaml: what a push trial is (see that file for why)."""

    scenario: str = "push"
    onset_s: NonNegative = 2.0
    duration_s: Positive = 0.5
    window_s: Positive = 3.0
    phases: Annotated[int, msgspec.Meta(ge=1)] = 5
    controllers: tuple[Controller, ...] = ("none", "nominal", "crd")
    e2: PushCase = PushCase()
    sweep: SweepGrid = SweepGrid()


class GaitProtocol(Config, frozen=True, kw_only=True):
    """E3/E4: closed-loop episodes of one stock scenario."""

    scenario: str
    controllers: tuple[Controller, ...] = ("none", "nominal", "crd")
    seeds: Seeds = (0,)
    duration_s: Positive | None = None  # None: the scenario's own


class GaitsProtocol(Config, frozen=True, kw_only=True):
    """configs/experiments/gaits.yaml."""

    cat: GaitProtocol = GaitProtocol(scenario="cat")
    trot: GaitProtocol = GaitProtocol(scenario="trot")


class TransferProtocol(Config, frozen=True, kw_only=True):
    """configs/experiments/transfer.yaml: the E5 procedure on the hardware stand-in domain."""

    domain: DomainConfig
    base_model: str | None = None  # None: crd.checkpoint
    train_episodes: Annotated[int, msgspec.Meta(ge=3)] = 24
    train_seed: Annotated[int, msgspec.Meta(ge=0)] = 500
    heldout_episodes: Annotated[int, msgspec.Meta(ge=1)] = 6
    heldout_seed: Annotated[int, msgspec.Meta(ge=0)] = 600
    train_overrides: tuple[str, ...] = ()
    closed_loop: GaitProtocol = GaitProtocol(scenario="cat")


def load_protocol(
    cls: type[T], name: str, overrides: tuple[str, ...] = (), configs_dir: Path = CONFIGS_DIR
) -> T:
    """``configs_dir/experiments/<name>.yaml`` as ``cls`` (overrides are ``a.b=YAML``)."""
    return load(cls, configs_dir, f"experiments/{name}.yaml", list(overrides))


def domain_overrides(domain: DomainConfig) -> tuple[str, ...]:
    """``--set`` overrides for the fields of ``domain`` that differ from the nominal robot's.

    Only those: a field left at its default (e.g. ``init_xy_offset_m``) stays free for
    ``thrustwalk collect`` to randomise.
    """
    fields, nominal = msgspec.to_builtins(domain), msgspec.to_builtins(DomainConfig())
    return tuple(
        f"sim.domain.{k}={json.dumps(v)}" for k, v in fields.items() if v != nominal.get(k)
    )
