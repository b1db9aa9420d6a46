"""A randomised episode's conditions applied to the simulated COMAN (``randomize=...``).

:class:`Perturbation` keeps the nominal values of what it changes and writes one
:class:`~ipf_env.core.randomization.Conditions` into the *simulated* model at each reset; the
controller keeps its own nominal copy (:mod:`ipf_env.coman.sensing`). What a draw changes:

* a payload on the torso, a point mass ``payload x total mass`` at ``payload_offset`` (torso frame,
  horizontal) from the torso's CoM; a negative payload takes mass off the torso. The torso's CoM
  moves to the combined one and its inertia scales with its mass;
* each body's mass and inertia by its own factor (``link_mass``);
* the sliding friction of the feet and the floor (MuJoCo takes the larger of a pair: both are set);
* the actuators' torque limits and the joints' damping by one factor each;
* the floor's tilt about x and y (the plane rotates about the world origin, near the feet).

``mj_setConst`` then recomputes the model's derived constants (subtree masses, ...); it uses the
data as scratch, so the caller resets the data after :meth:`Perturbation.apply`.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ipf_env.coman.model import ComanIndex
from ipf_env.core.randomization import Conditions

__all__ = ["Perturbation"]


class Perturbation:
    """Applies conditions to ``model`` (the simulated robot) and restores its nominal values."""

    FIELDS = ("body_mass", "body_inertia", "body_ipos", "geom_friction", "actuator_forcerange", "dof_damping",
              "geom_quat")

    def __init__(self, model: mujoco.MjModel, index: ComanIndex) -> None:
        self.m = model
        self.ix = index
        self._nominal = {f: getattr(model, f).copy() for f in self.FIELDS}
        self.total_mass = float(model.body_subtreemass[index.root_body])
        feet = np.concatenate([index.foot_geoms["L"], index.foot_geoms["R"]])
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self._floor = floor
        self._friction_geoms = np.append(feet, floor) if floor >= 0 else feet
        self.n_bodies = model.nbody - 1  # the world body has no mass

    def apply(self, c: Conditions, data: mujoco.MjData) -> None:
        """Write ``c`` into the model (from its nominal values), then its derived constants."""
        m, nom = self.m, self._nominal
        for f in self.FIELDS:
            getattr(m, f)[:] = nom[f]
        if c.link_mass:
            if len(c.link_mass) != self.n_bodies:
                raise ValueError(f"conditions.link_mass has {len(c.link_mass)} factors; the model has "
                                 f"{self.n_bodies} bodies")
            k = np.asarray(c.link_mass)
            m.body_mass[1:] *= k
            m.body_inertia[1:] *= k[:, None]
        torso = self.ix.torso_body
        if c.payload:
            mass = float(m.body_mass[torso])
            added = c.payload * self.total_mass
            if mass + added <= 0.05 * mass:
                raise ValueError(f"conditions.payload = {c.payload} takes {-added:.2f} kg off a torso of {mass:.2f} kg")
            where = m.body_ipos[torso] + np.array([*c.payload_offset, 0.0])
            m.body_ipos[torso] = (mass * m.body_ipos[torso] + added * where) / (mass + added)
            m.body_inertia[torso] *= (mass + added) / mass
            m.body_mass[torso] = mass + added
        if c.friction is not None:
            m.geom_friction[self._friction_geoms, 0] = c.friction
        m.actuator_forcerange[:] *= c.torque_limit
        m.dof_damping[:] *= c.damping
        if self._floor >= 0 and any(c.floor_tilt):
            rx, ry = c.floor_tilt
            qx = np.array([math.cos(rx / 2), math.sin(rx / 2), 0.0, 0.0])
            qy = np.array([math.cos(ry / 2), 0.0, math.sin(ry / 2), 0.0])
            q = np.zeros(4)
            mujoco.mju_mulQuat(q, qy, qx)
            m.geom_quat[self._floor] = q
        mujoco.mj_setConst(m, data)
