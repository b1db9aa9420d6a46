"""Do COMAN's torque limits, or its legs' mass, stop adaptive step timing? Measurements on ``ComanPush-v0``
(hand-tuned).

    python -m benchmarks.robot_torque_limits sweep --nmpc finite_feet_timing --scale 2 [--out F.json]
    python -m benchmarks.robot_torque_limits sweep --nmpc finite_feet --leg-mass 0.25 --forces 0:500:10
    python -m benchmarks.robot_torque_limits steps --nmpc finite_feet_timing

``sweep``: the robot sweep of docs/nmpc.md (8 directions x 2 onsets, 0-300 N by 10 N unless
``--forces``, seed 1; the pushes, onsets and episode seeds of :mod:`tuning.sweep`, each column ending
at its first fall) with every actuator's torque limit, in the model and in the whole-body QP,
multiplied by ``--scale``. The URDF's limits (50 N m, 5 N m at the wrists) are placeholders upstream
("fake"), so this asks whether they are what binds. ``--leg-mass f``: a counterfactual robot whose
leg bodies keep the fraction f of their mass and inertia, the rest fixed to the pelvis where it is in
the home posture (the same total mass, home CoM and composite inertia; COMAN's legs carry 12.8 of
its 31.5 kg), which asks what the swing leg's own dynamics cost. One process, one episode after the
other: a sweep through ``tuning.evaluate`` (worker processes, BLAS threads) can differ from it by a
grid step in single conditions (rounding), so compare settings within this tool.

``--tracking`` passes COMAN tracking options (e.g. ``{"min_step_duration": 0.2}``: the shortest step
adaptive timing may make on the robot).

``steps``: for a few pushes, the steps around each push: duration, landing error (where the
support foot landed minus the plan's foothold) and the fraction of physics ticks with some actuator
at 99 % of its limit or more.
"""

from __future__ import annotations

import argparse
import json
import math
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one BLAS thread, as the other benchmarks (results depend on it)
os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import ipf_env  # noqa: F401,E402
from tuning.controllers import load_controller  # noqa: E402
from tuning.sweep import SweepSpec, bootstrap_ci, parse_forces, run_episode  # noqa: E402

ENV = "ipf_env/ComanPush-v0"
#: (direction deg, force N, onset s on the sim clock) for ``steps``
PUSHES = ((0, 250, 2.0), (0, 220, 2.53), (180, 150, 2.0), (180, 130, 3.07), (90, 160, 2.0), (270, 140, 2.53))


def leg_bodies(model: mujoco.MjModel) -> list[int]:
    """The bodies of both legs: the hip motors and everything below them."""
    roots = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, s + "HipMot") for s in ("L", "R")}
    out = []
    for b in range(model.nbody):
        a = b
        while a not in roots and a != 0:
            a = model.body_parentid[a]
        if a in roots:
            out.append(b)
    return out


def lighten_legs(model: mujoco.MjModel, fraction: float, home_qpos: np.ndarray) -> float:
    """Counterfactual COMAN: each leg body keeps ``fraction`` of its mass and inertia; the rest of it is
    fixed to the pelvis where it is in the home posture, so the total mass, the home CoM and the
    composite inertia of the standing robot stay the robot's. Returns the mass moved, kg."""
    d = mujoco.MjData(model)
    d.qpos[:] = home_qpos
    mujoco.mj_kinematics(model, d)
    pelvis = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "Waist")
    R_p, x_p = d.xmat[pelvis].reshape(3, 3), d.xpos[pelvis]

    def tensor(b: int) -> tuple[float, np.ndarray, np.ndarray]:
        """mass, CoM and inertia tensor about it, in the pelvis frame (home posture)"""
        R = R_p.T @ d.ximat[b].reshape(3, 3)
        return float(model.body_mass[b]), R_p.T @ (d.xipos[b] - x_p), R @ np.diag(model.body_inertia[b]) @ R.T

    pieces = [tensor(pelvis)]
    moved = 0.0
    for b in leg_bodies(model):
        m, c, inertia = tensor(b)
        pieces.append(((1.0 - fraction) * m, c, (1.0 - fraction) * inertia))
        moved += (1.0 - fraction) * m
        model.body_mass[b] *= fraction
        model.body_inertia[b] *= fraction
    mass = sum(p[0] for p in pieces)
    com = sum(p[0] * p[1] for p in pieces) / mass
    total = np.zeros((3, 3))
    for m, c, inertia in pieces:  # parallel axes to the combined CoM
        r = c - com
        total += inertia + m * (r @ r * np.eye(3) - np.outer(r, r))
    values, vectors = np.linalg.eigh(total)
    if np.linalg.det(vectors) < 0:
        vectors[:, 0] *= -1.0
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, vectors.flatten())
    model.body_mass[pelvis] = mass
    model.body_ipos[pelvis] = com
    model.body_iquat[pelvis] = quat
    model.body_inertia[pelvis] = values
    mujoco.mj_setConst(model, d)
    return moved


def make_env(nmpc: str, scale: float, leg_mass: float = 1.0, tracking: dict | None = None):
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"--scale must be finite and > 0, got {scale}")
    if not (math.isfinite(leg_mass) and 0 < leg_mass <= 1):
        raise ValueError(f"--leg-mass must be in (0, 1], got {leg_mass}")
    kwargs = ({} if nmpc == "finite_feet" else {"nmpc": nmpc}) | ({"tracking": tracking} if tracking else {})
    env = gym.make(ENV, **kwargs)
    sim = env.unwrapped.sim
    sim.model.actuator_forcerange[:] *= scale
    sim.tracking_controller.qp.tau_lim[:] *= scale
    if leg_mass != 1.0:
        lighten_legs(sim.model, leg_mass, sim.home_qpos)
    return env


def sweep(nmpc: str, scale: float, forces: str = "0:300:10", seed: int = 1, leg_mass: float = 1.0,
          tracking: dict | None = None) -> dict:
    spec = SweepSpec(env_id=ENV, forces=parse_forces(forces), directions=8, phases=2, seed=seed)
    env = make_env(nmpc, scale, leg_mass, tracking)
    sim = env.unwrapped.sim
    ctl = load_controller("hand-tuned", env.action_space.shape[0], ENV)
    out = {}
    for d in range(spec.directions):
        a = spec.direction(d)
        row = []
        for p in range(spec.phases):
            best = 0.0
            for F in spec.forces:
                push = {"time": sim.gait_start + spec.onset(p, sim.gait.step_duration), "duration": spec.duration,
                        "force": [F * math.cos(a), F * math.sin(a), 0.0]}
                if not run_episode(env, ctl, push, spec.seed + 1000 * d + p)[0]:
                    break
                best = F
            row.append(best)
        out[str(round(math.degrees(a)))] = row
        print(f"{nmpc} x{scale:g} legs x{leg_mass:g} {math.degrees(a):5.1f} deg: {row}", flush=True)
    values = np.array([v for r in out.values() for v in r])
    return {"nmpc": nmpc, "scale": scale, "leg_mass": leg_mass, "tracking": tracking or {}, "forces": forces,
            "seed": seed, "per_direction": out, "per_condition": values.tolist(), "mean": float(values.mean())}


def steps(nmpc: str, scale: float = 1.0, leg_mass: float = 1.0) -> list[dict]:
    env = make_env(nmpc, scale, leg_mass)
    sim = env.unwrapped.sim
    lim = np.abs(sim.model.actuator_forcerange).max(axis=1)
    zero = np.zeros(env.action_space.shape, np.float32)  # action 0: the configured NMPC
    rows = []
    for deg, F, t0 in PUSHES:
        a = math.radians(deg)
        env.reset(seed=0, options={"pushes": [{"time": t0, "duration": 0.1,
                                               "force": [F * math.cos(a), F * math.sin(a), 0.0]}]})
        at_limit: list[tuple[float, bool]] = []
        sim.frame_callback = lambda s, buf=at_limit: buf.append((s.time, bool((np.abs(s.data.actuator_force) >= 0.99 * lim).any())))
        while True:
            _, _, term, trunc, info = env.step(zero)
            if term or trunc:
                break
        ticks = np.array(at_limit)
        start, out = None, []
        for s in sim.steps:
            end = s["t_end"]
            begin = end - sim.gait.step_duration if start is None else start
            start = end
            if not (t0 - 0.1 <= end <= t0 + 1.8):
                continue
            sel = (ticks[:, 0] > begin) & (ticks[:, 0] <= end)
            err = float(np.hypot(*(np.array(s["landed"][:2]) - np.array(s["landing"][:2]))))
            out.append({"t_end": round(end, 3), "duration_s": round(end - begin, 3), "landing_error_mm": round(err * 1e3, 1),
                        "ticks_at_limit": round(float(ticks[sel, 1].mean()), 3) if sel.any() else 0.0})
        rows.append({"direction_deg": deg, "force_N": F, "onset_s": t0, "fell": bool(info["fallen"]), "steps": out})
        print(json.dumps(rows[-1]), flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", choices=("sweep", "steps"))
    parser.add_argument("--nmpc", default="finite_feet_timing", help="finite_feet (fixed timing) or finite_feet_timing")
    parser.add_argument("--scale", type=float, default=1.0, help="factor on every actuator's torque limit")
    parser.add_argument("--forces", default="0:300:10", help="LO:HI:STEP in N (sweep)")
    parser.add_argument("--leg-mass", type=float, default=1.0,
                        help="fraction of each leg body's mass and inertia it keeps (the rest fixed to the pelvis)")
    parser.add_argument("--tracking", type=json.loads, default=None,
                        help='JSON dict of COMAN tracking options, e.g. \'{"min_step_duration": 0.2}\'')
    parser.add_argument("--baseline", help="a sweep --out JSON of another scale or NMPC: paired difference against it")
    parser.add_argument("--out", help="write the result as JSON")
    args = parser.parse_args(argv)
    if args.mode == "steps":
        result = steps(args.nmpc, args.scale, args.leg_mass)
    else:
        result = sweep(args.nmpc, args.scale, args.forces, leg_mass=args.leg_mass, tracking=args.tracking)
        print(f"mean largest recovered push {result['mean']:.1f} N")
        if args.baseline:
            base = json.load(open(args.baseline))
            d = np.array(result["per_condition"]) - np.array(base["per_condition"])
            lo, hi = bootstrap_ci(d, np.random.default_rng(0))
            result["paired_vs_baseline"] = {"baseline": args.baseline, "mean": float(d.mean()), "ci95": [lo, hi]}
            print(f"paired against {args.baseline}: {d.mean():+.1f} N ({lo:+.1f} to {hi:+.1f})")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
