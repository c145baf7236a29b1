# curriculum_node parameters (ros2 run iiwa_rl_curriculum curriculum_node --ros-args --params-file config/curriculum.yaml)
curriculum:
  ros__parameters:
    goal_center: [0.6, 0.0, 0.35]           # m, g_c
    stage_half_extents: [0.02, 0.05, 0.02,   # m, R1 (x, y, z)
                         0.05, 0.15, 0.075,  # m, R2
                         0.10, 0.30, 0.15]   # m, R3 (full workspace)
    distance_threshold: 0.05      # m, success radius
    min_start_distance: 0.05      # m; goals closer than this to the home EE are re-drawn
    max_episode_steps: 500        # policy steps before an episode fails
    policy_hz: 60.0               # Hz; time limit = max_episode_steps / policy_hz = 8.33 s of sim time
    home_pose: [0.0, 0.621, 0.0, -1.4768, 0.0, 0.9212, 0.0]   # rad (for the home EE)
    window: 100                   # episodes in the rolling success window
    threshold: 0.8                # mean success in a full window that advances the stage
    stage: 1                      # starting stage (1..3)
    seed: -1                      # goal generator seed; -1 = random
    hold_time: 0.0                # s of sim time an episode runs on after the first reach (0 = ends there)
    judge: true                   # judge episodes from /ee_position; false = outcomes on /curriculum/outcome
    reset_sim: true               # call sim_reset_service before each new goal
    sim_reset_service: /sim/reset
    wait_for_commands: true       # judge nothing until the first /effort_controller/commands (then reset the sim)
    frame_id: world               # frame of /curriculum/goal
    use_sim_time: true            # stamp goals in sim time (the sim's /clock), as the samples are
    executor: events              # events | single
