"""Dual-arm robot station in Drake: scenarios, IK, hybrid motion-force control, MPM co-simulation.

The execution stage of the paper (PSAG-to-Real Transfer, equation 2) as a library that the
`execute` stage drives. Modules:
    config      typed frozen config of the `robot` params section
    panda       the 7-DoF arm description (Franka Panda URDF shipped in the pybullet wheel)
    scenario    station described as data (scenarios/*.yaml): arms, tools, fixtures, who holds what
    station     builds the Drake MultibodyPlant/SceneGraph of a scenario
    ik          pose IK (joint limits, arm-arm collision avoidance) and differential IK
    hybrid      equation 2: commanded position from planned position and force error, force limit
    sensor      force/torque reading from Drake's reaction force at the sensor weld
    cosim       Drake LeafSystem wrapping a psag.sim.Simulator (MPM world)
    rollout     closed-loop rollout: diagram, records to Parquet, Meshcat HTML
"""
