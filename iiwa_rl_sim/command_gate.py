"""Effort commands on their way to the actuator, without ROS: validation and the gate.

* :func:`validate_command`: 7 finite values in N·m, or a :class:`CommandError` that says
  why (nothing reaches the physics); over the torque limit is counted, not refused (the
  actuator clips it, once).
* :class:`CommandGate`: the free-running sim's command in force — a valid command is
  held, one older than ``command_timeout`` is replaced by zero torque.
* :class:`LogThrottle`: at most one log line per period, counting the ones held back (far
  cheaper than rclpy's ``throttle_duration_sec``, which inspects the caller's frame and
  source file on every call, ~0.1-0.4 ms here).

Units: N·m, s.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from iiwa_rl_sim.config import NUM_JOINTS

class CommandError(ValueError):
    """An effort command that cannot be applied (the message says why)."""


def validate_command(values: Sequence[float], max_torque: float | np.ndarray) -> tuple[np.ndarray, bool]:
    """Check an effort command (the actuator clips it, once: :mod:`iiwa_rl_sim.actuation`).

    Args:
        values: the command, N·m; must be 7 finite numbers.
        max_torque: the torque limit, N·m: one for every joint, or (7,) per joint
            (``SimConfig.torque_limit``).

    Returns:
        The command (7,) float64, and whether it exceeds the limit (and will be clipped).

    Raises:
        CommandError: wrong length or a NaN/inf value (nothing reaches the physics).
    """
    tau = np.asarray(values, dtype=np.float64).reshape(-1)
    if tau.shape != (NUM_JOINTS,):
        raise CommandError(f"effort command must have {NUM_JOINTS} values (N·m), got {tau.size}")
    if not np.all(np.isfinite(tau)):
        raise CommandError(f"effort command must be finite, got {tau.tolist()}")
    return tau, bool(np.any(np.abs(tau) > max_torque))


class CommandGate:
    """The torque the free-running simulator applies, from the commands it was sent.

    * a valid command is held (the actuator clips it to ±``max_torque``);
    * an invalid one (wrong length, NaN/inf) is rejected: the previous command stays in
      force (and still ages);
    * a command older than ``timeout`` s is replaced by zero torque (the arm then falls
      under gravity, damped: a "limp" stop, the safe choice for a torque-controlled arm
      with no brakes in simulation).

    Times are steady-clock seconds given by the caller.
    """

    def __init__(self, max_torque: float | np.ndarray, timeout: float) -> None:
        self.max_torque = max_torque if isinstance(max_torque, np.ndarray) else float(max_torque)
        self.timeout = timeout
        self._tau = np.zeros(NUM_JOINTS)
        self._zero = np.zeros(NUM_JOINTS)  # one object: the caller can tell a new command by identity
        self._zero.setflags(write=False)
        self._stamp: float | None = None
        self.accepted = 0
        self.rejected = 0
        self.clipped = 0

    @property
    def timeout(self) -> float:
        return self._timeout

    @timeout.setter
    def timeout(self, value: float) -> None:
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"command_timeout must be > 0 s, got {value!r}")
        self._timeout = float(value)

    def submit(self, values: Sequence[float], now: float) -> bool:
        """Offer a command received at ``now``; returns True if it exceeds the torque limit.

        Raises CommandError if it is rejected (the caller logs it)."""
        try:
            tau, clipped = validate_command(values, self.max_torque)
        except CommandError:
            self.rejected += 1
            raise
        self._tau, self._stamp = tau, now
        self.accepted += 1
        self.clipped += clipped
        return clipped

    def torque(self, now: float) -> np.ndarray:
        """The torque to command at ``now``, N·m (7,): the last command, or zero if stale
        (the same array object until the command changes)."""
        if self.is_stale(now):
            return self._zero
        return self._tau

    def is_stale(self, now: float) -> bool:
        return self._stamp is None or now - self._stamp > self._timeout

    def age(self, now: float) -> float:
        """Seconds since the last valid command (inf if none)."""
        return math.inf if self._stamp is None else now - self._stamp

    def clear(self) -> None:
        """Forget the held command (after a reset)."""
        self._tau, self._stamp = np.zeros(NUM_JOINTS), None


class LogThrottle:
    """Lets one log line through per ``period`` s and counts the ones it held back.

    ``due(now)`` returns None while a line would be too soon (and counts it), else the
    number held back since the last line that went out (0 the first time)::

        if (held := throttle.due(time.monotonic())) is not None:
            log(f"command rejected ({held} more since the last report)")
    """

    def __init__(self, period: float = 1.0) -> None:
        if not period >= 0:
            raise ValueError(f"period must be >= 0 s, got {period!r}")
        self.period = float(period)
        self._last = -math.inf
        self._held = 0

    def due(self, now: float) -> int | None:
        if now - self._last < self.period:
            self._held += 1
            return None
        held, self._last, self._held = self._held, now, 0
        return held


__all__ = ["CommandError", "CommandGate", "LogThrottle", "validate_command"]
