"""The ROS glue every node of the stack shares (the bottom layer, beside the pure core).

- :mod:`.dds`: the loopback-only DDS environment (the one place that sets it);
- :mod:`.node`: a node's ``main()`` skeleton, the spin loop, the stop flag, the
  executors, declaring and checking parameters, :class:`~.node.LatestSample`;
- :mod:`.qos`: the QoS profiles the nodes and their clients share;
- :mod:`.launcher`: starting the nodes as processes (``ros2 run`` or ``python -m``).

Nothing here imports :mod:`iiwa_rl_curriculum` or :mod:`iiwa_rl_policy` (the import
contracts in ``.importlinter`` check it); :mod:`.dds` and :mod:`.launcher` import no rclpy.
"""
