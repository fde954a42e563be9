"""Who may do what: tokens and roles, the pilot's control lease, and abuse limits.

A station on a boat's network must not be flyable by whoever finds its port. Two secrets are
generated at start (or given): the *pilot* token commands, the *observer* token (safe to share)
sees everything and commands nothing. Only one pilot is in command at a time: the control lease
goes to the first pilot connection, a second pilot is refused with 409 until it explicitly
takes over, and the holder is told at once. Everything here is pure and clock-driven, so the
REST middleware, the websocket and the tests share one definition.
"""

from __future__ import annotations

import hmac
import secrets
import time
from collections import deque
from dataclasses import dataclass, field
from enum import StrEnum


class Role(StrEnum):
    PILOT = "pilot"
    OBSERVER = "observer"


#: A token must have at least this many characters, at least TOKEN_MIN_DISTINCT of them
#: different. Generated tokens are 24 URL-safe characters (144 random bits). A valid token is
#: never refused by the throttle (gcs.server.api.security), so strength is what makes guessing
#: hopeless: even 16 lowercase letters are 75 bits, about 10**18 s at ten thousand guesses a
#: second; a shorter or repetitive token is refused rather than guarded.
TOKEN_MIN_CHARS = 16
TOKEN_MIN_DISTINCT = 8


def token_weakness(token: str) -> str | None:
    """Why ``token`` is too weak to be worth throttling, or None."""
    if len(token) < TOKEN_MIN_CHARS:
        return f"is {len(token)} characters; at least {TOKEN_MIN_CHARS} are needed"
    if len(set(token)) < TOKEN_MIN_DISTINCT:
        return f"uses {len(set(token))} different characters; at least {TOKEN_MIN_DISTINCT} are needed"
    return None


@dataclass(frozen=True)
class Tokens:
    pilot: str
    observer: str

    @classmethod
    def create(cls, pilot: str | None = None, observer: str | None = None) -> Tokens:
        pilot = pilot or secrets.token_urlsafe(18)
        observer = observer or secrets.token_urlsafe(18)
        for name, tok in (("token", pilot), ("observer token", observer)):
            why = token_weakness(tok)
            if why is not None:
                raise ValueError(f"{name} {why} (generate one with: python -c 'import secrets; "
                                 "print(secrets.token_urlsafe(18))')")
        if hmac.compare_digest(pilot, observer):
            raise ValueError("the pilot and observer tokens must differ")
        return cls(pilot, observer)

    def role_of(self, token: str | None) -> Role | None:
        """The role a presented token grants (constant-time comparison), or None."""
        if not token:
            return None
        if hmac.compare_digest(token.encode(), self.pilot.encode()):
            return Role.PILOT
        if hmac.compare_digest(token.encode(), self.observer.encode()):
            return Role.OBSERVER
        return None


class LoginThrottle:
    """Refuses a client address for ``lockout_s`` after ``max_failures`` wrong tokens within
    ``window_s``: guessing tokens over the network costs minutes per handful of tries."""

    def __init__(self, max_failures: int = 10, window_s: float = 60.0, lockout_s: float = 60.0,
                 clock=time.monotonic):
        self.max_failures, self.window_s, self.lockout_s = max_failures, window_s, lockout_s
        self.clock = clock
        self._failures: dict[str, deque[float]] = {}
        self._locked_until: dict[str, float] = {}

    def retry_after(self, who: str) -> float:
        """Seconds until ``who`` may try again (0: now)."""
        until = self._locked_until.get(who, 0.0)
        return max(0.0, until - self.clock())

    def failed(self, who: str) -> None:
        now = self.clock()
        q = self._failures.setdefault(who, deque())
        q.append(now)
        while q and q[0] < now - self.window_s:
            q.popleft()
        if len(q) >= self.max_failures:
            self._locked_until[who] = now + self.lockout_s
            q.clear()
        if len(self._failures) > 10_000:  # bounded memory under a spray of addresses
            self._failures.clear()


class RateLimiter:
    """A token bucket: ``rate`` messages per second on average, bursts up to ``burst``."""

    def __init__(self, rate: float, burst: float, clock=time.monotonic):
        self.rate, self.burst, self.clock = rate, burst, clock
        self.tokens = burst
        self.t = clock()

    def allow(self) -> bool:
        now = self.clock()
        self.tokens = min(self.burst, self.tokens + (now - self.t) * self.rate)
        self.t = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        return False


@dataclass
class Holder:
    client_id: str
    name: str
    via: str  # "websocket" or "rest"
    since: float  # wall time
    last_seen: float  # clock time
    #: clock time its websocket dropped without closing (the lease is kept for it a while)
    away_since: float | None = None

    def to_json(self) -> dict:
        return {"client_id": self.client_id, "name": self.name, "via": self.via, "since": self.since,
                "away": self.away_since is not None}


class LeaseConflict(Exception):
    def __init__(self, holder: Holder):
        self.holder = holder
        super().__init__(
            f"control is held by {holder.name} ({holder.via}) since "
            f"{time.strftime('%H:%M:%S', time.localtime(holder.since))}; "
            "POST /api/v1/control/take to take over"
        )


@dataclass
class ControlLease:
    """One pilot in command. A websocket holder keeps the lease until it disconnects; a
    REST-only holder (a mission script) keeps it while it sends a command at least every
    ``rest_ttl_s``, so a script that died does not lock the pilots out.

    A websocket that drops without closing (a weak Wi-Fi, a page too busy to answer the pings)
    is *away*: the lease waits ``away_grace_s`` for the same dashboard to come back (it presents
    its client secret) before it is free. Away is not present: the no-pilot failsafe counts the
    absence from the drop, so a pilot who is really gone is handled as soon as before."""

    rest_ttl_s: float = 10.0
    away_grace_s: float = 10.0
    clock: object = time.monotonic
    holder: Holder | None = None
    listeners: list = field(default_factory=list)  # fn(old_holder, new_holder)

    def _expire(self) -> None:
        h = self.holder
        if h is None:
            return
        if h.via == "rest" and self.clock() - h.last_seen > self.rest_ttl_s:
            self._set(None)
        elif h.away_since is not None and self.clock() - h.away_since > self.away_grace_s:
            self._set(None)

    def _set(self, new: Holder | None) -> None:
        old, self.holder = self.holder, new
        for fn in list(self.listeners):
            fn(old, new)

    def current(self) -> Holder | None:
        self._expire()
        return self.holder

    def holds(self, client_id: str) -> bool:
        h = self.current()
        return h is not None and h.client_id == client_id

    def connect(self, client_id: str, name: str, via: str = "websocket") -> bool:
        """A pilot connection: it gets the lease if nobody holds it. True if it holds it."""
        h = self.current()
        if h is None:
            self._set(Holder(client_id, name, via, time.time(), self.clock()))
            return True
        return h.client_id == client_id

    def check(self, client_id: str, name: str, via: str) -> None:
        """Before a pilot command: pass if this client holds (or can freely take) the lease,
        else raise :class:`LeaseConflict`."""
        h = self.current()
        if h is None:
            self._set(Holder(client_id, name, via, time.time(), self.clock()))
            return
        if h.client_id != client_id:
            raise LeaseConflict(h)
        h.last_seen = self.clock()

    def take(self, client_id: str, name: str, via: str) -> Holder:
        h = self.current()
        if h is not None and h.client_id == client_id:
            h.last_seen = self.clock()
            return h
        self._set(Holder(client_id, name, via, time.time(), self.clock()))
        return self.holder

    def present(self) -> bool:
        """Someone holds the lease and is here (not a dropped websocket waited for)."""
        h = self.current()
        return h is not None and h.away_since is None

    def away(self, client_id: str) -> bool:
        """The holder's websocket dropped without closing: keep the lease for it a while.
        True if ``client_id`` held it."""
        h = self.current()
        if h is None or h.client_id != client_id or h.via != "websocket":
            return False
        h.away_since = self.clock()
        return True

    def back(self, client_id: str) -> None:
        """The dashboard that dropped is connected again, in time."""
        h = self.current()
        if h is not None and h.client_id == client_id:
            h.away_since = None
            h.last_seen = self.clock()

    def release(self, client_id: str) -> None:
        """The holder lets go, or disconnects."""
        if self.holder is not None and self.holder.client_id == client_id:
            self._set(None)
