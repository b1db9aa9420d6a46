"""Typed training configuration (shipped: ``configs/tuning/*.yaml``); errors name the field."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field

from nmpc.config import resolve_config_path, validate

#: Folder of the shipped training configs (``configs/tuning``; package data ``tuning.configs``).
CONFIG_DIR = Path(str(files("tuning.configs")))


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class EvalConfig(_Frozen):
    n_episodes: int = Field(16, ge=1, description="episodes per evaluation")
    freq: int = Field(8192, ge=1, description="evaluate every this many environment steps (all envs)")
    seed: int = Field(100_000, description="seed of the held-out evaluation pushes (never used in training)")


class PPOConfig(_Frozen):
    n_steps: int = Field(1024, ge=8, description="rollout steps per environment")
    batch_size: int = Field(256, ge=8)
    n_epochs: int = Field(10, ge=1)
    learning_rate: float = Field(3e-4, gt=0.0)
    gamma: float = Field(0.99, gt=0.0, le=1.0)
    gae_lambda: float = Field(0.95, gt=0.0, le=1.0)
    clip_range: float = Field(0.2, gt=0.0)
    ent_coef: float = Field(0.0, ge=0.0)
    log_std_init: float = Field(-1.0, description="initial log std of the Gaussian policy")


class SACConfig(_Frozen):
    learning_rate: float = Field(3e-4, gt=0.0)
    buffer_size: int = Field(200_000, ge=1000)
    batch_size: int = Field(256, ge=8)
    gamma: float = Field(0.99, gt=0.0, le=1.0)
    learning_starts: int = Field(2000, ge=0)
    train_freq: int = Field(1, ge=1)


class TrainConfig(_Frozen):
    """One training run."""

    name: str = Field("ppo", description="run name")
    algorithm: Literal["ppo", "sac"] = Field("ppo")
    env: str = Field("ipf_env/IPFPush-v0", description="registered environment id")
    env_kwargs: dict[str, Any] = Field(default_factory=dict, description="environment kwargs (validated by the env)")
    n_envs: int = Field(2, ge=1, le=64, description="parallel environments (SubprocVecEnv when > 1)")
    total_timesteps: int = Field(200_000, ge=1)
    seed: int = Field(0, description="seeds the policy, the training envs and their pushes")
    net_arch: tuple[int, ...] = Field((64, 64), description="hidden layers of policy and value networks")
    action_offset: Literal["none", "best-constant"] | tuple[float, ...] = Field(
        "none", description="residual scheduling: env action = clip(offset + policy action); "
                            "'best-constant' uses the shipped best-constant vector of the env")
    checkpoint_freq: int = Field(8192, ge=1, description="checkpoint every this many environment steps (all envs)")
    init_policy: str | None = Field(
        None, description="fine-tuning: start from this saved policy's parameters (an SB3 .zip, or a folder holding "
                          "policy.zip, e.g. tuning/policies/ComanPush-v0/learned); same algorithm, net_arch and "
                          "action space; relative paths from the repository root")
    eval: EvalConfig = EvalConfig()
    ppo: PPOConfig = PPOConfig()
    sac: SACConfig = SACConfig()


def parse_train_config(data: dict, source: str = "<dict>") -> TrainConfig:
    return validate(TrainConfig, data, f"tuning config {source}")


def load_train_config(name_or_path: str | Path) -> TrainConfig:
    path = resolve_config_path(name_or_path, CONFIG_DIR, "tuning")
    return parse_train_config(yaml.safe_load(Path(path).read_text()), str(path))
