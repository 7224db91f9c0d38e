"""The force/torque sensor: Drake's reaction force at the weld between flange and tool.

The weld's reaction is the spatial force the flange exerts on the tool. The tool's own balance,
    F_flange + F_env + F_gravity = d/dt (spatial momentum),
gives the wrench the environment (the material) exerts on the tool, which is what the sensor
reports after the usual gravity and inertia compensation. Reported in the world frame, at the
tool frame's origin (the point the MPM engine reports its wrench about): [force, torque].
A discrete plant reports the weld's reaction once it has taken a step: at t = 0 the reading is
only the uncompensated tool weight (the hybrid controller's first update comes one period later).
"""
from __future__ import annotations

import numpy as np


def environment_wrench(F_joint_W_at_To, mass: float, p_ToCom_W, a_com_W, gravity_W,
                       inertia_rate_W=np.zeros(3)) -> np.ndarray:
    """Wrench [f, tau] on the tool by the environment from the weld's reaction (both at the tool
    origin, world frame): F_env = d(momentum)/dt - F_joint - F_gravity."""
    f_joint = np.asarray(F_joint_W_at_To.translational())
    t_joint = np.asarray(F_joint_W_at_To.rotational())
    f_grav = mass * np.asarray(gravity_W)
    f_inertial = mass * np.asarray(a_com_W)
    f = f_inertial - f_joint - f_grav
    # Moment about the tool origin of the forces acting at the centre of mass.
    tau = np.cross(p_ToCom_W, f_inertial - f_grav) + np.asarray(inertia_rate_W) - t_joint
    return np.concatenate([f, tau])


def make_ft_sensor(plant, sensor_joint, tool_body):
    """LeafSystem with inputs `reaction_forces`, `body_poses`, `body_spatial_accelerations`
    (the plant's ports) and output `wrench` (6: force, torque of the environment on the tool)."""
    from pydrake.common.value import AbstractValue
    from pydrake.multibody.math import SpatialAcceleration, SpatialForce
    from pydrake.math import RigidTransform
    from pydrake.systems.framework import LeafSystem

    M_To_T = tool_body.default_spatial_inertia()      # about the tool origin, tool frame
    mass = float(tool_body.default_mass())
    p_ToCom_T = np.asarray(tool_body.default_com())
    I_T = M_To_T.CalcRotationalInertia().CopyToFullMatrix3()
    gravity = np.asarray(plant.gravity_field().gravity_vector())
    X_T_Jc = sensor_joint.frame_on_child().GetFixedPoseInBodyFrame()
    joint_index = int(sensor_joint.index())
    body_index = int(tool_body.index())

    class FTSensor(LeafSystem):
        def __init__(self):
            super().__init__()
            self.reaction_in = self.DeclareAbstractInputPort("reaction_forces", AbstractValue.Make([SpatialForce()]))
            self.poses_in = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
            self.acc_in = self.DeclareAbstractInputPort("body_spatial_accelerations",
                                                        AbstractValue.Make([SpatialAcceleration()]))
            self.DeclareVectorOutputPort("wrench", 6, self._calc)

        def _calc(self, context, output):
            F_C_Jc = self.reaction_in.Eval(context)[joint_index]
            X_WT = self.poses_in.Eval(context)[body_index]
            A_WT = self.acc_in.Eval(context)[body_index]
            R_WT = X_WT.rotation()
            R_WJc = R_WT.multiply(X_T_Jc.rotation())
            F_Jc_W = F_C_Jc.Rotate(R_WJc)          # spatial force at Jc, world frame
            p_JcTo_W = R_WT.multiply(-X_T_Jc.translation())
            F_To_W = F_Jc_W.Shift(p_JcTo_W)        # same force system about the tool origin
            p_ToCom_W = R_WT.multiply(p_ToCom_T)
            alpha, a_To = np.asarray(A_WT.rotational()), np.asarray(A_WT.translational())
            # Acceleration of the centre of mass (the centripetal term is negligible at tool rates).
            a_com = a_To + np.cross(alpha, p_ToCom_W)
            I_W = R_WT.matrix() @ I_T @ R_WT.matrix().T
            I_com_W = I_W - mass * (np.dot(p_ToCom_W, p_ToCom_W) * np.eye(3) - np.outer(p_ToCom_W, p_ToCom_W))
            output.SetFromVector(environment_wrench(F_To_W, mass, p_ToCom_W, a_com, gravity, I_com_W @ alpha))

    return FTSensor()
