"""The command log: one place that sees every command the station accepted.

Commands reach the vehicle through a handful of methods (``StationCore.arm``, ``set_modes``,
``set_setpoint``..., ``SimLink.set_environment``), called by the REST handlers, the websocket
and the station's own failsafes. Rather than asking each caller to report what it did, the log
wraps those methods on the live objects: the wrapper runs the real method and, only if it
returned without raising (the command was valid and took effect), tells the listeners its name
and bound arguments. A command refused with an error is therefore never logged.

A ``refuse`` hook may veto a command before it runs (the replay mode uses it for pilot input,
which arrives over the websocket rather than through an HTTP route).
"""

from __future__ import annotations

import functools
import inspect
import logging
from collections.abc import Callable, Iterable

log = logging.getLogger(__name__)

#: The StationCore methods that change what the vehicle does.
CORE_COMMANDS = ("arm", "disarm", "set_modes", "set_gains", "set_setpoint", "set_trajectory",
                 "cancel_trajectory", "set_pilot_input", "surface", "rehold")
#: The link methods that change the (simulated) world.
LINK_COMMANDS = ("set_environment",)


class CommandLog:
    def __init__(self):
        #: Called as ``fn(name, args)`` after a command took effect; must not block.
        self.listeners: list[Callable[[str, dict], None]] = []
        #: Called as ``fn(name)`` before a command runs; raising refuses the command.
        self.refuse: Callable[[str], None] | None = None

    def watch(self, obj, names: Iterable[str]) -> None:
        """Wrap ``obj.<name>`` for each name that ``obj`` has (others are skipped)."""
        for name in names:
            method = getattr(obj, name, None)
            if method is None or getattr(method, "_command_log", None) is self:
                continue
            setattr(obj, name, self._wrap(name, method))

    def _wrap(self, name: str, method):
        signature = inspect.signature(method)

        @functools.wraps(method)
        def command(*args, **kwargs):
            if self.refuse is not None:
                self.refuse(name)
            result = method(*args, **kwargs)
            try:
                bound = signature.bind(*args, **kwargs)
                bound.apply_defaults()
                self._emit(name, dict(bound.arguments))
            except Exception:  # logging must never undo or fail an accepted command
                log.exception("command log: could not record %s", name)
            return result

        command._command_log = self
        return command

    def _emit(self, name: str, args: dict) -> None:
        for fn in self.listeners:
            try:
                fn(name, args)
            except Exception:
                log.exception("command listener failed")
