"""Problems found while loading a scenario: the collector, the TOML line locator, the error.

Every check appends a one-line message ``FILE:LINE: KEY: problem; fix: ...`` to a
:class:`Problems`; loading raises one :class:`ScenarioError` with all of them.  tomllib
reports no line numbers, so :class:`TomlLocator` finds the line of a key in the text (the
table header, then the key under it); a problem caused by a ``--set`` override names the
override instead of a line.
"""
from __future__ import annotations

import re
from fractions import Fraction
from pathlib import Path

from .timebase import TimeError, to_fraction


class ScenarioError(Exception):
    """Invalid scenario; ``problems`` is a list of one-line messages."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))

    def report(self, stream, nothing: str = "nothing was run") -> None:
        """One 'error: ...' line per problem, then the count (the CLIs' exit-2 message)."""
        for line in self.problems:
            print(f"error: {line}", file=stream)
        print(f"{len(self.problems)} problem(s); {nothing}.", file=stream)



# --------------------------------------------------------------------------- locating lines

class TomlLocator:
    """Finds the line of a key in the TOML text (tomllib reports none)."""

    def __init__(self, path: Path | None, text: str | None):
        self.path = path
        self.lines = text.splitlines() if text else []

    def _header(self, header_re: str, nth: int = 0) -> int | None:
        rx = re.compile(header_re)
        count = 0
        for i, line in enumerate(self.lines):
            if rx.match(line):
                if count == nth:
                    return i
                count += 1
        return None

    def _key_after(self, start: int, key: str) -> int | None:
        rx = re.compile(r"^\s*" + re.escape(key) + r"\s*=")
        for i in range(start + 1, len(self.lines)):
            if re.match(r"^\s*\[", self.lines[i]):
                break
            if rx.match(self.lines[i]):
                return i
        return None

    def _find_text(self, needle: str, start: int = 0) -> int | None:
        for i in range(start, len(self.lines)):
            code = self.lines[i].split("#", 1)[0] if "#" in self.lines[i] and needle not in self.lines[i].split("#", 1)[0] else self.lines[i]
            if needle in code:
                return i
        return None

    def line(self, keys: tuple, needle: str | None = None) -> int | None:
        if not self.lines:
            return None
        ln = None
        try:
            if keys and keys[0] == "instances" and len(keys) >= 2:
                name = re.escape(str(keys[1]))
                h = self._header(r"^\s*\[\s*instances\s*\.\s*\"?" + name + r"\"?\s*\]")
                if len(keys) >= 4 and keys[2] == "parameters":
                    hp = self._header(r"^\s*\[\s*instances\s*\.\s*\"?" + name + r"\"?\s*\.\s*parameters\s*\]")
                    if hp is not None:
                        ln = self._key_after(hp, str(keys[3]))
                    if ln is None and h is not None:
                        ln = self._find_text(str(keys[3]), h)
                elif len(keys) >= 3 and h is not None:
                    ln = self._key_after(h, str(keys[2]))
                if ln is None:
                    ln = h
                if ln is None:
                    ln = self._find_text(f"instances.{keys[1]}")
            elif keys and keys[0] in ("connections", "stop_when") and len(keys) >= 2 and isinstance(keys[1], int):
                h = self._header(r"^\s*\[\[\s*" + keys[0] + r"\s*\]\]", keys[1])
                if h is not None:
                    ln = self._key_after(h, str(keys[2])) if len(keys) >= 3 else None
                    if ln is None:
                        ln = h
            elif keys and len(keys) == 1:
                ln = self._key_after(-1, str(keys[0]))
            if ln is None and needle:
                ln = self._find_text(needle)
        except re.error:
            ln = None
        return None if ln is None else ln + 1


def keystr(keys: tuple) -> str:
    out = ""
    for k in keys:
        if isinstance(k, int):
            out += f"[{k}]"
        else:
            out += ("." if out else "") + str(k)
    return out


class Problems:
    """The problems of one scenario, each one line naming file, line (or override) and key."""

    def __init__(self, path: Path | None, text: str | None, overrides: dict):
        self.items: list[str] = []
        self.loc = TomlLocator(path, text)
        self.fname = str(path) if path else "<scenario>"
        self.override_keys = overrides

    def add(self, keys: tuple, message: str, fix: str | None = None, needle: str | None = None,
            override: str | None = None):
        if override is not None:
            where = f"{self.fname}: --set {override}"
        else:
            line = self.loc.line(keys, needle)
            where = f"{self.fname}:{line}" if line else self.fname
        msg = f"{where}: {keystr(keys) or '(top level)'}: {message}"
        if fix:
            msg += f"; fix: {fix}"
        if msg not in self.items:   # one line per problem: a grouped connection's variables share theirs
            self.items.append(msg)

    def frac(self, keys: tuple, value, what: str, override_key: str | None = None) -> Fraction | None:
        """``value`` as an exact time (see timebase.to_fraction), or None after adding a problem."""
        try:
            return to_fraction(value, what)
        except TimeError as e:
            self.add(keys, str(e), "write a number such as 0.004 or \"1/250\"", override=override_key)
            return None

    def override(self, *cands: str) -> str | None:
        """The ``--set`` key, as given, of the first candidate that was given (the source of a
        value); keys compare without blanks and quotes (``connections["a -> b"].delay``)."""
        keys = tuple(self.override_keys)
        if getattr(self, "_given_for", None) != keys:   # normalised once per set of keys
            self._given, self._given_for = {_norm(k): k for k in keys}, keys
        given = self._given
        for c in cands:
            if _norm(c) in given:
                return given[_norm(c)]
        return None


_BLANKS_QUOTES = re.compile(r"""[\s"']""")   # \s: the characters str.isspace() accepts


def _norm(key: str) -> str:
    return _BLANKS_QUOTES.sub("", str(key))
