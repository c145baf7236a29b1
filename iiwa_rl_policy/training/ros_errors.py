"""The ROS transport's error (its own module, so the env and each of its parts raise one class)."""


class RosTransportError(RuntimeError):
    """The sim node did not answer, answered out of order, or is out of sync."""
