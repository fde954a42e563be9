"""What the station's refusals become in a script: one exception per kind of answer.

The API answers every refused value with 422 and one shape, ``{"detail": [{"field", "value",
"msg"}]}`` (gcs/server/api/errors.py), and a lease conflict with 409 and the holder. A script catches
:class:`Refused` for the first and :class:`ControlConflict` for the second; anything else the
station says no to is a :class:`StationError` with its status and detail.
"""

from __future__ import annotations


class StationError(Exception):
    """The station answered with an error status (401, 403, 404, 409, 503...)."""

    def __init__(self, status: int, detail, *, method: str = "", path: str = ""):
        self.status, self.detail, self.method, self.path = status, detail, method, path
        super().__init__(f"{method} {path}: {status} {detail}".strip())


class Refused(StationError):
    """Refused input (422): ``field``, ``value`` and ``message`` of the first problem; all of them
    in ``problems`` (a mission file can have several)."""

    def __init__(self, problems: list[dict], **kw):
        self.problems = problems
        first = problems[0] if problems else {"field": None, "value": None, "msg": "refused"}
        self.field, self.value, self.message = first.get("field"), first.get("value"), first.get("msg")
        super().__init__(422, problems, **kw)

    def __str__(self) -> str:
        return "; ".join(str(p.get("msg")) for p in self.problems) or "refused"


class ControlConflict(StationError):
    """Another pilot holds the control lease (409): ``holder`` (client_id, name, via, since)."""

    def __init__(self, holder: dict, detail: str, **kw):
        self.holder = holder
        self.holder_name = holder.get("name")
        super().__init__(409, detail, **kw)

    def __str__(self) -> str:
        return str(self.detail)


class WaitTimeout(StationError, TimeoutError):
    """``wait_until`` / ``wait_settled`` / ``wait_mission`` gave up; ``last`` is what was seen last."""

    def __init__(self, what: str, timeout: float, last=None):
        self.last = last
        Exception.__init__(self, f"{what}: not met within {timeout:g} s; last seen {last}")
        self.status, self.detail, self.method, self.path = 0, what, "", ""


class MissionFailed(StationError):
    """A mission followed with ``wait_mission(..., raise_on_failure=True)`` did not complete."""

    def __init__(self, state: dict):
        self.state = state
        Exception.__init__(self, f"mission {state.get('name')!r} {state.get('outcome')}: {state.get('reason')}")
        self.status, self.detail, self.method, self.path = 0, state.get("reason"), "", ""


def from_response(status: int, body, *, method: str, path: str) -> StationError:
    """The exception for an error answer (``body``: the decoded JSON, or the text)."""
    detail = body.get("detail") if isinstance(body, dict) else body
    if status == 422 and isinstance(detail, list):
        return Refused(detail, method=method, path=path)
    if status == 409 and isinstance(body, dict) and isinstance(body.get("holder"), dict):
        return ControlConflict(body["holder"], str(detail), method=method, path=path)
    return StationError(status, detail, method=method, path=path)
