"""Every service of the nodes answers a burst of 100 concurrent calls from one client.

With the default service QoS (keep-last 10) a server kept only the 10 newest requests it
had not yet taken: the rest were dropped silently and their callers waited forever.
"""

N = 100


def _burst(probe, srv_type, name, request, n=N, timeout=60.0):
    from iiwa_rl_sim.ros.qos import SERVICE_QOS

    client = probe.node.create_client(srv_type, name, qos_profile=SERVICE_QOS)
    probe.wait_for(client.service_is_ready, 60, f"service {name}")
    futures = [client.call_async(request) for _ in range(n)]
    probe.wait_for(lambda: all(f.done() for f in futures), timeout,
                   f"{n} replies of {name} (got {sum(f.done() for f in futures)})")
    probe.node.destroy_client(client)
    return [f.result() for f in futures]


def test_every_service_answers_100_concurrent_calls(stack, probe):
    from rcl_interfaces.srv import GetParameters
    from std_srvs.srv import SetBool, Trigger

    stack.start("sim", {"seed": 0})
    stack.start("curriculum", {"seed": 0})  # judge + reset_sim: each new goal calls /sim/reset itself
    resets = _burst(probe, Trigger, "/sim/reset", Trigger.Request())
    assert all(r.success and "home pose" in r.message for r in resets)
    pauses = _burst(probe, SetBool, "/sim/pause", SetBool.Request(data=False))
    assert all(r.success and r.message.startswith("running") for r in pauses)
    # the curriculum node's own client must have found /sim/reset before its episodes can each
    # start with a reset (until then new episodes wait, and share one reset, by design)
    probe.wait_for(lambda: "sim reset service ready" in stack.log("curriculum"), 60,
                   "the curriculum node to find /sim/reset")
    advances = _burst(probe, Trigger, "/curriculum/advance", Trigger.Request())
    assert sum(r.success for r in advances) == 2  # stage 1 -> 2 -> 3 ...
    assert all("refused" in r.message for r in advances if not r.success)  # ... then refused, but answered
    c_resets = _burst(probe, Trigger, "/curriculum/reset", Trigger.Request())
    assert all(r.success for r in c_resets)
    params = _burst(probe, GetParameters, "/sim/get_parameters", GetParameters.Request(names=["mode"]))
    assert all(r.values[0].string_value == "free_run" for r in params)
    # the curriculum node's own /sim/reset calls (one per new goal: 102) were answered too
    need = 2 * N + 2

    def sim_resets() -> int:
        return stack.log("sim").count("reset to the home pose")

    try:
        probe.wait_for(lambda: sim_resets() >= need, 30, "the sim to answer the curriculum node's resets")
    except AssertionError as exc:
        notes = [line for line in stack.log("curriculum").splitlines() if "WARN" in line or "ERROR" in line]
        raise AssertionError(f"{exc}: {sim_resets()} of {need} in the sim's log; curriculum: {notes[:4]}") from None
    assert "sim reset failed" not in stack.log("curriculum")
