"""Weight-scheduling controllers: hand-tuned (action 0), a constant vector, or an SB3 policy.

Every controller maps an observation to an action of the environment (log-weight
adjustments, DESIGN.md section 6), so every tool treats them alike.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from nmpc.exceptions import ConfigError

#: The shipped learned policy (``--controller learned``).
SHIPPED_POLICY = Path(__file__).resolve().parent.parent / "policies" / "learned" / "policy.zip"
SHIPPED_CONSTANT = Path(__file__).resolve().parent.parent / "policies" / "best_constant" / "constant.json"


class Controller(Protocol):
    name: str

    def act(self, obs: np.ndarray) -> np.ndarray: ...


@dataclass
class ConstantController:
    """A fixed action: zeros is the hand-tuned Table II controller."""

    action: np.ndarray
    name: str = "hand-tuned"

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.action

    def save(self, path: str | Path, **meta) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"kind": "constant", "name": self.name, "action": self.action.tolist(), **meta},
                                   indent=2))
        return path


class PolicyController:
    """A Stable-Baselines3 policy, acting deterministically."""

    def __init__(self, path: str | Path, name: str | None = None) -> None:
        path = Path(path)
        algo = _algorithm_of(path)
        self.model = algo.load(str(path), device="cpu")
        self.name = name or str(path)

    def act(self, obs: np.ndarray) -> np.ndarray:
        action, _ = self.model.predict(obs, deterministic=True)
        return action


def _algorithm_of(path: Path):
    from stable_baselines3 import PPO, SAC

    meta = path.with_name("algorithm.txt")
    name = meta.read_text().strip() if meta.exists() else "ppo"
    algos = {"ppo": PPO, "sac": SAC}
    if name not in algos:
        raise ConfigError(f"{meta}: algorithm {name!r} is not one of {sorted(algos)}")
    return algos[name]


def load_controller(spec: str, action_dim: int) -> Controller:
    """``hand-tuned``, ``best-constant`` (shipped), ``learned`` (shipped), a constant .json or a policy .zip."""
    if spec == "hand-tuned":
        return ConstantController(np.zeros(action_dim, np.float32), "hand-tuned")
    if spec == "best-constant":
        spec = str(SHIPPED_CONSTANT)
    if spec == "learned":
        spec = str(SHIPPED_POLICY)
    path = Path(spec)
    if path.suffix == ".json":
        if not path.exists():
            raise ConfigError(f"controller file {path} does not exist (train it: python -m tuning.best_constant)")
        data = json.loads(path.read_text())
        action = np.asarray(data["action"], np.float32)
        if action.shape != (action_dim,):
            raise ConfigError(f"{path}: action of shape {action.shape}, the environment expects ({action_dim},)")
        return ConstantController(action, data.get("name", "best-constant"))
    if path.suffix == ".zip":
        if not path.exists():
            raise ConfigError(f"policy {path} does not exist")
        return PolicyController(path, "learned" if path == SHIPPED_POLICY else str(path))
    raise ConfigError(f"--controller {spec!r}: expected hand-tuned, best-constant, learned, a .json or a .zip")
