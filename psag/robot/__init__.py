"""Dual-arm robot station in Drake: scenarios, IK, hybrid motion-force control, MPM co-simulation.

The execution stage of the paper (PSAG-to-Real Transfer, equation 2) as a library that the
`execute` stage drives. Modules:
    config        typed frozen config of the `robot` params section
    panda         the 7-DoF arm description (Franka Panda URDF shipped in the pybullet wheel)
    geometry      poses and shapes shared by the Drake station and the MPM world
    scenario      station described as data (scenarios/*.yaml): arms, tools, fixtures, who holds what
    station       builds the Drake MultibodyPlant/SceneGraph of a scenario
    ik            pose IK (joint limits, arm-arm collision avoidance) and differential IK
    plan          a tool's planned trajectory (p_sim, f_sim)
    hybrid        equation 2: commanded position from planned position and force error, force limit
    sensor        force/torque reading from Drake's reaction force at the sensor weld
    cosim         Drake LeafSystem wrapping a psag.sim.Simulator (MPM world); a scenario's MPM world
    rollout       closed-loop rollout: diagram, logs, Meshcat recording
    records       rollout records: versioned Parquet schema, atomic write
    press_stroke  rolling-pin press-and-stroke on an elastic block: twin plan and execution
    report        writes reports/robot/ (figure, records, Meshcat HTML) for the press-and-stroke
"""
