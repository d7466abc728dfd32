"""The ground-station link's errors: every one is a :class:`LinkError` whose ``str()`` is one
line for the user (what failed, who, at which URL, and the vehicle's reason when it gave one)."""
from __future__ import annotations

from typing import TYPE_CHECKING

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.dialect import enum_name

if TYPE_CHECKING:
    from ..mission.client import MissionOutcome
    from .values import CommandResult, ParamValue


class LinkError(Exception):
    """Base of every error of the link; ``str()`` is one line for the user."""


class LinkTimeout(LinkError):
    """Nothing (or not the awaited answer) came in time."""


class CommandError(LinkError):
    """A command was answered with a result other than ACCEPTED (or not at all).

    Attributes: ``command`` (MAV_CMD id), ``result`` (MAV_RESULT or None on timeout),
    ``reason`` (the vehicle's STATUSTEXT, or None), ``cmd_result`` (the CommandResult).
    """

    def __init__(self, message: str, result: "CommandResult"):
        super().__init__(message)
        self.cmd_result = result
        self.command = result.command
        self.result = result.result
        self.reason = result.reason


class CommandDenied(CommandError):
    """MAV_RESULT_DENIED: the vehicle refused the command in its present state."""


class CommandUnsupported(CommandError):
    """MAV_RESULT_UNSUPPORTED: the vehicle does not know the command (or these params)."""


class CommandFailed(CommandError):
    """MAV_RESULT_FAILED, TEMPORARILY_REJECTED or CANCELLED."""


class CommandTimeout(LinkTimeout, CommandError):
    """No COMMAND_ACK after every try."""


class ParamError(LinkError):
    """Parameter protocol failure."""


class ParamNotFound(ParamError, LinkTimeout):
    """The component never answered for that parameter name."""


class ParamRejected(ParamError):
    """PARAM_SET answered with another value in force (the vehicle refused ours)."""

    def __init__(self, message: str, value: "ParamValue", reason: str | None):
        super().__init__(message)
        self.value = value
        self.reason = reason


class MissionError(LinkError):
    """A mission upload/download/clear did not succeed; ``outcome`` says how it ended."""

    def __init__(self, message: str, outcome: "MissionOutcome"):
        super().__init__(message)
        self.outcome = outcome


class SigningRefused(LinkError):
    """The vehicle refused a SETUP_SIGNING (it is armed, or the key is malformed)."""


def command_error(res: "CommandResult", url: str) -> CommandError:
    """The exception for a command result other than ACCEPTED: CommandTimeout (no answer;
    the tries and the per-try timeout in the message), CommandDenied, CommandUnsupported or
    CommandFailed (with the vehicle's reason when it gave one)."""
    what = f"{enum_name('MAV_CMD', res.command)} ({res.command})"
    who = f"{res.target[0]}/{res.target[1]}"
    if res.result is None:
        per_try = f"{res.timeout_s:g} s each, " if res.timeout_s is not None else ""
        return CommandTimeout(f"{what}: no COMMAND_ACK from {who} at {url} after {res.tries} tries "
                              f"({per_try}{res.elapsed_s:.1f} s)", res)
    why = f": {res.reason}" if res.reason else ""
    if res.result == mavlink2.MAV_RESULT_DENIED:
        return CommandDenied(f"{what} denied by {who}{why}", res)
    if res.result == mavlink2.MAV_RESULT_UNSUPPORTED:
        return CommandUnsupported(f"{what} is not supported by {who}{why}", res)
    return CommandFailed(f"{what} {res.result_name.lower().replace('_', ' ')} by {who}{why}", res)
