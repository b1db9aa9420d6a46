"""Derive the MuJoCo model of the COMAN humanoid from IIT's URDF (deterministic).

    python ipf_env/coman/assets/derive_mjcf.py [--urdf URDF] [--capsules DIR] [--out DIR]

The inputs default to the vendored upstream files in ``source/`` beside this script
(``source/coman.urdf``, ``source/capsules/``, BSD-3-Clause, see ``source/LICENSE``), the
output to this folder.

Writes model.xml (box feet), model_point_feet.xml (sphere feet), scene.xml,
scene_point_feet.xml, scene_stairs.xml and scene_passage.xml.

Pipeline
 1. URDF pre-processing (xml.etree): every <visual>/<collision> is removed (the mesh
    files are not available; the foot boxes are re-added in step 3), and so are the
    `world` link, the `reference` floating joint and the massless `base_link` (its
    frame coincides with `Waist`), so that `Waist` is the root link.
 2. MuJoCo's URDF importer (compiler balanceinertia, discardvisual=false,
    fusestatic=false: the URDF's fixed frames survive as jointless bodies), saved with
    mj_saveLastXML.
 3. xml.etree: capsule geoms from the upstream fits (capsules/<Mesh>.capsule, entry
    chosen by the mesh scale of the link), foot boxes (or spheres), a site at the origin
    of every fixed frame, a free joint `root` on `Waist`.
 4. MuJoCo again with fusestatic=true (jointless frame bodies, incl. the 0.3 kg hands
    and the 10 g IMU link, are merged into their parent links with their inertia,
    geoms and sites), saved with mj_saveLastXML.
 5. xml.etree: defaults, materials, options, joint armature and limits, one position
    actuator per hinge; scenes with the `home` keyframe from a Newton IK on MuJoCo
    Jacobians.

Capsule frame: the upstream generator (arocchi/robot_capsule_generator,
python/robot_capsule_urdf, CapsuleGenerator._save: "we transform the capsule center in
parent coordinates") stores the capsule pose already composed with the URDF collision
origin of the mesh, i.e. in the LINK frame, so it is used as is (`--capsule-frame
link`, the default). `--capsule-frame mesh` composes it once more with the collision
origin (puts e.g. the pelvis capsule 0.46 m below the pelvis; kept only for comparison).
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from ipf_env.core.tracking_config import SERVO_PHYSICS_TIMESTEP

# ----------------------------------------------------------------------------- constants

TIMESTEP = SERVO_PHYSICS_TIMESTEP  # the servos' physics step; the whole-body QP sets its own
ARMATURE = 0.01  # kg m^2 on every hinge: motor reflected inertia unknown (simplification)
FOOT_FRICTION = 1.0
POINT_FOOT_RADIUS = 0.015
POINT_FOOT_TORSION = 0.005  # m: torsional friction coefficient of the point-foot sphere
SOLE_BELOW_ANKLE = 0.09
HOME_PELVIS_HEIGHT = 0.4668  # m: 0.05 m below the straight-leg pelvis height 0.5168 m
HIP_HALF_WIDTH = 0.0726  # m: 0.023 + 0.0496, lateral offset of the leg axis
HOME_ARMS = {"ShSag": 0.0, "ShLat": 0.1, "ShYaw": 0.0, "Elbj": -0.3}  # left arm; right mirrored

# (kp [N m/rad], kv [N m s/rad]) per joint group
# the waist is stiff: it realises the NMPC's flywheel angle, and a soft waist lagged the plan
# by ~40 ms, which the closed loop on the measured torso angle turned into a pitch drift
GAINS = {"leg": (600.0, 20.0), "waist": (1500.0, 60.0), "arm": (100.0, 3.0), "wrist": (10.0, 0.3)}
LEG = ("HipSag", "HipLat", "HipYaw", "KneeSag", "AnkLat", "AnkSag")
ARM = ("ShSag", "ShLat", "ShYaw", "Elbj")
WRIST = ("ForearmPlate", "Wrj1", "Wrj2")

# collision bitmasks: robot geoms contype=2 conaffinity=1, environment contype=1
# conaffinity=2 -> robot/environment pairs collide, robot/robot and env/env pairs never do
ROBOT_CONTYPE, ROBOT_CONAFFINITY = 2, 1
ENV_CONTYPE, ENV_CONAFFINITY = 1, 2

MATERIALS = {"dark_grey": "0.3 0.3 0.3 1", "grey": "0.5 0.5 0.5 1", "red": "0.8 0.1 0.1 1",
             "foot": "0.2 0.2 0.25 1"}
RENAME_FRAMES = {"imu_link": "imu"}


def joint_group(name: str) -> str:
    base = name[1:] if name[0] in "LR" else name
    if name.startswith("Waist"):
        return "waist"
    if base in LEG:
        return "leg"
    if base in ARM:
        return "arm"
    if base in WRIST:
        return "wrist"
    raise ValueError(f"unknown joint {name}")


# ----------------------------------------------------------------------------- maths


def fmt(x: float, digits: int = 6) -> str:
    s = f"{float(x):.{digits}g}"
    return "0" if s in ("-0", "0", "-0.0") else s


def fmtv(v, digits: int = 6) -> str:
    return " ".join(fmt(x, digits) for x in v)


def rpy_to_mat(rpy) -> np.ndarray:
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def mat_to_quat(mat: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(mat, dtype=float).ravel())
    if q[0] < 0:
        q = -q
    return q


def parse_origin(elem) -> tuple[np.ndarray, np.ndarray]:
    o = elem.find("origin") if elem is not None else None
    xyz = np.array([float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()])
    rpy = np.array([float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()])
    return xyz, rpy


# ----------------------------------------------------------------------------- step 1: URDF


def scale_id(scale: str | None) -> str:
    """The key robot_capsule_generator uses for one (mesh, scale) pair."""
    s = [float(v) for v in (scale or "1 1 1").split()]
    return "_".join(f"{v:.5f}" for v in s)


def load_capsules(folder: Path) -> dict[tuple[str, str], dict]:
    caps = {}
    for path in sorted(folder.glob("*.capsule")):
        root = ET.parse(path).getroot()
        for link in root.findall("link"):
            coll = link.find("collision")
            cyl = coll.find("geometry/cylinder")
            xyz, rpy = parse_origin(coll)
            caps[(path.stem, link.get("name"))] = {
                "xyz": xyz, "rpy": rpy, "radius": float(cyl.get("radius")), "length": float(cyl.get("length"))}
    return caps


def preprocess_urdf(urdf_path: Path):
    """Strip geometry, drop world/base_link; return (URDF string, collision geometry per link)."""
    root = ET.parse(urdf_path).getroot()
    geoms: dict[str, list[dict]] = {}
    for link in root.findall("link"):
        name = link.get("name")
        vis = link.find("visual")
        material = vis.find("material").get("name") if vis is not None and vis.find("material") is not None else None
        coll = link.find("collision")
        if coll is not None:
            xyz, rpy = parse_origin(coll)
            mesh = coll.find("geometry/mesh")
            box = coll.find("geometry/box")
            if mesh is not None:
                geoms.setdefault(name, []).append({
                    "kind": "mesh", "mesh": Path(mesh.get("filename")).stem, "scale": scale_id(mesh.get("scale")),
                    "xyz": xyz, "rpy": rpy, "material": material or "dark_grey"})
            elif box is not None:
                geoms.setdefault(name, []).append({
                    "kind": "box", "size": [float(v) for v in box.get("size").split()],
                    "xyz": xyz, "rpy": rpy, "material": "foot"})
        for tag in ("visual", "collision"):
            for e in link.findall(tag):
                link.remove(e)
    for link in root.findall("link"):
        if link.get("name") in ("world", "base_link"):
            root.remove(link)
    for joint in root.findall("joint"):
        if joint.get("name") in ("reference", "base_joint"):
            root.remove(joint)
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(ext, "compiler", balanceinertia="true", discardvisual="false", fusestatic="false",
                  strippath="true", angle="radian")
    return ET.tostring(root, encoding="unicode"), geoms


def save_last_xml(model: mujoco.MjModel) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "model.xml")
        mujoco.mj_saveLastXML(path, model)
        return Path(path).read_text()


# ----------------------------------------------------------------------------- step 3


def add_link_geoms(body, geoms: list[dict], capsules, feet: str, capsule_frame: str) -> None:
    name = body.get("name")
    insert_at = 1 if body.find("inertial") is not None else 0
    for g in geoms:
        if g["kind"] == "mesh":
            cap = capsules[(g["mesh"], g["scale"])]
            rot = rpy_to_mat(cap["rpy"])
            pos = cap["xyz"].copy()
            if capsule_frame == "mesh":
                rmesh = rpy_to_mat(g["rpy"])
                pos, rot = g["xyz"] + rmesh @ pos, rmesh @ rot
            attrs = {"type": "capsule", "size": fmtv([cap["radius"], 0.5 * cap["length"]]),
                     "pos": fmtv(pos), "quat": fmtv(mat_to_quat(rot))}
            material = g["material"]
        elif feet == "box":
            assert not np.any(g["rpy"]), "foot boxes are axis-aligned in the URDF"
            attrs = {"type": "box", "size": fmtv(0.5 * np.array(g["size"])), "pos": fmtv(g["xyz"])}
            material = "foot"
        else:  # point foot: sphere touching the ground right below the ankle
            attrs = {"type": "sphere", "size": fmt(POINT_FOOT_RADIUS),
                     "pos": fmtv([0.0, 0.0, -SOLE_BELOW_ANKLE + POINT_FOOT_RADIUS])}
            material = "foot"
        for role in ("visual", "collision"):
            e = ET.Element("geom", {"name": f"{name}_{role}", **attrs})
            if role == "visual":
                e.set("material", material)
            body.insert(insert_at, e)
            insert_at += 1


def decorate_raw(raw_xml: str, geoms, capsules, feet: str, capsule_frame: str) -> str:
    root = ET.fromstring(raw_xml)
    world = root.find("worldbody")
    waist = world.find("body")
    assert waist.get("name") == "Waist"
    for body in root.iter("body"):
        name = body.get("name")
        if name in geoms:
            add_link_geoms(body, geoms[name], capsules, feet, capsule_frame)
        if body is not waist and body.find("joint") is None:
            # a fixed URDF frame: a site at its origin, fused into the parent link later
            ET.SubElement(body, "site", name=RENAME_FRAMES.get(name, name))
    waist.insert(0, ET.Element("freejoint", name="root"))
    ET.SubElement(waist, "site", name="pelvis")
    comp = root.find("compiler")
    comp.set("fusestatic", "true")
    comp.set("inertiafromgeom", "false")
    comp.set("balanceinertia", "true")
    asset = root.find("asset")
    if asset is None:
        asset = ET.Element("asset")
        root.insert(1, asset)
    for mat, rgba in MATERIALS.items():
        ET.SubElement(asset, "material", name=mat, rgba=rgba)
    return ET.tostring(root, encoding="unicode")


# ----------------------------------------------------------------------------- step 5


def _vec(e, attr, default):
    return np.array([float(v) for v in e.get(attr, default).split()])


def flatten_frames(parent: ET.Element) -> None:
    """Replace the <frame> elements that mj_saveLastXML writes for fused bodies by their
    children, with the frame pose composed into each child's pos/quat."""
    for child in list(parent):
        flatten_frames(child)
    while (frame := parent.find("frame")) is not None:
        assert set(frame.attrib) <= {"pos", "quat"}, frame.attrib
        fpos, fquat = _vec(frame, "pos", "0 0 0"), _vec(frame, "quat", "1 0 0 0")
        index = list(parent).index(frame)
        for child in list(frame):
            assert child.tag in ("geom", "site") and not set(child.attrib) & {
                "euler", "axisangle", "xyaxes", "zaxis", "fromto"}, child.attrib
            cpos, cquat = _vec(child, "pos", "0 0 0"), _vec(child, "quat", "1 0 0 0")
            pos, quat = np.zeros(3), np.zeros(4)
            mujoco.mju_rotVecQuat(pos, cpos, fquat)
            mujoco.mju_mulQuat(quat, fquat, cquat)
            pos += fpos
            if np.any(np.abs(pos) > 0):
                child.set("pos", fmtv(pos))
            if np.allclose(quat, [1, 0, 0, 0], atol=1e-12):
                child.attrib.pop("quat", None)
            else:
                child.set("quat", fmtv(quat if quat[0] >= 0 else -quat))
            frame.remove(child)
            parent.insert(index, child)
            index += 1
        parent.remove(frame)



def finish_model(fused_xml: str, feet: str) -> ET.Element:
    root = ET.fromstring(fused_xml)
    root.set("model", "coman" if feet == "box" else "coman_point_feet")
    comp = root.find("compiler")
    comp.attrib.clear()
    comp.attrib.update({"angle": "radian", "balanceinertia": "true", "inertiafromgeom": "false", "autolimits": "true"})
    children = list(root)
    for c in children:
        if c.tag in ("option", "default", "size", "actuator", "contact", "keyframe", "visual", "statistic"):
            root.remove(c)
    pos = list(root).index(comp) + 1
    root.insert(pos, ET.Element("option", timestep=fmt(TIMESTEP), integrator="implicitfast", cone="elliptic"))

    default = ET.Element("default")
    cls = ET.SubElement(default, "default", {"class": "coman"})
    ET.SubElement(cls, "joint", damping="3", armature=fmt(ARMATURE), limited="true")
    ET.SubElement(cls, "site", group="4", size="0.006", rgba="1 0.5 0 1")
    vis = ET.SubElement(cls, "default", {"class": "visual"})
    ET.SubElement(vis, "geom", contype="0", conaffinity="0", group="2", density="0")
    col = ET.SubElement(cls, "default", {"class": "collision"})
    ET.SubElement(col, "geom", contype=str(ROBOT_CONTYPE), conaffinity=str(ROBOT_CONAFFINITY), group="3",
                  condim="3", friction="1 0.005 0.0001", density="0", rgba="0.3 0.6 0.9 0.4")
    foot = ET.SubElement(col, "default", {"class": "foot"})
    if feet == "box":
        ET.SubElement(foot, "geom", friction=f"{fmt(FOOT_FRICTION)} 0.005 0.0001")
    else:
        ET.SubElement(foot, "geom", condim="4", friction=f"{fmt(FOOT_FRICTION)} {fmt(POINT_FOOT_TORSION)} 0.0001")
    root.insert(pos + 1, default)

    waist = root.find("worldbody/body")
    waist.set("childclass", "coman")
    flatten_frames(waist)
    for body in root.iter("body"):
        for g in body.findall("geom"):
            n = g.get("name", "")
            for a in ("contype", "conaffinity", "group", "density"):
                g.attrib.pop(a, None)
            if n.endswith("_visual"):
                g.set("class", "visual")
            elif n.endswith("_collision"):
                g.set("class", "foot" if n in ("LFoot_collision", "RFoot_collision") else "collision")
                g.attrib.pop("material", None)
            else:
                raise ValueError(f"unexpected geom {n!r}")
        for j in body.findall("joint"):
            if j.get("type") == "free":
                # the floating base: no damping, no armature (the "coman" joint defaults would give it
                # 3 N s/m and 3 N m s/rad of damping against the world: an invisible support)
                j.set("damping", "0")
                j.set("armature", "0")
                continue
            j.set("armature", fmt(ARMATURE))
            j.set("limited", "true")
    actuator = ET.SubElement(root, "actuator")
    for j in root.find("worldbody").iter("joint"):
        if j.get("type") == "free":
            continue
        name = j.get("name")
        kp, kv = GAINS[joint_group(name)]
        frc = j.get("actuatorfrcrange")
        ET.SubElement(actuator, "position", name=name, joint=name, kp=fmt(kp), kv=fmt(kv),
                      ctrllimited="true", ctrlrange=j.get("range"), forcelimited="true", forcerange=frc)
    return root


def write_xml(root: ET.Element, path: Path, header: str) -> None:
    ET.indent(root, space="  ")
    text = ET.tostring(root, encoding="unicode")
    path.write_text(f"<!-- {header} -->\n{text}\n")


# ----------------------------------------------------------------------------- scenes


def env_geom(parent, name, size, pos, rgba="0.55 0.55 0.5 1", **kw):
    return ET.SubElement(parent, "geom", name=name, type="box", size=fmtv(size), pos=fmtv(pos),
                         contype=str(ENV_CONTYPE), conaffinity=str(ENV_CONAFFINITY), rgba=rgba, **kw)


def scene_root(model_file: str, name: str) -> tuple[ET.Element, ET.Element]:
    root = ET.Element("mujoco", model=name)
    ET.SubElement(root, "include", file=model_file)
    vis = ET.SubElement(root, "visual")
    ET.SubElement(vis, "headlight", diffuse="0.6 0.6 0.6", ambient="0.3 0.3 0.3", specular="0 0 0")
    ET.SubElement(vis, "rgba", haze="0.15 0.25 0.35 1")
    ET.SubElement(vis, "global", azimuth="120", elevation="-20", offwidth="1280", offheight="720")
    asset = ET.SubElement(root, "asset")
    ET.SubElement(asset, "texture", name="grid", type="2d", builtin="checker", rgb1="0.75 0.75 0.75",
                  rgb2="0.6 0.6 0.6", width="512", height="512", mark="edge", markrgb="0.5 0.5 0.5")
    ET.SubElement(asset, "material", name="grid", texture="grid", texrepeat="4 4", texuniform="true",
                  reflectance="0")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", name="sun", pos="0 0 3", dir="0 0 -1", directional="true",
                  diffuse="0.5 0.5 0.5")
    ET.SubElement(world, "geom", name="floor", type="plane", size="0 0 0.05", material="grid",
                  contype=str(ENV_CONTYPE), conaffinity=str(ENV_CONAFFINITY), friction="1 0.005 0.0001")
    ET.SubElement(world, "camera", name="track", mode="trackcom", pos="0.3 -2.4 0.8", xyaxes="1 0 0 0 0.3 1")
    return root, world


def add_stairs(world, x0, riser, tread, n, platform, width=1.0, prefix="stair"):
    """Solid blocks from the floor: step k (1..n) spans x in [x0+(k-1) tread, x0+k tread], top at k riser,
    then a platform of length `platform` at the height of the last step."""
    for k in range(1, n + 1):
        h = k * riser
        xc = x0 + (k - 0.5) * tread
        env_geom(world, f"{prefix}{k}", [tread / 2, width / 2, h / 2], [xc, 0.0, h / 2],
                 rgba="0.55 0.55 0.5 1" if k % 2 else "0.45 0.45 0.42 1")
    h = n * riser
    xs = x0 + n * tread
    env_geom(world, f"{prefix}_platform", [platform / 2, width / 2, h / 2], [xs + platform / 2, 0.0, h / 2])


# ----------------------------------------------------------------------------- home keyframe


def home_pose(model: mujoco.MjModel, tol: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """Standing pose: pelvis at HOME_PELVIS_HEIGHT, upright, soles flat at z=0 below the hips."""
    data = mujoco.MjData(model)
    q = np.zeros(model.nq)
    q[:3] = [0.0, 0.0, HOME_PELVIS_HEIGHT]
    q[3] = 1.0

    def qadr(name):
        return model.jnt_qposadr[model.joint(name).id]

    # analytic sagittal guess (thigh L1, shank L2, vertical hip-ankle distance)
    l1, l2 = 0.1024 + 0.1234, 0.201
    d = HOME_PELVIS_HEIGHT - SOLE_BELOW_ANKLE
    a = math.acos((l1**2 + d**2 - l2**2) / (2 * l1 * d))
    b = math.acos((l2**2 + d**2 - l1**2) / (2 * l2 * d))
    for s in "LR":
        q[qadr(s + "HipSag")] = -a
        q[qadr(s + "KneeSag")] = a + b
        q[qadr(s + "AnkSag")] = -b
        sign = 1.0 if s == "L" else -1.0
        for j, v in HOME_ARMS.items():
            q[qadr(s + j)] = sign * v if j in ("ShLat", "ShYaw") else v
    # Newton steps on the site Jacobians (position and orientation of each sole)
    for s, site in (("L", "l_sole"), ("R", "r_sole")):
        sid = model.site(site).id
        target = np.array([0.0, HIP_HALF_WIDTH if s == "L" else -HIP_HALF_WIDTH, 0.0])
        dofs = [model.jnt_dofadr[model.joint(s + j).id] for j in LEG]
        qadrs = [qadr(s + j) for j in LEG]
        jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        for _ in range(50):
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            rmat = data.site_xmat[sid].reshape(3, 3)
            e_pos = target - data.site_xpos[sid]
            e_rot = -0.5 * np.array([rmat[2, 1] - rmat[1, 2], rmat[0, 2] - rmat[2, 0], rmat[1, 0] - rmat[0, 1]])
            err = np.concatenate([e_pos, e_rot])
            if np.linalg.norm(err) < tol:
                break
            mujoco.mj_jacSite(model, data, jacp, jacr, sid)
            jac = np.vstack([jacp[:, dofs], jacr[:, dofs]])
            q[qadrs] += np.linalg.solve(jac, err)
        else:
            raise RuntimeError(f"leg IK did not converge for {site}: |err| = {np.linalg.norm(err):.3g}")
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            lo, hi = model.jnt_range[j]
            assert lo <= q[model.jnt_qposadr[j]] <= hi, model.joint(j).name
    ctrl = np.array([q[model.jnt_qposadr[model.actuator_trnid[i, 0]]] for i in range(model.nu)])
    return q, ctrl


def add_keyframe(root: ET.Element, qpos: np.ndarray, ctrl: np.ndarray) -> None:
    kf = ET.SubElement(root, "keyframe")
    ET.SubElement(kf, "key", name="home", qpos=fmtv(qpos, 10), ctrl=fmtv(ctrl, 10))


# ----------------------------------------------------------------------------- driver


def build_model(urdf: Path, capsules_dir: Path, feet: str, capsule_frame: str) -> ET.Element:
    urdf_xml, geoms = preprocess_urdf(urdf)
    capsules = load_capsules(capsules_dir)
    raw = save_last_xml(mujoco.MjModel.from_xml_string(urdf_xml))
    decorated = decorate_raw(raw, geoms, capsules, feet, capsule_frame)
    fused = save_last_xml(mujoco.MjModel.from_xml_string(decorated))
    return finish_model(fused, feet)


HERE = Path(__file__).resolve().parent
SOURCE = HERE / "source"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--urdf", type=Path, default=SOURCE / "coman.urdf", help="default: source/coman.urdf")
    parser.add_argument("--capsules", type=Path, default=SOURCE / "capsules", help="default: source/capsules")
    parser.add_argument("--out", type=Path, default=HERE, help="default: this folder")
    parser.add_argument("--capsule-frame", choices=["link", "mesh"], default="link",
                        help="frame of the .capsule poses (upstream: link frame)")
    args = parser.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    header = (f"Generated by derive_mjcf.py from coman.urdf with MuJoCo {mujoco.__version__}; "
              "do not edit, regenerate")
    for feet, fname in (("box", "model.xml"), ("point", "model_point_feet.xml")):
        write_xml(build_model(args.urdf, args.capsules, feet, args.capsule_frame), out / fname, header)

    scenes = {
        "scene.xml": ("model.xml", "coman_scene", None),
        "scene_point_feet.xml": ("model_point_feet.xml", "coman_scene_point_feet", None),
        "scene_stairs.xml": ("model.xml", "coman_scene_stairs", "stairs"),
        "scene_passage.xml": ("model_point_feet.xml", "coman_scene_passage", "passage"),
    }
    homes = {}
    for fname, (model_file, name, terrain) in scenes.items():
        root, world = scene_root(model_file, name)
        if terrain == "stairs":
            # 4 risers of 0.05 m, treads of 0.5 m (two 0.25 m steps per stair for a 0.2 m foot
            # spanning [-0.07, 0.13] about the ankle), first riser at x = 0.15 m, 1.0 m platform
            add_stairs(world, 0.15, 0.05, 0.5, 4, 1.0)
        elif terrain == "passage":
            # ceiling: underside at z = 0.91 m over x in [0.4, 1.6] m, 1.0 m wide, 0.05 m thick
            env_geom(world, "ceiling", [0.6, 0.5, 0.025], [1.0, 0.0, 0.91 + 0.025], rgba="0.6 0.45 0.35 0.8")
            # one 2 cm step at x = 2.0 m onto a platform that lasts the scenario (x in [2.0, 7.0] m,
            # 3 m wide): the robot must not walk off an edge its terrain map does not have
            env_geom(world, "step", [2.5, 1.5, 0.01], [4.5, 0.0, 0.01])
        if model_file not in homes:
            tmp = out / f".{fname}.tmp"
            write_xml(root, tmp, header)
            try:
                model = mujoco.MjModel.from_xml_path(str(tmp))
            finally:
                tmp.unlink()
            homes[model_file] = home_pose(model)
        add_keyframe(root, *homes[model_file])
        write_xml(root, out / fname, header)
        model = mujoco.MjModel.from_xml_path(str(out / fname))
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        mujoco.mj_forward(model, data)
        for s in ("l_sole", "r_sole"):
            z = data.site(s).xpos[2]
            assert abs(z) < 1e-4, (fname, s, z)
        print(f"{fname}: nq={model.nq} nu={model.nu} ngeom={model.ngeom} mass={model.body_subtreemass[1]:.4f} kg")
    q, _ = homes["model.xml"]
    model = mujoco.MjModel.from_xml_path(str(out / "scene.xml"))
    print("home [rad]:", " ".join(f"{n}={q[model.jnt_qposadr[model.joint(n).id]]:.5f}"
                   for n in ("LHipSag", "LKneeSag", "LAnkSag", "RHipSag", "RKneeSag", "RAnkSag")))


if __name__ == "__main__":
    main()
