"""The 7-DoF arm: the Franka Panda URDF shipped in the installed pybullet wheel.

Nothing is downloaded: the URDF and its OBJ meshes come from `pybullet_data/franka_panda`.
The tools in this project are mounted on the flange through a force/torque sensor, so the
gripper (hand, fingers, grasp target) is removed; the flange `panda_link8` is the mount.
Massless links are given no inertial so Drake does not reject them.
"""
from __future__ import annotations

import functools
import os
import xml.etree.ElementTree as ET

import numpy as np

JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
FLANGE = "panda_link8"
BASE = "panda_link0"
_DROP_LINKS = {"panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_grasptarget"}
# A comfortable elbow-up configuration (inside the limits) used as IK seed and start pose.
HOME_Q = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785])


def data_dir() -> str:
    try:
        import pybullet_data
    except ImportError as e:  # pragma: no cover - part of the pinned stack
        raise ImportError("psag.robot needs the pybullet wheel for the Panda URDF "
                          "(pybullet_data/franka_panda); run scripts/setup.sh") from e
    d = os.path.join(pybullet_data.getDataPath(), "franka_panda")
    if not os.path.isfile(os.path.join(d, "panda.urdf")):
        raise FileNotFoundError(f"Panda URDF not found at {d}/panda.urdf")
    return d


@functools.lru_cache(maxsize=1)
def arm_urdf() -> str:
    """URDF text of the arm up to the flange, meshes as package://meshes/..."""
    root = ET.parse(os.path.join(data_dir(), "panda.urdf")).getroot()
    for link in list(root.findall("link")):
        if link.get("name") in _DROP_LINKS:
            root.remove(link)
            continue
        inertial = link.find("inertial")
        if inertial is not None and float(inertial.find("mass").get("value")) <= 0.0:
            link.remove(inertial)
    for joint in list(root.findall("joint")):
        if joint.find("child").get("link") in _DROP_LINKS:
            root.remove(joint)
            continue
        sc = joint.find("safety_controller")
        if sc is not None:
            joint.remove(sc)
    return ET.tostring(root, encoding="unicode")


def joint_limits() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(q_lower, q_upper, velocity_limit, effort_limit) of the 7 joints from the URDF."""
    root = ET.fromstring(arm_urdf())
    lo, hi, vel, eff = [], [], [], []
    by_name = {j.get("name"): j for j in root.findall("joint")}
    for name in JOINTS:
        lim = by_name[name].find("limit")
        lo.append(float(lim.get("lower")))
        hi.append(float(lim.get("upper")))
        vel.append(float(lim.get("velocity")))
        eff.append(float(lim.get("effort")))
    return np.array(lo), np.array(hi), np.array(vel), np.array(eff)


def add_arm(plant, name: str, X_WBase, with_actuators: bool = True):
    """Add one arm as model instance `name`, base welded to the world at X_WBase.

    The pybullet URDF carries no transmissions, so the actuators (with the URDF effort limits)
    are added here. Returns the model instance.
    """
    from pydrake.multibody.parsing import Parser

    parser = Parser(plant, name)
    parser.package_map().Add("meshes", os.path.join(data_dir(), "meshes"))
    (model,) = parser.AddModelsFromString(arm_urdf(), "urdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(BASE, model), X_WBase)
    if with_actuators:
        _, _, _, effort = joint_limits()
        for jname, e in zip(JOINTS, effort):
            joint = plant.GetJointByName(jname, model)
            plant.AddJointActuator(f"{name}_{jname}", joint, float(e))
    return model
