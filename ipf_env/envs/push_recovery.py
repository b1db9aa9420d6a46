"""Gymnasium environments: the NMPC is the controller, the action rescales its weights.

One environment step is one NMPC replan. The action ``a in [-1, 1]^n`` sets the cost
weights to Table II's values times ``10 ** (a_i * log_range)`` for the weights of group
``i`` (``adjusted_weights``); ``a = 0`` is exactly the hand-tuned controller. With
``adjust_timing=True`` (adaptive step timing only, e.g. ``nmpc="finite_feet_timing"``) one more
action ``u`` (the last) sets how readily the current step ends: ``u = 0`` is the configured NMPC;
``u > 0`` raises the slack that triggers a shorter step to ``trigger_slack * 10^(u *
timing_log_range)`` (``u = 1``: the nominal duration unless the plan fails by metres); ``u < 0``
caps the step's duration at ``T + u (T - min_duration)`` (``u = -1``: end it as soon as the
shortest step allows, never before the next replan). Pushes are
drawn from ``self.np_random`` at reset (or given as a fixed list); the episode terminates
when the robot falls and is truncated after ``episode_duration`` (6 s: 120 steps at the default
20 Hz replanning), by the env itself: the ids are registered without a ``TimeLimit``, so another
``replan_period`` or ``episode_duration`` keeps its whole episode.

Observation (float32, every entry clipped to ``[-OBS_BOUND, OBS_BOUND]``)::

    com - support (3)   com velocity (3)   DCM_xy - support (2)   step phase in [0, 1] (1)
    stance side +-1 (1)   body roll, pitch (2)   their rates (2)   current action (n)
    planned slacks (4)   planned next foothold - support, xy (2)
    [adaptive step timing only (``nmpc="finite_feet_timing"``): time left in the step, s (1)]

Reward, each term also reported as ``info["reward_<term>"]``::

    alive    +alive_bonus while standing
    velocity -velocity_weight * |v_xy - v_ref|^2      (v_ref = step_length / T along x)
    upright  -upright_weight * (roll^2 + pitch^2)
    action   -action_weight * mean(a^2)
    fall     -fall_penalty on the step the robot falls
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ipf_env.core.protocol import Simulation
from ipf_env.core.pushes import Push
from ipf_env.core.randomization import Conditions, draw_conditions
from ipf_env.core.scenario import deep_merge
from ipf_env.core.tracking_config import TrackingConfig
from ipf_env.envs.config import STRATEGY_GROUPS, PushEnvConfig, parse_env_config
from nmpc.config import WEIGHT_NAMES
from nmpc.exceptions import ConfigError

__all__ = ["OBS_BOUND", "STRATEGY_GROUPS", "ComanPushEnv", "ComanPushEnvV1", "ComanVersatileEnv", "IPFPushEnv", "PushEnvConfig",
           "PushRecoveryEnv", "parse_env_config"]

#: Every observation entry is clipped to this magnitude (finite bounds for the spaces).
OBS_BOUND = 10.0

class PushRecoveryEnv(gym.Env):
    """Base class: everything but the simulation (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        self.config = parse_env_config(kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode = {render_mode!r}; allowed: {self.metadata['render_modes']} or None")
        self.render_mode = render_mode
        self.sim: Simulation = self._make_simulation(self.config)
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.sim.dt))}
        self._base_weights = self.sim.controller.config.weights
        # each action's weights as positions in WEIGHT_NAMES
        self._group_index = [[WEIGHT_NAMES.index(n) for n in g] for g in self.config.groups]
        self._base_timing = self.sim.controller.config.timing
        self._timing = bool(self._base_timing.adaptive)
        if self.config.adjust_timing and not self._timing:
            raise ConfigError(f"adjust_timing = True needs an NMPC with adaptive step timing (timing.adaptive), "
                              f"e.g. nmpc='finite_feet_timing'; got nmpc = {self.sim.controller.config.name!r}")
        n = len(self.config.action_names)
        self.action_space = spaces.Box(-1.0, 1.0, (n,), dtype=np.float32)
        self.obs_dim = 20 + n + int(self._timing)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (self.obs_dim,), dtype=np.float32)
        self._action = np.zeros(n)
        self._applied = None
        self._pushes_of, self._pushes_dump = None, []  # _pushes_info
        self._fall_reported = False
        self._conditions: dict | None = None  # randomize: the episode's draw (info["conditions"])
        self._v_ref = np.array([self.sim.gait.step_length / self.sim.gait.step_duration, 0.0])

    # -- to be provided by subclasses ------------------------------------------------------
    def _make_simulation(self, config: PushEnvConfig) -> Simulation:  # pragma: no cover - abstract
        raise NotImplementedError

    # -- gymnasium API ---------------------------------------------------------------------
    @property
    def dt(self) -> float:
        """Simulated seconds per env step (as in Gymnasium's MujocoEnv)."""
        return self.sim.dt

    def weights_for(self, action: np.ndarray):
        """Table II weights times 10^(a_i log_range) for the weights of group i."""
        factors = [1.0] * len(WEIGHT_NAMES)
        log_range = self.config.log_range
        for a, index in zip(np.asarray(action, float)[:len(self._group_index)].tolist(), self._group_index, strict=True):
            factor = 10.0 ** (a * log_range)
            for i in index:
                factors[i] = factor
        return self._base_weights.scaled_by(factors)

    def draw_pushes(self) -> tuple[Push, ...]:
        """The episode's pushes: the fixed list, or drawn from ``self.np_random``: one push, or with
        ``randomize`` ``push_count`` of them with onsets ``push_spacing`` apart at least."""
        c = self.config
        if c.pushes is not None:
            return tuple(c.pushes)
        rng = self.np_random
        if c.randomize is None:
            return (self._draw_push(rng, None),)
        low, high = c.randomize.push_count
        n = int(rng.integers(low, high + 1))
        # n onsets in the onset range, push_spacing apart: sorted uniform draws in the range less the gaps
        first, last = c.push_onset_range
        free = max(last - first - (n - 1) * c.randomize.push_spacing, 0.0)
        onsets = np.sort(rng.uniform(0.0, free, n)) + first + c.randomize.push_spacing * np.arange(n)
        return tuple(self._draw_push(rng, float(t)) for t in onsets)

    def _draw_push(self, rng: np.random.Generator, onset: float | None) -> Push:
        """One push at ``onset`` (None: drawn from the onset range, after the force and direction)."""
        c = self.config
        force = rng.uniform(*c.push_force_range)
        angle = rng.uniform(*c.push_direction_range)
        if onset is None:
            onset = float(rng.uniform(*c.push_onset_range))
        duration = rng.uniform(*c.push_duration_range)
        f = (float(force * math.cos(angle)), float(force * math.sin(angle)), 0.0)
        return Push(time=onset, duration=float(duration), force=f)

    def draw_conditions(self) -> Conditions | None:
        """``randomize``: the episode's conditions, drawn from ``self.np_random``; else None."""
        if self.config.randomize is None:
            return None
        return draw_conditions(self.config.randomize, self.np_random, self.sim.perturbation.n_bodies)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        pushes = self.draw_pushes()
        conditions = self.draw_conditions()
        if options and "pushes" in options:
            pushes = tuple(Push(**p) if isinstance(p, dict) else p for p in options["pushes"])
        if options and "conditions" in options:
            if conditions is None:
                raise ConfigError("options['conditions'] needs an env made with randomize=...")
            given = options["conditions"]
            conditions = given if isinstance(given, Conditions) else Conditions(**given)
        self._conditions = None if conditions is None else conditions.model_dump()
        if conditions is None:  # (the reduced plant's reset takes no conditions)
            self.sim.reset(pushes)
        else:
            self.sim.reset(pushes, conditions)
        self._action = np.zeros(self.action_space.shape[0])
        self._applied = None
        self._apply_action(self._action)
        self.last_solve_time_ms = 0.0
        self._solve_times: list[float] = []
        self._n_steps = 0
        return self._observation(), self._info(0.0, {}, False)

    def timing_for(self, u: float) -> tuple[float, float | None]:
        """``adjust_timing``: (trigger slack, m; longest duration of the current step, s, or None)."""
        base, T = self._base_timing, self.sim.gait.step_duration
        if u >= 0.0:
            return base.trigger_slack * 10.0 ** (u * self.config.timing_log_range), None
        return base.trigger_slack, max(T + u * (T - base.min_duration), base.min_duration)

    def _apply_action(self, action: np.ndarray) -> None:
        values = action.tolist()  # (list comparisons: NumPy's array_equal costs more on a few numbers)
        if values == self._applied:
            return
        controller = self.sim.controller
        n = len(self._group_index)
        if self._applied is None or values[:n] != self._applied[:n]:
            controller.set_weights(self.weights_for(action))
        if self.config.adjust_timing:
            trigger, cap = self.timing_for(float(action[n]))
            # the NMPC's candidates stay within the cap; the clock ends a longer current step there
            base = self._base_timing
            high = base.max_duration if cap is None else cap
            controller.set_timing(trigger_slack=trigger, max_duration=high,
                                  next_durations=base.next_within(base.min_duration, high))
            self.sim.clock.set_cap(cap, self.sim.dt)
        self._applied = values

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(self.action_space.shape)
        if not all(map(math.isfinite, a.tolist())):
            raise ValueError(f"action must be finite, got {a.tolist()}")
        a = np.clip(a, -1.0, 1.0)
        self._action = a
        self._apply_action(a)
        self.sim.control_step()
        plan = self.sim.plan
        self.last_solve_time_ms = plan.solve_time_ms
        self._solve_times.append(plan.solve_time_ms)
        self._n_steps += 1
        fell = self.sim.fell
        out_of_time = self.sim.time >= self.config.episode_duration - 1e-9
        episode_end = fell or out_of_time
        st = self.sim.plant_state()
        # sums of two squares as floats: the same operations as NumPy's sum of two entries
        ex, ey = (st.com_vel[:2] - self._v_ref).tolist()
        roll, pitch = st.angles.tolist()
        terms = {
            "alive": 0.0 if fell else self.config.alive_bonus,
            "velocity": -self.config.velocity_weight * (ex * ex + ey * ey),
            "upright": -self.config.upright_weight * (roll * roll + pitch * pitch),
            "action": -self.config.action_weight * float(np.mean(a**2)),
            "fall": -self.config.fall_penalty if fell else 0.0,
        }
        reward = float(sum(terms.values()))
        obs = self._observation(st)
        # truncated at episode_duration (6 s: 120 steps at 20 Hz), whatever the replan period
        return obs, reward, bool(fell), bool(out_of_time and not fell), self._info(reward, terms, episode_end)

    def _observation(self, st=None) -> np.ndarray:
        """The observation; ``st`` the plant state of this instant if already measured."""
        sim = self.sim
        st = sim.plant_state() if st is None else st
        support = sim.support
        plan = sim.plan
        omega = sim.omega
        phase = sim.phase if not sim.fell else 1.0
        if plan is None:
            slacks = np.zeros(4)
            d1 = np.zeros(2)
        else:
            slacks = plan.slacks
            d1 = plan.footholds[0, :2] - support[:2]
        obs = np.concatenate([
            st.com - support,
            st.com_vel,
            st.com[:2] + st.com_vel[:2] / omega - support[:2],
            [min(max(phase, 0.0), 1.0), float(sim.gait.side(sim.step_index))],
            st.angles,
            st.angle_rates,
            self._action,
            np.clip(slacks, -1.0, 1.0),
            d1,
            [sim.step_time_remaining] if self._timing else [],
        ])
        # infinities to the bound, NaN to 0 (clip keeps NaN; cheaper than nan_to_num then clip)
        np.clip(obs, -OBS_BOUND, OBS_BOUND, out=obs)
        np.copyto(obs, 0.0, where=obs != obs)
        return obs.astype(np.float32)

    def _pushes_info(self, pushes) -> list[dict]:
        """The pushes as dicts, dumped once per episode (fresh dicts each step: their values are immutable)."""
        if self._pushes_of is not pushes:
            self._pushes_of, self._pushes_dump = pushes, [p.model_dump() for p in pushes]
        return [dict(d) for d in self._pushes_dump]

    def _info(self, reward: float, terms: dict[str, float], episode_end: bool) -> dict[str, Any]:
        """Step info. Wall-clock solve times are only reported at the episode's end (as
        ``solve_time_ms`` {median, max} over the episode), so that two runs with the same seed
        give identical step infos (Gymnasium's determinism check); the last solve's time is
        ``env.unwrapped.last_solve_time_ms``."""
        sim = self.sim
        info: dict[str, Any] = {f"reward_{k}": v for k, v in terms.items()}
        info.update({
            "time": sim.time,
            "fallen": bool(sim.fell),
            "is_success": not sim.fell,
            "pushes": self._pushes_info(sim.pushes),
            "qp_failures": int(sim.controller.qp_failures),
            "step_index": int(sim.step_index),
            "step_time_remaining": float(sim.step_time_remaining),
            "log_weights": (self._action[:len(self.config.groups)] * self.config.log_range).tolist(),
            "step_duration": float(sim.clock.duration),
        })
        if self._conditions is not None and (episode_end or self._n_steps == 0):
            info["conditions"] = dict(self._conditions)
        if episode_end:
            times = self._solve_times or [0.0]
            info["solve_time_ms"] = {"median": float(np.median(times)), "max": float(np.max(times))}
        return info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self._render_rgb()

    def _render_rgb(self) -> np.ndarray:  # pragma: no cover - overridden
        raise NotImplementedError


class IPFPushEnv(PushRecoveryEnv):
    """Push recovery on the reduced IPF plant (fast). Plant ``ipf`` (default) or ``ipf_ideal``."""

    def _make_simulation(self, config: PushEnvConfig) -> Simulation:
        from ipf_env.ipf.simulation import IPFSimulation

        if config.plant not in ("ipf", "ipf_ideal"):
            raise ConfigError(f"plant = {config.plant!r}; IPFPush allows 'ipf' or 'ipf_ideal'")
        return IPFSimulation(config.scenario(), record=False)

    def _render_rgb(self) -> np.ndarray:
        from ipf_env.ipf.render import render_ipf

        return render_ipf(self.sim, self.config.render_width, self.config.render_height)


class ComanPushEnv(PushRecoveryEnv):
    """Push recovery on the MuJoCo COMAN (``ComanPush-v0``: finite feet, stepping in place by default).

    The clock starts with the robot standing; under the whole-body QP (the default) it steps at
    once, under the servos (``tracking={"controller": "servo"}``) after a 1.2 s weight shift.
    ``render_mode="rgb_array"`` renders headless (``MUJOCO_GL=egl``) from a camera that follows the
    CoM, with the push drawn as a red arrow.
    """

    #: tracking options of this version, under the ones given as the ``tracking`` kwarg
    TRACKING_DEFAULTS: dict[str, Any] = {}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        kwargs.setdefault("plant", "coman")
        if self.TRACKING_DEFAULTS:
            given = kwargs.get("tracking", {})
            if isinstance(given, TrackingConfig):
                given = given.model_dump(exclude_unset=True)
            kwargs["tracking"] = deep_merge(self.TRACKING_DEFAULTS, given) if isinstance(given, dict) else given
        self._renderer = None
        super().__init__(render_mode=render_mode, **kwargs)

    def _make_simulation(self, config: PushEnvConfig) -> Simulation:
        from ipf_env.coman.simulation import ComanSimulation

        if config.plant != "coman":
            raise ConfigError(f"plant = {config.plant!r}; ComanPush runs plant 'coman'")
        return ComanSimulation(config.scenario(), record=False, randomized=config.randomize is not None)

    def _render_rgb(self) -> np.ndarray:
        import mujoco

        from ipf_env.coman.video import make_camera, render_frame

        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.sim.model, height=self.config.render_height,
                                             width=self.config.render_width)
            self._camera = make_camera()
        return render_frame(self._renderer, self.sim, self._camera)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()


class ComanPushEnvV1(ComanPushEnv):
    """``ComanPush-v1``: steps that land. The swing is re-planned every IK period and fed to the
    whole-body QP with its velocity and acceleration, a step ends on the swing foot's touchdown
    (the NMPC's clock follows it) and the NMPC's support is the stance sole where it is
    (``tracking.landing = "contact"``; docs/coman.md). Spaces and reward as ``ComanPush-v0``."""

    TRACKING_DEFAULTS = {"landing": "contact"}


class ComanVersatileEnv(ComanPushEnvV1):
    """``ComanVersatile-v0``: ``ComanPush-v1`` under randomised conditions the controller is not
    told of (``randomize``: payload, link masses, friction, torque limits, damping, floor tilt,
    sensor noise and latency) and one or two pushes of any direction, onset and duration
    0.05-0.2 s (docs/envs.md, *ComanVersatile-v0*). Spaces and reward as ``ComanPush-v0``.

    The whole-body QP does not cancel the joint damping (``tracking.wbc.damping_compensation``
    0, as TSID's and IHMC's inverse dynamics): the robot's damping is one of the things the
    controller does not know, and cancelling the model's drives a robot with 0.75x of it with
    negative damping (it falls unpushed; docs/versatile.md)."""

    TRACKING_DEFAULTS = {**ComanPushEnvV1.TRACKING_DEFAULTS, "wbc": {"damping_compensation": 0.0}}

    #: the kwargs this id sets, under the ones given
    VERSATILE_DEFAULTS: dict[str, Any] = {
        "randomize": {},
        "push_force_range": (0.0, 140.0),
        "push_duration_range": (0.05, 0.2),
        "push_onset_range": (1.0, 5.0),
    }

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        for key, value in self.VERSATILE_DEFAULTS.items():
            kwargs.setdefault(key, value)
        super().__init__(render_mode=render_mode, **kwargs)
