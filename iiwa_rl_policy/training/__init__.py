"""Training the policy: the run (:mod:`.trainer`), the model of its algorithm
(:mod:`.algorithms`), where it came from (:mod:`.provenance`), its callback and penalty schedule
(:mod:`.callbacks`), HER (:mod:`.her`), evaluation (:mod:`.evaluation`, :mod:`.metrics`,
:mod:`.models`), scripted rollouts (:mod:`.rollout`), the run's config (:mod:`.config`) and
the env over ROS (:mod:`.ros_env`, with its parts ``ros_*``). Nothing in the policy core imports this package."""
