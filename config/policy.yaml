# policy_node parameters (ros2 run iiwa_rl_policy policy_node --model M --ros-args --params-file config/policy.yaml)
policy:
  ros__parameters:
    model: ""                     # SB3 SAC .zip; "" = models/curriculum_sac_her_deploy/best_model.zip, the bundled deploy model (--model overrides)
    policy: sac                   # sac (the trained actor) | scripted (IK + computed-torque stand-in)
    velocity_scale: -1.0          # joint-velocity factor of the observation; -1 = from the model's config, else 0.1
    # physics: -1 = the model's training config (its torque limits, substeps, rate), else
    # 300 N·m / 4 / 240 Hz; a value here is used only for a model without a config
    max_torque: -1.0              # N·m; command = max_torque · action
    decimation: -1                # physics samples per action (240 Hz / 60 Hz)
    physics_hz: -1.0              # Hz; the sim's physics rate
    trigger: samples              # samples (every `decimation` matched /joint_states + /ee_position) | timer
    rate: 60.0                    # Hz, only with trigger: timer
    input_timeout: 0.1            # s; trigger timer: older joint state / EE position -> stop commanding
    diagnostics_period: 1.0       # s between /diagnostics messages
    torch_threads: 1              # torch intra-op threads (1 = lowest latency here)
    executor: events              # events | single
