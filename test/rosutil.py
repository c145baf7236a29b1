"""Helpers for the node tests: real processes (the installed executables) on a fresh
DDS domain, loopback only, and an in-test probe node that waits with timeouts."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Callable

from iiwa_rl_sim.ros import dds, launcher


class Stack:
    """Node processes of one test; :meth:`stop_all` ends every one of them."""

    def __init__(self, domain_id: int, log_dir: Path) -> None:
        self.domain_id = domain_id
        self.log_dir = Path(log_dir)
        self.procs: dict[str, object] = {}

    def start(self, node: str, params: dict | None = None, extra=(), name: str | None = None, params_file=None):
        name = name or node
        argv = launcher.node_command(node, params, params_file=params_file, extra=list(extra))
        proc = launcher.start(argv, self.domain_id, self.log_dir / f"{name}.log")
        self.procs[name] = proc
        return proc

    def log(self, name: str) -> str:
        path = self.log_dir / f"{name}.log"
        return path.read_text() if path.exists() else ""

    def stop_all(self) -> list:
        return launcher.stop(self.procs.values())


class Probe:
    """An rclpy node in its own context on the test's domain."""

    def __init__(self, domain_id: int, name: str = "test_probe", executor: str = "single") -> None:
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        from iiwa_rl_sim.ros.node import make_executor

        dds.apply_ros_environment(domain_id)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = make_executor(executor, self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def wait_for(self, predicate: Callable[[], bool], timeout: float, what: str = "condition") -> None:
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.05)

    def call(self, srv_type, name: str, request, timeout: float = 20.0):
        client = self.node.create_client(srv_type, name)
        self.wait_for(client.service_is_ready, timeout, f"service {name}")
        future = client.call_async(request)
        self.wait_for(future.done, timeout, f"reply of {name}")
        self.node.destroy_client(client)
        return future.result()

    def close(self) -> None:
        import rclpy

        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def fd_targets(pid: int) -> list[str]:
    """What each open file descriptor of process ``pid`` points at (``socket:[inode]``,
    a path); descriptors closed while we look are skipped."""
    out = []
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            out.append(os.readlink(f"/proc/{pid}/fd/{fd}"))
        except OSError:
            continue
    return out


def bound_sockets(pid: int) -> list[tuple[str, str]]:
    """(protocol, local address:port) of every inet socket open in process ``pid``."""
    inodes = {link[8:-1] for link in fd_targets(pid) if link.startswith("socket:[")}
    out = []
    for proto in ("udp", "udp6", "tcp", "tcp6", "raw", "raw6"):
        with open(f"/proc/{pid}/net/{proto}") as f:
            for line in f.read().splitlines()[1:]:
                fields = line.split()
                if fields[9] in inodes:
                    out.append((proto, fields[1]))
    return out


def is_loopback(proto: str, local: str) -> bool:
    addr = local.split(":")[0]
    if proto.endswith("6"):
        return addr == "00000000000000000000000001000000"  # ::1
    return bytes.fromhex(addr)[::-1][0] == 127  # little-endian IPv4: 127.x.x.x
