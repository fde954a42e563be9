"""Tokens, the control lease and the limits, on a stepped clock."""

import pytest

from gcs.server.auth import ControlLease, LeaseConflict, LoginThrottle, RateLimiter, Role, Tokens


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_tokens_grant_roles():
    t = Tokens.create("pilot-secret-0001", "observer-secret-01")
    assert t.role_of("pilot-secret-0001") is Role.PILOT
    assert t.role_of("observer-secret-01") is Role.OBSERVER
    assert t.role_of("pilot-secret-0002") is None and t.role_of(None) is None
    g = Tokens.create()
    assert len(g.pilot) >= 20 and g.pilot != g.observer


def test_tokens_too_weak_to_be_worth_throttling_are_refused():
    with pytest.raises(ValueError, match="is 15 characters; at least 16"):
        Tokens.create("abcdefghijklmno")
    with pytest.raises(ValueError, match="uses 7 different characters; at least 8"):
        Tokens.create("abcdefgabcdefgabcdefg")
    Tokens.create("abcdefghabcdefgh")  # 16 characters, 8 different: the least accepted
    with pytest.raises(ValueError, match="observer token is 5"):
        Tokens.create(None, "short")


def test_login_throttle_locks_out_after_repeated_failures():
    c = Clock()
    th = LoginThrottle(max_failures=3, window_s=10, lockout_s=30, clock=c)
    for _ in range(2):
        th.failed("10.0.0.9")
    assert th.retry_after("10.0.0.9") == 0
    th.failed("10.0.0.9")
    assert th.retry_after("10.0.0.9") == 30
    assert th.retry_after("10.0.0.8") == 0  # others are not affected
    c.t = 29.5
    assert th.retry_after("10.0.0.9") == pytest.approx(0.5)
    c.t = 31
    assert th.retry_after("10.0.0.9") == 0


def test_failures_outside_the_window_do_not_add_up():
    c = Clock()
    th = LoginThrottle(max_failures=3, window_s=10, lockout_s=30, clock=c)
    for t in (0, 6, 12, 18):
        c.t = t
        th.failed("a")
    assert th.retry_after("a") == 0


def test_rate_limiter_allows_bursts_then_the_rate():
    c = Clock()
    rl = RateLimiter(rate=10, burst=5, clock=c)
    assert [rl.allow() for _ in range(6)] == [True] * 5 + [False]
    c.t = 0.1  # one more token
    assert rl.allow() and not rl.allow()


def test_lease_goes_to_the_first_pilot_and_moves_only_when_taken():
    c = Clock()
    lease = ControlLease(clock=c)
    events = []
    lease.listeners.append(lambda old, new: events.append((old and old.client_id, new and new.client_id)))
    assert lease.connect("ws-1", "pilot A")
    assert not lease.connect("ws-2", "pilot B")
    with pytest.raises(LeaseConflict, match="held by pilot A"):
        lease.check("ws-2", "pilot B", "websocket")
    lease.check("ws-1", "pilot A", "websocket")
    lease.take("ws-2", "pilot B", "websocket")
    assert lease.holds("ws-2") and events == [(None, "ws-1"), ("ws-1", "ws-2")]
    lease.release("ws-1")  # not the holder: nothing happens
    assert lease.holds("ws-2")
    lease.release("ws-2")
    assert lease.current() is None and events[-1] == ("ws-2", None)


def test_a_silent_rest_holder_loses_the_lease():
    c = Clock()
    lease = ControlLease(rest_ttl_s=10, clock=c)
    lease.check("rest@1.2.3.4", "script", "rest")
    c.t = 9.0
    lease.check("rest@1.2.3.4", "script", "rest")  # renews
    c.t = 18.5
    assert lease.holds("rest@1.2.3.4")
    c.t = 19.5
    assert lease.current() is None
    assert lease.connect("ws-1", "pilot A")


def test_a_dropped_holder_is_waited_for_the_grace_away_not_present():
    c = Clock()
    lease = ControlLease(away_grace_s=10, clock=c)
    moves = []
    lease.listeners.append(lambda old, new: moves.append((old and old.client_id, new and new.client_id)))
    assert lease.connect("ws-1", "pilot A")
    assert lease.away("ws-1") and not lease.away("ws-2")  # only the holder is waited for
    assert lease.holds("ws-1") and not lease.present() and lease.current().to_json()["away"] is True
    assert not lease.connect("ws-2", "pilot B")  # a second pilot is not handed it meanwhile
    c.t = 9.5
    lease.back("ws-1")  # in time: the same holder, present again, and the lease never moved
    assert lease.present() and lease.holds("ws-1") and moves == [(None, "ws-1")]
    lease.away("ws-1")
    c.t = 19.5
    assert lease.holds("ws-1")
    c.t = 19.6  # 10.1 s away: free
    assert lease.current() is None and moves[-1] == ("ws-1", None)
    assert lease.connect("ws-2", "pilot B")


def test_a_rest_holder_is_never_kept_away():
    lease = ControlLease(clock=Clock())
    lease.check("rest@1.2.3.4", "script", "rest")
    assert not lease.away("rest@1.2.3.4") and lease.present()
