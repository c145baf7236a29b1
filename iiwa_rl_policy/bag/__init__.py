"""rosbag2-compatible MCAP bags, written and read without rclpy.

A bag is a directory holding ``metadata.yaml`` (rosbag2 format version 9, storage ``mcap``)
and one ``<bag>_0.mcap`` file: ``ros2msg`` schemas (the ``.msg`` text with every dependency
appended the way rosbag2 does it), ``cdr`` message encoding, zstd-compressed chunks.

Everything here takes messages that are already serialized (CDR bytes, as a raw rclpy
subscription delivers them), ROS type names (``sensor_msgs/msg/JointState``) and times in
**nanoseconds** (Unix epoch for the recorder's receive times). The recorder and replayer
nodes (``iiwa_rl_policy.bag.recorder`` / ``.replayer``) are the only parts that touch rclpy.

Crash safety: chunks are closed when they reach ``chunk_size`` bytes (uncompressed) or
``flush_interval_s`` after their first message, and each closed chunk is flushed to the OS,
so a writer killed with SIGKILL loses only its open chunk (well under a second of data with
the defaults). ``metadata.yaml`` is written by ``close()``; a bag without it, or with a
truncated ``.mcap``, raises ``IncompleteBagError`` on reading and is repaired by
``recover()``, which keeps every complete chunk.

Modules: ``errors``, ``schema`` (message definitions), ``qos``, ``metadata``
(``metadata.yaml``), ``writer``, ``reader``, ``recovery``. Everything public is
re-exported here: ``from iiwa_rl_policy import bag; bag.BagWriter(...)``.
"""

from __future__ import annotations

from .errors import (  # noqa: F401
    BagError,
    MessageDefinitionError,
    IncompleteBagError,
)
from .schema import (  # noqa: F401
    SCHEMA_ENCODING,
    normalize_type,
    share_directories,
    message_definition,
    type_description_hash,
)
from .qos import (  # noqa: F401
    qos_profile,
    publisher_qos,
    subscription_qos,
)
from .metadata import (  # noqa: F401
    ROSBAG2_VERSION,
    STORAGE_ID,
    SERIALIZATION_FORMAT,
    METADATA_FILE,
    TopicInfo,
    BagInfo,
    FileStats,
    metadata_document,
)
from .writer import (  # noqa: F401
    DEFAULT_CHUNK_SIZE,
    DEFAULT_FLUSH_INTERVAL_S,
    McapWriter,
    BagWriter,
)
from .reader import (  # noqa: F401
    MCAP_MAGIC,
    BagMessage,
    bag_info,
    read_messages,
)
from .recovery import (  # noqa: F401
    RecoveryReport,
    recover,
)

__all__ = [
    "BagError",
    "MessageDefinitionError",
    "IncompleteBagError",
    "SCHEMA_ENCODING",
    "normalize_type",
    "share_directories",
    "message_definition",
    "type_description_hash",
    "qos_profile",
    "publisher_qos",
    "subscription_qos",
    "ROSBAG2_VERSION",
    "STORAGE_ID",
    "SERIALIZATION_FORMAT",
    "METADATA_FILE",
    "TopicInfo",
    "BagInfo",
    "FileStats",
    "metadata_document",
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_FLUSH_INTERVAL_S",
    "McapWriter",
    "BagWriter",
    "MCAP_MAGIC",
    "BagMessage",
    "bag_info",
    "read_messages",
    "RecoveryReport",
    "recover",
]
