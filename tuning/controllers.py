"""Weight-scheduling controllers: hand-tuned (action 0), a constant vector, or an SB3 policy.

Every controller maps an observation to an action of the environment (log-weight
adjustments, docs/envs.md), so every tool treats them alike.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path
from typing import Protocol

import gymnasium as gym
import numpy as np

from nmpc.exceptions import ConfigError

#: Shipped controllers (package data): ``tuning/policies/<env>/learned/policy.zip`` and
#: ``tuning/policies/<env>/best_constant/constant.json`` (``<env>`` is the id without its
#: namespace, e.g. ``IPFPush-v0``).
POLICY_ROOT = Path(str(files("tuning") / "policies"))


def shipped(env_id: str, kind: str) -> Path:
    """Path of the shipped ``learned`` policy or ``best-constant`` vector for an environment."""
    name = env_id.split(":")[-1].split("/")[-1]
    if kind == "learned":
        return POLICY_ROOT / name / "learned" / "policy.zip"
    return POLICY_ROOT / name / "best_constant" / "constant.json"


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


@dataclass
class PushWindowController:
    """An oracle for headroom studies (:mod:`tuning.push_headroom`), not a deployable controller:
    ``base`` except for ``window`` seconds after each push's onset, where it acts ``recovery``. It
    knows the onsets from the env's ``info["pushes"]``, which a robot does not sense, so it bounds
    what a scheduler that detects pushes at once could reach among two-mode schedules.
    ``recovery`` of shape (2, n) is one action for sagittal pushes (``|f_x| >= |f_y|``), one for
    lateral ones; with two windows open, the later push's."""

    base: np.ndarray
    recovery: np.ndarray
    window: float
    period: float  # the env's replan_period: an action holds this long, s
    name: str = "push-window"

    def __post_init__(self) -> None:
        self._pushes: list[tuple[float, bool]] = []  # (onset, lateral)
        self._time = 0.0

    def see(self, info: dict) -> None:
        if "pushes" in info:
            self._pushes = sorted((float(p["time"]), abs(p["force"][1]) > abs(p["force"][0])) for p in info["pushes"])
        self._time = float(info.get("time", 0.0))

    def act(self, obs: np.ndarray) -> np.ndarray:
        # the action holds for one control period from now: recovery if that overlaps a window
        t, dt = self._time, self.period
        active = [lateral for t0, lateral in self._pushes if t0 - dt < t < t0 + self.window]
        if not active:
            return self.base
        return self.recovery[int(active[-1])] if self.recovery.ndim == 2 else self.recovery

    def save(self, path: str | Path, **meta) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"kind": "push-window", "name": self.name, "base": self.base.tolist(),
                                    "recovery": self.recovery.tolist(), "window": self.window,
                                    "period": self.period, **meta}, indent=2))
        return path


class OffsetAction(gym.ActionWrapper):
    """Residual scheduling: the environment receives ``clip(offset + a, -1, 1)``."""

    def __init__(self, env: gym.Env, offset) -> None:
        super().__init__(env)
        self.offset = np.asarray(offset, np.float32)

    def action(self, action):
        return np.clip(self.offset + np.asarray(action, np.float32), -1.0, 1.0)


class PolicyController:
    """A Stable-Baselines3 policy, acting deterministically (plus its residual offset, if any)."""

    def __init__(self, path: str | Path, name: str | None = None) -> None:
        path = Path(path)
        algo = _algorithm_of(path)
        one_torch_thread()
        self.model = algo.load(str(path), device="cpu")
        self.name = name or str(path)
        offset_file = path.with_name("offset.json")
        self.offset = np.asarray(json.loads(offset_file.read_text())["offset"], np.float32) if offset_file.exists() else None

    def act(self, obs: np.ndarray) -> np.ndarray:
        action, _ = self.model.predict(obs, deterministic=True)
        if self.offset is not None:
            action = np.clip(self.offset + action, -1.0, 1.0)
        return action


def one_torch_thread() -> None:
    """One torch thread per process: the policies are small MLPs, and torch's default of one
    OpenMP thread per core spins between calls, taking the cores from the simulations running
    beside it (docs/tuning.md)."""
    import torch

    torch.set_num_threads(1)


def _algorithm_of(path: Path):
    from stable_baselines3 import PPO, SAC

    meta = path.with_name("algorithm.txt")
    name = meta.read_text().strip() if meta.exists() else "ppo"
    algos = {"ppo": PPO, "sac": SAC}
    if name not in algos:
        raise ConfigError(f"{meta}: algorithm {name!r} is not one of {sorted(algos)}")
    return algos[name]


#: Environment kwargs that are part of a controller (they set its action and observation spaces or
#: the NMPC it schedules), unlike the training distribution (pushes, rewards, episode length): a
#: trained controller is evaluated with the ones it was trained with.
CONTROLLER_ENV_KWARGS = ("nmpc", "adjust_timing", "timing_log_range", "adjusted_weights", "log_range")


def split_spec(spec: str) -> tuple[str, dict]:
    """``NAME[@KEY=VALUE[,KEY=VALUE...]]`` -> (NAME, env kwargs); values are JSON when they parse,
    strings otherwise, e.g. ``hand-tuned@nmpc=finite_feet_timing``."""
    name, _, rest = spec.partition("@")
    kwargs = {}
    for item in filter(None, rest.split(",")):
        key, eq, value = item.partition("=")
        if not eq or key not in CONTROLLER_ENV_KWARGS:
            raise ConfigError(f"--controller {spec!r}: {item!r} must be KEY=VALUE with KEY one of "
                              f"{list(CONTROLLER_ENV_KWARGS)}")
        try:
            kwargs[key] = json.loads(value)
        except json.JSONDecodeError:
            kwargs[key] = value
    return name, kwargs


def controller_env_kwargs(spec: str, env_id: str) -> dict:
    """The environment kwargs a controller needs: those of its training run (a policy's
    ``config.yaml``, a constant's ``env_kwargs``; only :data:`CONTROLLER_ENV_KWARGS`), then the
    ones given after ``@`` in the spec."""
    import yaml

    name, extra = split_spec(spec)
    path = _path_of(name, env_id)
    trained: dict = {}
    if path.suffix == ".zip" and path.with_name("config.yaml").exists():
        trained = (yaml.safe_load(path.with_name("config.yaml").read_text()) or {}).get("env_kwargs", {})
    elif path.suffix == ".json" and path.exists():
        trained = json.loads(path.read_text()).get("env_kwargs", {})
    # what the registered env already sets (its kwargs, then the kwarg defaults) is not repeated
    from ipf_env.envs.config import PushEnvConfig

    spec_kwargs = gym.spec(env_id).kwargs if env_id in gym.registry else {}
    default = {k: spec_kwargs.get(k, PushEnvConfig.model_fields[k].default) for k in CONTROLLER_ENV_KWARGS}
    return {**{k: v for k, v in trained.items() if k in CONTROLLER_ENV_KWARGS and v != default[k]}, **extra}


def merge_controller_kwargs(kwargs: dict, spec: str, env_id: str) -> dict:
    """``kwargs`` with the env kwargs the controller needs (:func:`controller_env_kwargs`) added; a
    different value given for one of them is an error."""
    need = controller_env_kwargs(spec, env_id)
    clash = {k: (kwargs[k], v) for k, v in need.items() if k in kwargs and kwargs[k] != v}
    if clash:
        raise ConfigError(f"controller {spec!r} needs env kwargs {need}; --env-kwargs sets "
                          + ", ".join(f"{k} = {a!r} (needs {b!r})" for k, (a, b) in clash.items()))
    return {**kwargs, **need}


def _path_of(name: str, env_id: str) -> Path:
    """The file of a controller: the shipped one for ``best-constant`` / ``learned``, else ``name``."""
    return shipped(env_id, name) if name in ("best-constant", "learned") else Path(name)


def load_controller(spec: str, action_dim: int, env_id: str = "ipf_env/IPFPush-v0") -> Controller:
    """``hand-tuned``, ``best-constant`` or ``learned`` (shipped for ``env_id``), a constant .json or a
    policy .zip; an ``@KEY=VALUE`` suffix (env kwargs, :func:`split_spec`) is not part of the controller."""
    spec = split_spec(spec)[0]
    if spec == "hand-tuned":
        return ConstantController(np.zeros(action_dim, np.float32), "hand-tuned")
    named = spec in ("best-constant", "learned")
    path = _path_of(spec, env_id)
    if named and not path.exists():
        raise ConfigError(f"--controller {spec}: nothing shipped for {env_id} at {path}")
    if path.suffix == ".json":
        if not path.exists():
            raise ConfigError(f"controller file {path} does not exist (train it: python -m tuning.best_constant)")
        data = json.loads(path.read_text())
        if data.get("kind") == "push-window":
            parts = {k: np.asarray(data[k], np.float32) for k in ("base", "recovery")}
            allowed = {"base": [(action_dim,)], "recovery": [(action_dim,), (2, action_dim)]}
            bad = {k: v.shape for k, v in parts.items() if v.shape not in allowed[k]}
            if bad:
                raise ConfigError(f"{path}: shapes {bad}; allowed {allowed}")
            return PushWindowController(parts["base"], parts["recovery"], float(data["window"]),
                                        float(data["period"]), data.get("name", str(path)))
        action = np.asarray(data["action"], np.float32)
        if action.shape != (action_dim,):
            raise ConfigError(f"{path}: action of shape {action.shape}, the environment expects ({action_dim},)")
        return ConstantController(action, spec if named else data.get("name", str(path)))
    if path.suffix == ".zip":
        if not path.exists():
            raise ConfigError(f"policy {path} does not exist")
        return PolicyController(path, spec if named else str(path))
    raise ConfigError(f"--controller {spec!r}: expected hand-tuned, best-constant, learned, a .json or a .zip")
