"""StartGate: the plant's wait for its peers, step by step with a given clock."""

from pt_plant_sim.start_gate import START, START_UNMATCHED, WAIT, StartGate


def _yes():
    return True


def _no():
    return False


def test_everything_there_starts_at_once():
    gate = StartGate(5.0)
    assert gate.check(controller=True, consumers=1, awaited=_yes, matched=_yes, now=0.0) == START


def test_a_missing_controller_consumer_or_awaited_node_waits_however_long():
    gate = StartGate(5.0)
    for t in (0.0, 10.0, 100.0):
        assert gate.check(controller=False, consumers=2, awaited=_yes, matched=_yes,
                          now=t) == WAIT
        assert gate.check(controller=True, consumers=0, awaited=_yes, matched=_yes,
                          now=t) == WAIT
        assert gate.check(controller=True, consumers=1, awaited=_no, matched=_yes,
                          now=t) == WAIT


def test_unmatched_subscribers_are_waited_for_match_wait_s_then_it_starts_and_says_so():
    gate = StartGate(5.0)
    kw = dict(controller=True, consumers=1, awaited=_yes, matched=_no)
    assert gate.check(now=100.0, **kw) == WAIT
    assert gate.check(now=104.999, **kw) == WAIT
    assert gate.check(now=105.0, **kw) == START_UNMATCHED
    # a peer that leaves restarts the wait, a reset too
    assert gate.check(controller=False, consumers=1, awaited=_yes, matched=_no,
                      now=106.0) == WAIT
    assert gate.check(now=107.0, **kw) == WAIT
    assert gate.check(now=111.0, **kw) == WAIT
    assert gate.check(now=112.0, **kw) == START_UNMATCHED
    gate.reset()
    assert gate.check(now=113.0, **kw) == WAIT


def test_the_graph_is_asked_only_what_is_needed():
    asked = []

    def awaited():
        asked.append("awaited")
        return False

    def matched():
        asked.append("matched")
        return True

    gate = StartGate(5.0)
    gate.check(controller=False, consumers=1, awaited=awaited, matched=matched, now=0.0)
    assert asked == []
    gate.check(controller=True, consumers=1, awaited=awaited, matched=matched, now=0.0)
    assert asked == ["awaited"]
