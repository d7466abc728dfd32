"""What the link's transactions give back, and the names of the numbers on the wire.

:class:`CommandResult` ends a command transaction, :class:`ParamValue` is a PARAM_VALUE as a
number; :func:`command_name` and :func:`px4_mode` turn MAV_CMD ids and PX4 mode names into
what the user reads and what goes on the wire.
"""
from __future__ import annotations

from dataclasses import dataclass

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.dialect import enum_name
from ftsitl.mavlink.modes import UnknownMode
from ftsitl.mavlink.modes import px4_mode as _px4_mode

from .errors import LinkError

RESULT_NAMES = {v: enum_name("MAV_RESULT", v) for v, e in mavlink2.enums["MAV_RESULT"].items()
                if not e.name.endswith("ENUM_END")}


@dataclass(frozen=True)
class CommandResult:
    """The end of one command transaction: ``elapsed_s`` on the link's clock (s),
    ``timeout_s`` the configured wait of one try (s; None when not known)."""

    command: int
    result: int | None  # MAV_RESULT, None = no answer
    tries: int
    elapsed_s: float
    progress: int = 0
    result_param2: int = 0
    reason: str | None = None  # STATUSTEXT from the vehicle around a refusal
    target: tuple[int, int] = (1, 1)
    timeout_s: float | None = None

    @property
    def ok(self) -> bool:
        return self.result == mavlink2.MAV_RESULT_ACCEPTED

    @property
    def result_name(self) -> str:
        return "TIMEOUT" if self.result is None else RESULT_NAMES.get(self.result, str(self.result))


@dataclass(frozen=True)
class ParamValue:
    """A PARAM_VALUE as a number: ``value`` is an int for integer types (decoded bytewise
    or by cast as the component encodes them), a float otherwise."""

    name: str
    value: float | int
    type: int
    index: int
    count: int
    component: int

    type_name = property(lambda self: enum_name("MAV_PARAM_TYPE", self.type),
                         doc="MAV_PARAM_TYPE name without the prefix (REAL32, INT32, ...)")


def command_name(command: int) -> str:
    """MAV_CMD name without the prefix (``COMPONENT_ARM_DISARM``), or the number."""
    return enum_name("MAV_CMD", command)


def px4_mode(name: str) -> tuple[int, int]:
    """(main, sub) of a PX4 mode name (case-insensitive; HOLD, MISSION, RTL ... accepted).
    Raises LinkError listing the names for an unknown one."""
    try:
        return _px4_mode(name)
    except UnknownMode as e:
        raise LinkError(str(e)) from None
