import json

import pytest

from iiwa_rl_curriculum.scheduler import CurriculumError, CurriculumScheduler


def feed(s: CurriculumScheduler, outcomes) -> list[int]:
    """Record outcomes; return the 1-based episode numbers at which the stage advanced."""
    advanced = []
    for o in outcomes:
        if s.record(o):
            advanced.append(s.episodes)
    return advanced


def test_advances_exactly_when_full_window_reaches_threshold():
    s = CurriculumScheduler()
    # 20 failures, then successes: the last 100 hold >= 80 successes first at episode 100
    # (20 F + 80 S). Then the window is cleared: stage 2 needs 100 fresh episodes,
    # of which 80 successes: 20 F + 80 S again -> episode 200.
    seq = [False] * 20 + [True] * 80 + [False] * 20 + [True] * 80
    assert feed(s, seq) == [100, 200]
    assert s.stage == 3


def test_threshold_not_reached_by_79_of_100():
    s = CurriculumScheduler()
    assert feed(s, [False] * 21 + [True] * 79) == []
    assert s.stage == 1
    # one more success pushes a failure out of the window: 80/100
    assert feed(s, [True]) == [101]


def test_no_advance_before_the_window_is_full():
    s = CurriculumScheduler(window=100)
    assert feed(s, [True] * 99) == []
    assert s.rolling_success == 1.0
    assert feed(s, [True]) == [100]


def test_window_cleared_on_advance():
    s = CurriculumScheduler(window=10, threshold=0.8)
    feed(s, [True] * 10)
    assert s.stage == 2 and s.window_fill == 0 and s.rolling_success == 0.0


def test_never_past_last_stage():
    s = CurriculumScheduler(window=5, threshold=0.8)
    assert feed(s, [True] * 100) == [5, 10]
    assert s.stage == 3
    with pytest.raises(CurriculumError, match="last stage"):
        s.advance()
    assert s.stage == 3


def test_manual_advance_reset_and_set_stage():
    s = CurriculumScheduler()
    feed(s, [True] * 50)
    assert s.advance() == 2 and s.window_fill == 0
    assert s.set_stage(3) == 3
    assert s.reset() == 1
    assert [h.reason for h in s.history] == ["manual", "set", "reset"]
    for bad in (0, 4, 1.5, "2", True):
        with pytest.raises(CurriculumError):
            s.set_stage(bad)


def test_json_round_trip_continues_identically():
    a = CurriculumScheduler(window=10, threshold=0.7)
    feed(a, [True, False, True] * 5)
    b = CurriculumScheduler.from_json(json.loads(json.dumps(a.to_json())))
    assert b.state_dict() == a.state_dict()
    seq = [True, True, False, True] * 10
    assert feed(a, seq) == feed(b, seq)
    assert a.state_dict() == b.state_dict()


@pytest.mark.parametrize(
    "kwargs", [dict(window=0), dict(threshold=0.0), dict(threshold=1.5), dict(num_stages=0), dict(stage=4)]
)
def test_bad_settings_rejected(kwargs):
    with pytest.raises(CurriculumError):
        CurriculumScheduler(**kwargs)


def test_corrupt_state_rejected():
    with pytest.raises(CurriculumError):
        CurriculumScheduler.from_state_dict({"stage": 1})
