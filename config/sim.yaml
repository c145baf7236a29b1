# sim_node parameters (ros2 run iiwa_rl_sim sim_node --ros-args --params-file config/sim.yaml)
# Physics settings mirror iiwa_rl_sim.config.SimConfig (defaults = SimConfig()); they are
# read-only while the node runs. See docs/FIDELITY.md for why each default was chosen.
sim:
  ros__parameters:
    mode: free_run                # free_run (240 Hz timer) | lockstep (one policy step per command)
    command_timeout: 0.05         # s; older commands are replaced by zero torque (free_run)
    seed: -1                      # domain-randomization seed of the free-running sim; -1 = random
    max_catch_up: 8               # physics steps one late timer tick may catch up
    frame_id: world               # frame of /ee_position (the robot base is at the origin)
    gui: false                    # open PyBullet's GUI (needs a display)
    executor: events              # events (rclpy.experimental.EventsExecutor) | single
    physics_hz: 240.0             # Hz
    policy_hz: 60.0               # Hz; physics_hz / policy_hz = substeps per lock-step command
    max_torque: 300.0             # N·m; every command is clipped to ±max_torque
    joint_damping: 0.1            # N·m·s/rad (URDF: 0.5, unstable on joint 7)
    max_joint_velocity: 10.0      # rad/s (URDF limit; PyBullet default 100)
    joint_limit_force: 0.0        # N·m; 0 = PyBullet's default joint-limit constraint
    joint_friction: 0.0           # N·m Coulomb joint friction; 0 = none (paper)
    home_pose: [0.0, 0.621, 0.0, -1.4768, 0.0, 0.9212, 0.0]   # rad
    gravity: -9.81                # m/s²
    load_floor: true              # load plane.urdf
    randomize: true               # domain randomization at every reset
    mass_scale_range: [0.9, 1.1]  # link-mass scale U[low, high]
    mass_scale_per_link: false    # one scale per link instead of one for the arm
    lateral_friction_range: [0.5, 1.2]  # contact friction U[low, high]
    gravity_compensation: false   # add the nominal arm's gravity torque to every command (as the real iiwa's torque mode)
