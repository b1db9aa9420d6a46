"""The MuJoCo COMAN model: files, names and index maps used by the tracking controller."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from nmpc.exceptions import ConfigError

ASSET_DIR = Path(__file__).resolve().parent / "assets" / "coman"

#: Shipped scenes (``scene`` field of a scenario, or a path to an MJCF file).
SCENES = {
    "flat": "scene.xml",
    "point_feet": "scene_point_feet.xml",
    "stairs": "scene_stairs.xml",
    "passage": "scene_passage.xml",
}

LEG_JOINTS = ("HipSag", "HipLat", "HipYaw", "KneeSag", "AnkLat", "AnkSag")
WAIST_JOINTS = ("WaistLat", "WaistSag", "WaistYaw")


def scene_path(scene: str) -> Path:
    if scene in SCENES:
        return ASSET_DIR / SCENES[scene]
    path = Path(scene)
    if path.suffix == ".xml" and path.exists():
        return path
    raise ConfigError(f"scene = {scene!r} is neither a file nor one of {sorted(SCENES)}")


@dataclass
class ComanIndex:
    """Addresses of the joints, actuators, bodies and sites the controller uses."""

    root_body: int
    torso_body: int
    qpos_leg: dict[str, np.ndarray]  # side 'L'/'R' -> qpos addresses of the 6 leg joints
    qpos_waist: np.ndarray
    act_leg: dict[str, np.ndarray]  # actuator ids
    act_waist: np.ndarray
    ankle_site: dict[str, int]
    sole_site: dict[str, int]
    foot_geoms: dict[str, np.ndarray]
    hip_offset: dict[str, np.ndarray]  # hip roll axis centre in the pelvis frame
    thigh: float  # hip roll centre to knee, m
    shank: float  # knee to ankle, m
    ankle_to_sole: float
    waist_lat_axis: np.ndarray


def index_model(model: mujoco.MjModel) -> ComanIndex:
    def jid(name: str) -> int:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if i < 0:
            raise ConfigError(f"the COMAN model has no joint {name!r}")
        return i

    def aid(name: str) -> int:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if i < 0:
            raise ConfigError(f"the COMAN model has no actuator {name!r}")
        return i

    def bid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)

    def sid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)

    qpos_leg, act_leg, ankle, sole, geoms, hip = {}, {}, {}, {}, {}, {}
    for side, low in (("L", "l"), ("R", "r")):
        names = [side + j for j in LEG_JOINTS]
        qpos_leg[side] = np.array([model.jnt_qposadr[jid(n)] for n in names])
        act_leg[side] = np.array([aid(n) for n in names])
        ankle[side] = sid(f"{low}_ankle")
        sole[side] = sid(f"{low}_sole")
        foot = bid(f"{side}Foot")
        geoms[side] = np.nonzero((model.geom_bodyid == foot) & (model.geom_contype != 0))[0]
        hip[side] = model.body_pos[bid(f"{side}HipMot")] + model.body_pos[bid(f"{side}ThighUpLeg")]
    thigh = float(np.linalg.norm(model.body_pos[bid("LThighLowLeg")]) + np.linalg.norm(model.body_pos[bid("LLowLeg")]))
    shank = float(np.linalg.norm(model.body_pos[bid("LFootmot")]))
    ankle_to_sole = float(-model.site_pos[sole["L"]][2])
    return ComanIndex(
        root_body=bid("Waist"), torso_body=bid("DWYTorso"), qpos_leg=qpos_leg,
        qpos_waist=np.array([model.jnt_qposadr[jid(n)] for n in WAIST_JOINTS]), act_leg=act_leg,
        act_waist=np.array([aid(n) for n in WAIST_JOINTS]), ankle_site=ankle, sole_site=sole, foot_geoms=geoms,
        hip_offset=hip, thigh=thigh, shank=shank, ankle_to_sole=ankle_to_sole,
        waist_lat_axis=np.array(model.jnt_axis[jid("WaistLat")]),
    )
