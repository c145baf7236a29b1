"""Declarative parameter tables: one :class:`ParamSpec` per node parameter — pure Python.

Each node keeps one table (``SIM_NODE_PARAMS`` in :mod:`iiwa_rl_sim.sim_params`,
``CURRICULUM_NODE_PARAMS`` in :mod:`iiwa_rl_curriculum.episodes`, ``POLICY_NODE_PARAMS``
in :mod:`iiwa_rl_policy.policy_params`). The same entry declares the ROS parameter
(default, read-only flag, the allowed range as its ``additional_constraints``; see
``iiwa_rl_sim.ros.node.declare_parameters``), checks it at start and checks it again in the node's
set-parameters callback (:func:`check_update`), so the error text is generated from it::

    parameter max_torque must be a finite number in (0, 300] N·m, got nan

The CLI's numeric options use the same specs (:func:`cli_type`). Cross-parameter rules
(``physics_hz / policy_hz`` a whole number, ``low <= high``) stay with the configs that
own them (:class:`~iiwa_rl_sim.config.SimConfig`, the scheduler).
"""

from __future__ import annotations

import array
import math
import re
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from iiwa_rl_sim.config import HOME_POSE_DEFAULT, NUM_JOINTS, ConfigError, TaskConfig, params_from_task_config

#: Kinds of parameter (the ROS type each is declared with).
KINDS = ("float", "int", "bool", "str", "floats")

_INTERVAL = re.compile(r"^\s*([\[(])\s*([^,]+?)\s*,\s*([^,]+?)\s*([\])])\s*$")


class ParamError(ConfigError):
    """A parameter value outside its spec; the message names the parameter and the range."""


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its name, kind, default and what values it accepts.

    Attributes:
        name: ROS parameter name.
        kind: ``float`` (double), ``int`` (integer), ``bool``, ``str`` or ``floats``
            (double array).
        default: value declared when none is given.
        interval: the allowed range of a number (or of every element of ``floats``) in
            interval notation, ``"(0, 300]"``; the bounds are finite, so NaN and ±inf are
            always refused.
        unit: unit of the number, for messages (``N·m``, ``s``, ``Hz``, ...).
        doc: one line: what the parameter does (the ROS descriptor's description).
        read_only: may not change while the node runs (all but the few *runtime* ones).
        special: values allowed besides ``interval``, with their meaning, e.g.
            ``((-1.0, "from the model's training config"),)``.
        choices: the allowed values of a ``str`` (empty: any string that fits ``pattern``).
        pattern: regular expression a ``str`` must match in full (None: any non-empty string
            when ``nonempty``).
        pattern_doc: how ``pattern`` reads in a message ("a ROS service name like /sim/reset").
        nonempty: a ``str`` may not be empty.
        length: the exact number of elements of ``floats`` (None: see ``per``).
        per: ``floats`` holds a non-zero multiple of this many elements (``3 per stage``).
        per_doc: what one group is ("stage").
        builtin: declared by rclpy itself (``use_sim_time``), checked but not declared here.
    """

    name: str
    kind: str
    default: Any
    interval: str = ""
    unit: str = ""
    doc: str = ""
    read_only: bool = True
    special: tuple[tuple[Any, str], ...] = ()
    choices: tuple[str, ...] = ()
    pattern: str | None = None
    pattern_doc: str = ""
    nonempty: bool = False
    length: int | None = None
    per: int | None = None
    per_doc: str = ""
    builtin: bool = False

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"{self.name}: kind must be one of {KINDS}, got {self.kind!r}")
        if self.kind in ("float", "int", "floats") and not _INTERVAL.match(self.interval):
            raise ValueError(f"{self.name}: a {self.kind} parameter needs an interval like '(0, 300]'")
        problem = self.problem(self.default)
        if problem is not None:
            raise ValueError(f"{self.name}: the default {problem}")

    # ------------------------------------------------------------------ range
    @property
    def bounds(self) -> tuple[float, float, bool, bool]:
        """(low, high, low_open, high_open) of :attr:`interval`."""
        m = _INTERVAL.match(self.interval)
        if m is None:
            raise ValueError(f"{self.name} has no interval")
        return float(m.group(2)), float(m.group(3)), m.group(1) == "(", m.group(4) == ")"

    def in_interval(self, x: float) -> bool:
        lo, hi, lo_open, hi_open = self.bounds
        if not math.isfinite(x):
            return False
        return (lo < x if lo_open else lo <= x) and (x < hi if hi_open else x <= hi)

    @property
    def runtime(self) -> bool:
        return not self.read_only

    def describe(self) -> str:
        """What the parameter must be, e.g. ``a finite number in (0, 300] N·m``."""
        unit = f" {self.unit}" if self.unit else ""
        if self.kind == "float":
            text = f"a finite number in {self.interval}{unit}"
        elif self.kind == "int":
            text = f"an integer in {self.interval}{unit}"
        elif self.kind == "bool":
            text = "true or false"
        elif self.kind == "str":
            if self.choices:
                text = "one of " + ", ".join(self.choices)
            elif self.pattern:
                text = self.pattern_doc or f"a string matching {self.pattern}"
            else:
                text = "a non-empty string" if self.nonempty else "a string"
        else:
            if self.length is not None:
                text = f"a list of {self.length} finite numbers in {self.interval}{unit}"
            else:
                per = f" per {self.per_doc}" if self.per_doc else ""
                text = f"a non-empty list of finite numbers in {self.interval}{unit}, {self.per}{per}"
        if self.special:
            text = " or ".join(f"{show(v)} ({meaning})" for v, meaning in self.special) + " or " + text
        return text

    # ------------------------------------------------------------------ checks
    def problem(self, value: Any) -> str | None:
        """None if ``value`` is allowed, else ``must be <describe()>, got <value>``."""
        if self._ok(value):
            return None
        return f"must be {self.describe()}, got {show(value)}{self._type_note(value)}"

    def check(self, value: Any) -> Any:
        """``value`` (floats as float, ``floats`` as a list) if allowed; else ParamError
        ``parameter <name> must be ..., got ...``."""
        problem = self.problem(value)
        if problem is not None:
            raise ParamError(f"parameter {self.name} {problem}")
        if self.kind == "float":
            return float(value)
        if self.kind == "floats":
            return [float(x) for x in value]
        return value

    def _ok(self, value: Any) -> bool:
        if any(_same(value, v) for v, _ in self.special):
            return True
        if self.kind == "float":
            return _is_float(value) and self.in_interval(float(value))
        if self.kind == "int":
            return _is_int(value) and self.in_interval(int(value))
        if self.kind == "bool":
            return isinstance(value, bool)
        if self.kind == "str":
            if not isinstance(value, str):
                return False
            if self.choices:
                return value in self.choices
            if self.pattern:
                return re.fullmatch(self.pattern, value) is not None
            return bool(value) or not self.nonempty
        # floats
        if not _is_sequence(value):
            return False
        items = list(value)
        if self.length is not None and len(items) != self.length:
            return False
        if self.per is not None and (len(items) == 0 or len(items) % self.per):
            return False
        return all(_is_float(x) and self.in_interval(float(x)) for x in items)

    def _type_note(self, value: Any) -> str:
        """`` (an integer; write 240.0 ...)`` when the value has the wrong type."""
        if self.kind in ("float", "floats"):
            if _is_int(value):
                return f" (an integer; write {int(value)}.0 for a floating-point parameter)"
            if _is_sequence(value) and len(value) > 0 and all(_is_int(x) for x in value):
                return f" (a list of integers; write {int(value[0])}.0, ... for floating-point values)"
            wrong = not _is_float(value) if self.kind == "float" else not _is_sequence(value)
        elif self.kind == "int":
            wrong = not _is_int(value)
        elif self.kind == "bool":
            wrong = not isinstance(value, bool)
        else:
            wrong = not isinstance(value, str)
        return f" ({_type_name(value)})" if wrong else ""


# ---------------------------------------------------------------------- helpers
def _is_float(x: Any) -> bool:
    return isinstance(x, (float, np.floating))


def _is_int(x: Any) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_))


def _is_sequence(x: Any) -> bool:
    return isinstance(x, (list, tuple, array.array, np.ndarray))


def _same(a: Any, b: Any) -> bool:
    return type(a) is type(b) and a == b


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if _is_int(value):
        return "an integer"
    if _is_float(value):
        return "a floating-point number"
    if isinstance(value, str):
        return "a string"
    if _is_sequence(value):
        if len(value) and all(_is_int(x) for x in value):
            return "a list of integers"
        return "a list"
    return type(value).__name__


def show(value: Any) -> str:
    """A value as a message shows it: ``nan``, ``-inf``, ``'abc'``, ``true``, ``[0.1, 0.2]``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if _is_float(value):
        v = float(value)
        return "nan" if v != v else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if _is_int(value):
        return str(int(value))
    if isinstance(value, str):
        return repr(value)
    if _is_sequence(value):
        items = list(value)
        body = ", ".join(show(x) for x in items[:10]) + (", ..." if len(items) > 10 else "")
        return f"[{body}]"
    return repr(value)


def limits_text(values: Any) -> str:
    """A physical limit for a message: one figure when every joint has it, else the seven,
    ``40`` or ``(320, 320, 176, 176, 110, 40, 40)``."""
    v = np.atleast_1d(np.asarray(values, dtype=float))
    return f"{v[0]:g}" if np.all(v == v[0]) else "(" + ", ".join(f"{x:g}" for x in v) + ")"


def table(specs: Iterable[ParamSpec]) -> dict[str, ParamSpec]:
    """name -> spec, refusing duplicate names."""
    out: dict[str, ParamSpec] = {}
    for s in specs:
        if s.name in out:
            raise ValueError(f"parameter {s.name} is in the table twice")
        out[s.name] = s
    return out


def check_params(specs: Iterable[ParamSpec], values: Mapping[str, Any]) -> dict[str, Any]:
    """Every value of ``values`` that has a spec, checked in table order (the first bad one
    raises :class:`ParamError`); returns the checked values."""
    return {s.name: s.check(values[s.name]) for s in specs if s.name in values}


def check_update(specs: Iterable[ParamSpec], changes: Sequence[tuple[str, Any]]) -> str | None:
    """Why a set-parameters request must be refused, or None: a read-only or unknown
    parameter, or a value outside its spec (every change is checked before any applies)."""
    by_name = {s.name: s for s in specs}
    for name, value in changes:
        spec = by_name.get(name)
        if spec is None or spec.read_only:
            return f"{name} is read-only; restart the node to change it"
        problem = spec.problem(value)
        if problem is not None:
            return f"parameter {name} {problem}"
    return None


def cli_type(spec: ParamSpec):
    """An argparse ``type=`` for a number option checked by ``spec`` (``kind`` float or
    int): a bad value becomes ``argument --x: must be ..., got ...`` (exit status 2)."""
    import argparse

    def parse(text: str):
        try:
            value: Any = int(text, 10) if spec.kind == "int" else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {spec.describe()}, got {text!r}") from None
        problem = spec.problem(value)
        if problem is not None:
            raise argparse.ArgumentTypeError(problem)
        return value

    parse.__name__ = spec.kind  # argparse names the type in some messages
    return parse


#: Parameters rclpy declares on every node (checked, not declared by the tables' owners).
ROS_BUILTIN_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("use_sim_time", "bool", False, doc="stamp with the /clock topic's time", builtin=True),
    ParamSpec("start_type_description_service", "bool", True, doc="rclpy's type description service",
              builtin=True),
)

#: Fields of a seed parameter: -1 for a random one, else a 32-bit unsigned integer.
SEED = dict(kind="int", default=-1, interval="[0, 4294967295]", special=((-1, "random"),))

#: Fields of the ``executor`` parameter every node has (see iiwa_rl_sim.ros.node.make_executor).
EXECUTOR = dict(kind="str", default="events", choices=("events", "single"),
                doc="events (rclpy.experimental.EventsExecutor) or single (SingleThreadedExecutor)")


def _goal_params(task: TaskConfig) -> tuple[ParamSpec, ...]:
    d = params_from_task_config(task, ("goal_center", "stage_half_extents", "min_start_distance"))
    return (
        ParamSpec("goal_center", "floats", d["goal_center"], "[-2, 2]", "m", length=3,
                  doc="g_c, the centre of every goal box"),
        ParamSpec("stage_half_extents", "floats", d["stage_half_extents"],
                  "[0, 2]", "m", per=3, per_doc="stage (x, y, z)", doc="R_k, the half-extents of each stage's goal box"),
        ParamSpec("min_start_distance", "float", d["min_start_distance"], "[0, 2]", "m",
                  doc="goals closer than this to the home EE are re-drawn (0: no check)"),
    )


#: The goal-box parameters, shared by the sim node (lock-step goal draws) and the curriculum node.
GOAL_PARAMS: tuple[ParamSpec, ...] = _goal_params(TaskConfig())

#: ``home_pose`` (7 joint angles, rad), shared by the sim node and the curriculum node.
HOME_POSE_PARAM = ParamSpec("home_pose", "floats", [float(x) for x in HOME_POSE_DEFAULT],
                            "[-3.1416, 3.1416]", "rad", length=NUM_JOINTS, doc="joint angles at reset")


__all__ = [
    "EXECUTOR",
    "GOAL_PARAMS",
    "HOME_POSE_PARAM",
    "KINDS",
    "ParamError",
    "ParamSpec",
    "ROS_BUILTIN_PARAMS",
    "SEED",
    "check_params",
    "check_update",
    "cli_type",
    "show",
    "table",
]
