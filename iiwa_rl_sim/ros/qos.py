"""The QoS profiles the nodes, their clients and the tools share (one table)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Latched topics (``/curriculum/goal``, ``/curriculum/stage``, ``/policy/enabled``, the
#: policy node's parameters' echo ...): reliable, transient-local, keep-last 1, so a
#: subscriber that joins late still gets the current value at once. A subscriber must
#: ask for transient-local too, or it gets only later samples.
LATCHED_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)

#: ``/curriculum/episode``: reliable, transient-local with the last 100 results (a
#: curriculum window), so a subscriber that joins late — ``iiwa-rl up``'s monitor, a
#: recorder, a test whose reader the node's writer has not matched yet — still gets every
#: recent episode. A volatile subscriber is compatible and gets only new ones.
EPISODE_QOS = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)

#: Every service of the three nodes (and the curriculum node's ``/sim/reset`` client):
#: reliable, volatile, keep-last **1000**, as ROS's own parameter services
#: (``qos_profile_parameters``). A service's request reader keeps only ``depth`` requests
#: that the node has not taken yet; with the default (``qos_profile_services_default``,
#: depth 10) the 11th of a burst of concurrent calls pushed the oldest out, silently, and
#: its caller waited forever (1 client x 50 calls: 10 answered). 1000 answers any burst a
#: trainer, a test or a person sends (100 concurrent calls are tested) at a bounded cost;
#: keep-last rather than keep-all, so a client that stops reading its replies can never
#: block the node's callbacks (the sim's physics tick). A *client* with many calls in flight
#: needs the same depth for its replies: use this profile for it too.
SERVICE_QOS = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)

#: :class:`~iiwa_rl_sim.ros.node.LatestSample`'s subscriptions: keep-last 1, reliable
#: (DDS overwrites older samples; the owner takes the newest when it wants one).
LATEST_SAMPLE_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)

#: The 240 Hz sample streams (``/joint_states``, ``/ee_position``): reliable, volatile,
#: keep-last **1000** (4.2 s of samples) on the sim's writers and on the readers that act on
#: every sample — the policy node places its actions on a grid of sample stamps, the
#: curriculum node counts dwell samples — and so on a recorder's readers (``iiwa-rl record``
#: asks for at least the offered depth). A reader whose process is starved of CPU for
#: longer than depth / 240 Hz loses the oldest samples it has not taken (Fast DDS's
#: receive threads keep acknowledging; the reader's keep-last queue drops). With keep-last
#: 10 (42 ms), then 100 (0.42 s), a bag replayed into a fresh policy node while both cores
#: were busy failed to reproduce the recorded commands: the recorder or the recorded node
#: had lost 4 to 20 samples at the start of the first episode, while the policy node was
#: starting (a lost grid sample changes every later action of a policy that feeds back its
#: previous action). Backlogged samples are cheap to take (only every 4th runs the
#: actor), the sim applies the newest command, and 1000 samples are ~0.4 MB a reader.
SAMPLE_STREAM_QOS = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.VOLATILE)
