"""The policy node's action grid (pure, no rclpy): which samples it acts on."""

import pytest

from iiwa_rl_policy.action_grid import ActionGrid

DT = 1.0 / 240.0


def _acted(grid, steps, t_offset=100.0):
    """Feed samples at physics steps ``steps``; the steps acted on."""
    return [k for k in steps if grid.sample(t_offset + k * DT, k)]


def test_acts_on_the_first_sample_after_the_goal_then_every_decimation():
    grid = ActionGrid(4, 240.0)
    _acted(grid, range(0, 10))  # an old episode
    assert grid.new_episode(100.0 + 9.5 * DT) == []  # stamped between samples 9 and 10
    assert _acted(grid, range(10, 30)) == [10, 14, 18, 22, 26]


def test_samples_that_came_before_the_goal_are_answered_when_it_arrives():
    # the same stamps, the goal arriving 2 samples late: the same samples are acted on
    grid = ActionGrid(4, 240.0)
    _acted(grid, range(0, 12))
    assert grid.new_episode(100.0 + 9.5 * DT) == [10]
    assert _acted(grid, range(12, 30)) == [14, 18, 22, 26]


def test_the_grid_does_not_depend_on_arrival_order():
    goal = 100.0 + 9.5 * DT
    runs = []
    for late in (0, 1, 2, 3, 6, 30, 200):  # the goal reaches the node `late` samples after its stamp
        grid = ActionGrid(4, 240.0)
        _acted(grid, range(0, 10 + late))  # the old episode's grid until the goal arrives
        runs.append(grid.new_episode(goal) + _acted(grid, range(10 + late, 240)))
    assert all(r == runs[0] for r in runs), runs
    assert runs[0] == list(range(10, 240, 4))


def test_a_goal_later_than_the_samples_kept_starts_at_the_next_sample():
    # 1 s of samples is kept (keep_s at 240 Hz): a goal older than all of them is on
    # another clock, or too late to place
    grid = ActionGrid(4, 240.0)
    _acted(grid, range(0, 400))
    assert grid.new_episode(100.0 + 9.5 * DT) == []
    assert grid.start.startswith("at the next sample")
    assert _acted(grid, range(400, 409)) == [400, 404, 408]


def test_a_lost_sample_is_answered_late_and_the_grid_stays():
    grid = ActionGrid(4, 240.0)
    grid.new_episode(100.0 - 0.5 * DT)
    steps = [0, 1, 2, 3, 5, 6, 7, 8, 9, 10, 11, 12]  # sample 4 lost
    assert _acted(grid, steps) == [0, 5, 8, 12]


def test_a_repeated_stamp_is_ignored_and_a_clock_that_goes_back_restarts_the_grid():
    grid = ActionGrid(4, 240.0)
    assert _acted(grid, range(0, 6)) == [0, 4]
    assert grid.sample(100.0 + 5 * DT, "5 again") is False
    # a restarted sim: its clock starts again near zero; the grid starts with it
    assert _acted(grid, range(0, 9), t_offset=0.0) == [0, 4, 8]


def test_a_goal_on_another_clock_starts_at_the_next_sample():
    for goal_time in (1.7e9, 0.0):  # a wall-clock stamp; an unstamped goal
        grid = ActionGrid(4, 240.0)
        _acted(grid, range(0, 10))
        assert grid.new_episode(goal_time) == []
        assert _acted(grid, range(10, 20)) == [10, 14, 18]


def test_a_goal_before_any_sample_starts_at_the_first_sample():
    grid = ActionGrid(4, 240.0)
    assert grid.new_episode(1.7e9) == []
    assert _acted(grid, range(0, 9)) == [0, 4, 8]


def test_decimation_one_acts_on_every_sample():
    grid = ActionGrid(1, 240.0)
    assert _acted(grid, range(5)) == [0, 1, 2, 3, 4]


@pytest.mark.parametrize("decimation, hz", [(0, 240.0), (4, 0.0), (4, float("nan"))])
def test_bad_settings_are_refused(decimation, hz):
    with pytest.raises(ValueError, match="decimation"):
        ActionGrid(decimation, hz)


def test_lost_samples_are_counted_and_a_restart_is_not_a_loss():
    grid = ActionGrid(4, 240.0)
    _acted(grid, [0, 1, 2, 5, 6, 9])  # 3, 4, 7 and 8 lost
    assert grid.lost == 4
    _acted(grid, [0, 1], t_offset=50.0)  # the sim restarted: its clock went back
    assert grid.lost == 4


def test_a_goal_ahead_of_a_lagging_node_waits_for_the_stream():
    # the node is 3 s behind its sample stream when the goal arrives: the episode starts at
    # the first sample stamped after the goal, once the node gets there
    grid = ActionGrid(4, 240.0)
    _acted(grid, range(0, 100))
    goal = 100.0 + 819.5 * DT  # 3 s ahead of sample 99
    assert grid.new_episode(goal) == [] and grid.start.startswith("after the goal's stamp")
    assert _acted(grid, range(100, 830)) == [820, 824, 828]


def test_samples_pair_whichever_message_comes_second_and_in_any_interleaving():
    from iiwa_rl_policy.action_grid import SamplePairer

    pairer = SamplePairer()
    # two joint states before the first EE position (a node that fell behind), then a lost
    # EE position (stamp 3), then the EE side ahead
    arrivals = [(0, 1), (0, 2), (1, 1), (1, 2), (0, 3), (0, 4), (1, 4), (1, 5), (1, 6), (0, 5), (0, 6)]
    pairs = [p for side, t in arrivals if (p := pairer.add(side, t, f"{'je'[side]}{t}")) is not None]
    assert pairs == [("j1", "e1"), ("j2", "e2"), ("j4", "e4"), ("j5", "e5"), ("j6", "e6")]
    assert not any(pairer._waiting)  # j3, whose partner was lost, was dropped
    # a restarted sim: its stamps start again
    assert pairer.add(0, 1, "j1'") is None and pairer.add(1, 1, "e1'") == ("j1'", "e1'")


def test_the_pairer_waits_for_at_most_limit_messages_a_side():
    from iiwa_rl_policy.action_grid import SamplePairer

    pairer = SamplePairer(limit=3)
    for t in range(10):
        assert pairer.add(0, t, t) is None
    assert list(pairer._waiting[0]) == [7, 8, 9]
    assert pairer.add(1, 8, "e8") == (8, "e8")
