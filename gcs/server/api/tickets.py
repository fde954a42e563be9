"""Download tickets: a dive's file fetched by the browser's own download, without the token in the URL.

A browser's download (a link clicked, ``<a download>``) cannot send an ``Authorization`` header,
and a token in the link's URL ends up in the history, in proxies' logs and in ``Referer``
headers. The alternative of fetching the file with the header and saving a Blob holds the whole
file in the page's memory and shows no progress until it is all there: a 24-minute dive at
50 Hz is 36 MB of CSV, which the station streams in about 18 s (measured on the 2-core machine,
docs/dives.md). So the dashboard asks for a ticket with its token (``GET
/api/v1/recordings/{id}/ticket?format=csv``) and lets the browser download
``/api/v1/downloads/{ticket}``: the browser streams it to disk with its own progress.

A ticket is 256 random bits, names one dive and one format, serves one download and lapses
after :data:`TTL_S` seconds, so the URL in the history or a log is worth nothing once used. The
security middleware lets ``/api/v1/downloads/`` through without a token
(:data:`gcs.server.api.security.OPEN_PREFIXES`): the ticket is the credential, checked here.
"""

from __future__ import annotations

import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

PREFIX = "/api/v1/downloads/"
TTL_S = 60.0
#: tickets outstanding at once; asking for more drops the oldest (a page asking in a loop
#: cannot grow the station's memory)
MAX_OUTSTANDING = 64


@dataclass(frozen=True)
class Ticket:
    recording: str
    format: str
    expires: float


class Tickets:
    def __init__(self, clock: Callable[[], float] = time.monotonic):
        self.clock = clock
        self._open: OrderedDict[str, Ticket] = OrderedDict()
        self._lock = threading.Lock()  # the handlers run in worker threads

    def issue(self, recording: str, fmt: str) -> tuple[str, Ticket]:
        """A new ticket for ``recording`` in ``fmt``: (its secret, what it opens)."""
        secret = secrets.token_urlsafe(32)
        with self._lock:
            self._prune()
            while len(self._open) >= MAX_OUTSTANDING:
                self._open.popitem(last=False)
            t = Ticket(recording, fmt, self.clock() + TTL_S)
            self._open[secret] = t
        return secret, t

    def redeem(self, secret: str) -> Ticket | None:
        """What ``secret`` opens, once: None when it was never issued, was used or has lapsed."""
        with self._lock:
            self._prune()
            return self._open.pop(secret, None)

    def _prune(self) -> None:
        now = self.clock()
        for s in [s for s, t in self._open.items() if t.expires <= now]:
            del self._open[s]
