"""The one exception tree of auxhil (python-can's ``exceptions.py`` style).

Every error auxhil raises on purpose is an :class:`AuxhilError`.  Messages
follow cantools' form: ``<key path>: expected <what>, but got <value>``.
"""

from __future__ import annotations

from collections.abc import Iterable


class AuxhilError(Exception):
    """Base class of every error auxhil raises on purpose."""


class ConfigError(AuxhilError):
    """A parameter file, scenario or mapping is refused before anything runs.

    ``problems`` holds one line per bad key path; the message lists them all.
    """

    def __init__(self, problems: Iterable[str], source: str | None = None) -> None:
        self.problems: tuple[str, ...] = tuple(problems)
        self.source = source
        head = f"{source}: " if source else ""
        if len(self.problems) == 1:
            message = head + self.problems[0]
        else:
            lines = "\n".join(f"  {p}" for p in self.problems)
            message = f"{head}{len(self.problems)} problems:\n{lines}"
        super().__init__(message)


class ScenarioError(ConfigError):
    """A scenario file is refused (unknown input, unsorted times, wrong type)."""


class ModelError(AuxhilError):
    """A device model cannot go on (non-finite state, impossible parameters)."""


class BusError(AuxhilError):
    """A CAN bus cannot be opened, or a frame cannot be encoded or sent."""


class CodecError(BusError):
    """A value cannot be encoded into, or decoded from, a frame (e.g. NaN)."""


class LogError(AuxhilError):
    """A recorded bus log cannot be read; names the file and where it broke."""


class MissingExtraError(AuxhilError):
    """An optional dependency is needed; names the extra to install."""

    def __init__(self, package: str, extra: str) -> None:
        self.package = package
        self.extra = extra
        super().__init__(
            f"expected the optional package {package!r}, but it is not installed: "
            f"pip install 'auxhil[{extra}]'"
        )
