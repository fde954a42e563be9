"""The shape every command has, and the registry of command classes by name (see
:mod:`gcs.flight.commands`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, ClassVar

if TYPE_CHECKING:
    from gcs.flight.flight import Flight

#: command name (as recorded in dive files) -> its class; filled as each class is defined
REGISTRY: dict[str, type[Command]] = {}


@dataclass(frozen=True)
class Command:
    name: ClassVar[str] = "command"
    needs_control: ClassVar[bool] = True
    in_replay: ClassVar[bool] = False
    recorded: ClassVar[bool] = True

    def apply(self, f: Flight) -> object:  # pragma: no cover - every command overrides it
        """Change ``f`` (the :class:`gcs.flight.flight.Flight`) or raise; may return a result."""
        raise NotImplementedError

    def args(self) -> dict[str, Any]:
        """The command's arguments as recorded (JSON-able)."""
        return asdict(self)

    def __init_subclass__(cls, **kw: Any) -> None:
        super().__init_subclass__(**kw)
        known = REGISTRY.get(cls.name)
        if known is not None and known.__qualname__ != cls.__qualname__:
            raise TypeError(f"command name {cls.name!r} of {cls.__qualname__} is already {known.__qualname__}'s")
        REGISTRY[cls.name] = cls
