"""Train a weight-scheduling policy with Stable-Baselines3.

    python -m tuning.train --config ppo [--out runs/tuning/NAME] [--resume RUN_DIR]

PPO by default (SAC with ``algorithm: sac``), on ``n_envs`` parallel environments
(SubprocVecEnv, one process per core), seeded; TensorBoard logs in ``RUN/tb``; a progress
bar; ``EvalCallback`` on a fixed set of held-out push seeds (re-seeded before each evaluation;
best model in ``RUN/best_model.zip``);
``CheckpointCallback`` every ``checkpoint_freq`` steps in ``RUN/checkpoints``. The resolved
config is written to ``RUN/config.yaml``. ``init_policy`` starts from a saved policy (fine-tuning).
``--resume RUN`` continues a killed run from its
last checkpoint (with SAC, its replay buffer too), losing at most one checkpoint interval.
The final policy is ``RUN/policy.zip``.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import zipfile
from pathlib import Path

import yaml

from nmpc.exceptions import ConfigError

from .config import TrainConfig, load_train_config, parse_train_config
from .controllers import OffsetAction, one_torch_thread, shipped

CHECKPOINT = re.compile(r"rl_model_(\d+)_steps\.zip$")


def seeded_eval_callback(eval_env, seed: int, **kwargs):
    """An ``EvalCallback`` that re-seeds its environment before every evaluation, so that every
    evaluation sees the same held-out pushes and the best model is chosen on a fixed test set."""
    from stable_baselines3.common.callbacks import EvalCallback

    class SeededEvalCallback(EvalCallback):
        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.seed(seed)
            return super()._on_step()

    return SeededEvalCallback(eval_env, **kwargs)


def _atomic_write(path: Path, write) -> None:
    """Write through ``write(file)`` into a ``.part`` file, then into ``path`` by an atomic rename, so
    that a process killed mid-save leaves either the old file or the whole new one, never a torn one."""
    part = path.with_name(f".{path.name}.part")
    with open(part, "wb") as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(part, path)


def atomic_checkpoint_callback(save_freq: int, save_path: Path, save_replay_buffer: bool):
    """SB3's ``CheckpointCallback`` with atomic writes (the replay buffer first, then the model, whose
    presence marks the checkpoint complete)."""
    from stable_baselines3.common.callbacks import CheckpointCallback

    class AtomicCheckpointCallback(CheckpointCallback):
        def _on_step(self) -> bool:
            if self.n_calls % self.save_freq == 0:
                steps = self.num_timesteps
                if self.save_replay_buffer and getattr(self.model, "replay_buffer", None) is not None:
                    _atomic_write(save_path / f"rl_model_replay_buffer_{steps}_steps.pkl", self.model.save_replay_buffer)
                _atomic_write(save_path / f"rl_model_{steps}_steps.zip", self.model.save)
            return True

    save_path.mkdir(parents=True, exist_ok=True)
    return AtomicCheckpointCallback(save_freq, str(save_path), name_prefix="rl_model",
                                    save_replay_buffer=save_replay_buffer)


def _readable(path: Path) -> bool:
    try:
        with zipfile.ZipFile(path) as z:
            return "data" in z.namelist() and z.testzip() is None
    except Exception:  # BadZipFile, OSError, EOFError, zlib.error, ...: a torn file
        return False


def replay_buffer_path(checkpoint: Path) -> Path:
    return checkpoint.with_name(checkpoint.name.replace("rl_model_", "rl_model_replay_buffer_").replace(".zip", ".pkl"))


def latest_checkpoint(run_dir: Path, need_replay_buffer: bool = False) -> Path | None:
    """The newest complete checkpoint of the run; unreadable ones (a torn or truncated file, a full
    disk), or, with ``need_replay_buffer`` (SAC), ones whose replay buffer is missing
    or empty, are reported and skipped."""
    found = []
    for p in (run_dir / "checkpoints").glob("rl_model_*_steps.zip"):
        m = CHECKPOINT.search(p.name)
        if m:
            found.append((int(m.group(1)), p))
    for _, p in sorted(found, reverse=True):
        buffer = replay_buffer_path(p)
        if need_replay_buffer and not (buffer.exists() and buffer.stat().st_size > 0):
            print(f"warning: skipping checkpoint {p} (no replay buffer {buffer.name})", file=sys.stderr)
        elif p.stat().st_size > 0 and _readable(p):
            return p
        else:
            print(f"warning: skipping unreadable checkpoint {p}", file=sys.stderr)
    return None


def _algo(cfg: TrainConfig):
    from stable_baselines3 import PPO, SAC

    return PPO if cfg.algorithm == "ppo" else SAC


def resolve_offset(cfg: TrainConfig) -> list[float] | None:
    """The residual offset of the run (None: the policy's action is the env's action)."""
    if cfg.action_offset == "none":
        return None
    if cfg.action_offset == "best-constant":
        import json

        path = shipped(cfg.env, "best-constant")
        if not path.exists():
            raise ConfigError(f"action_offset = best-constant: no {path}; run python -m tuning.best_constant --env {cfg.env}")
        return json.loads(path.read_text())["action"]
    return list(cfg.action_offset)


def make_envs(cfg: TrainConfig, offset: list[float] | None = None):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    env_id = cfg.env if ":" in cfg.env else f"ipf_env:{cfg.env}"  # subprocesses must import ipf_env
    vec_cls = SubprocVecEnv if cfg.n_envs > 1 else DummyVecEnv
    wrap = dict(wrapper_class=OffsetAction, wrapper_kwargs={"offset": offset}) if offset is not None else {}
    venv = make_vec_env(env_id, n_envs=cfg.n_envs, seed=cfg.seed, env_kwargs=cfg.env_kwargs, vec_env_cls=vec_cls,
                        **wrap)
    eval_env = make_vec_env(env_id, n_envs=1, seed=cfg.eval.seed, env_kwargs=cfg.env_kwargs, vec_env_cls=vec_cls,
                            **wrap)
    return venv, eval_env


def make_model(cfg: TrainConfig, venv, run_dir: Path):
    algo = _algo(cfg)
    common = dict(seed=cfg.seed, tensorboard_log=str(run_dir / "tb"), device="cpu", verbose=0)
    if cfg.algorithm == "ppo":
        p = cfg.ppo
        return algo("MlpPolicy", venv, n_steps=p.n_steps, batch_size=p.batch_size, n_epochs=p.n_epochs,
                    learning_rate=p.learning_rate, gamma=p.gamma, gae_lambda=p.gae_lambda, clip_range=p.clip_range,
                    ent_coef=p.ent_coef,
                    policy_kwargs=dict(net_arch=list(cfg.net_arch), log_std_init=p.log_std_init), **common)
    s = cfg.sac
    return algo("MlpPolicy", venv, learning_rate=s.learning_rate, buffer_size=s.buffer_size, batch_size=s.batch_size,
                gamma=s.gamma, learning_starts=s.learning_starts, train_freq=s.train_freq,
                policy_kwargs=dict(net_arch=list(cfg.net_arch)), **common)


def init_policy_path(value: str) -> Path:
    """The .zip that ``init_policy`` names (a folder means its policy.zip); a ConfigError if absent."""
    path = Path(value)
    if not path.is_absolute() and not path.exists():
        path = Path(__file__).resolve().parent.parent / path
    if path.is_dir():
        path = path / "policy.zip"
    if not path.is_file():
        raise ConfigError(f"init_policy = {value!r}: no such policy file ({path})")
    return path


def load_init_policy(model, value: str) -> None:
    """Fine-tuning: the parameters of the saved policy ``value`` into ``model`` (SB3's
    ``set_parameters``, every tensor matched by name and shape)."""
    model.set_parameters(str(init_policy_path(value)), exact_match=True, device="cpu")


def train(cfg: TrainConfig, run_dir: Path, resume: bool = False, progress: bool = True):
    """Train (or resume) and return the model; everything is written under ``run_dir``."""
    from stable_baselines3.common.callbacks import CallbackList

    one_torch_thread()
    # and one BLAS/OpenMP thread in the env processes started below (they import NumPy afresh)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    run_dir.mkdir(parents=True, exist_ok=True)
    if not resume and list((run_dir / "checkpoints").glob("rl_model_*_steps.zip")):
        raise ConfigError(f"{run_dir} already holds checkpoints; pass --resume {run_dir} to continue it")
    checkpoint = latest_checkpoint(run_dir, need_replay_buffer=cfg.algorithm == "sac") if resume else None
    if cfg.init_policy and not resume:
        init_policy_path(cfg.init_policy)  # fail before any env starts
    (run_dir / "config.yaml").write_text(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False))
    (run_dir / "algorithm.txt").write_text(cfg.algorithm + "\n")
    offset = resolve_offset(cfg)
    if offset is not None:
        import json

        (run_dir / "offset.json").write_text(json.dumps({"offset": offset, "source": str(cfg.action_offset)}))
    venv, eval_env = make_envs(cfg, offset)
    try:
        if resume and checkpoint is not None:
            model = _algo(cfg).load(str(checkpoint), env=venv, device="cpu",
                                    tensorboard_log=str(run_dir / "tb"))
            if cfg.algorithm == "sac":
                model.load_replay_buffer(str(replay_buffer_path(checkpoint)))
            print(f"resuming {run_dir} from {checkpoint.name} ({model.num_timesteps} steps)")
        else:
            model = make_model(cfg, venv, run_dir)
            if cfg.init_policy:
                load_init_policy(model, cfg.init_policy)
                print(f"starting from the parameters of {cfg.init_policy}")
        per_env = lambda steps: max(steps // cfg.n_envs, 1)  # noqa: E731 (callbacks count vector steps)
        callbacks = CallbackList([
            atomic_checkpoint_callback(per_env(cfg.checkpoint_freq), run_dir / "checkpoints",
                                       save_replay_buffer=cfg.algorithm == "sac"),
            seeded_eval_callback(eval_env, cfg.eval.seed, n_eval_episodes=cfg.eval.n_episodes,
                                 eval_freq=per_env(cfg.eval.freq), best_model_save_path=str(run_dir),
                                 log_path=str(run_dir / "eval"), deterministic=True, verbose=0),
        ])
        remaining = cfg.total_timesteps - model.num_timesteps
        if remaining > 0:
            model.learn(remaining, callback=callbacks, reset_num_timesteps=not resume, progress_bar=progress,
                        tb_log_name="run")
        model.save(str(run_dir / "policy.zip"))
    finally:
        venv.close()
        eval_env.close()
    return model


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tuning.train", description=__doc__.splitlines()[0])
    parser.add_argument("--config", help="a shipped config name (configs/tuning/<name>.yaml, e.g. ppo) or a YAML path")
    parser.add_argument("--out", help="run folder (default runs/tuning/<name>)")
    parser.add_argument("--resume", help="continue this run folder from its last checkpoint")
    parser.add_argument("--total-timesteps", type=int, help="override total_timesteps")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    try:
        if args.resume:
            run_dir = Path(args.resume)
            cfg_path = run_dir / "config.yaml"
            if not cfg_path.exists():
                raise ConfigError(f"--resume {run_dir}: no config.yaml there")
            cfg = parse_train_config(yaml.safe_load(cfg_path.read_text()), str(cfg_path))
        elif args.config:
            cfg = load_train_config(args.config)
            run_dir = Path(args.out or f"runs/tuning/{cfg.name}")
        else:
            raise ConfigError("give --config CONFIG or --resume RUN_DIR")
        if args.total_timesteps:
            cfg = cfg.model_copy(update={"total_timesteps": args.total_timesteps})
        model = train(cfg, run_dir, resume=bool(args.resume), progress=not args.no_progress)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"trained {model.num_timesteps} steps -> {run_dir / 'policy.zip'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
