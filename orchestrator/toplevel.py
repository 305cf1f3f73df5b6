"""The top-level handler of a console command: no traceback reaches the user.

``guarded_main(main, prog)`` calls ``main()`` (returning the exit code) and turns what escapes it
into one line on stderr and an exit code:

* ``BrokenPipeError`` (the reader of stdout went away, e.g. ``PROG info X | head``): nothing
  printed, stdout redirected to /dev/null so that the interpreter's last flush is silent;
  exit 141 (128 + SIGPIPE, what a command killed by SIGPIPE reports);
* ``KeyboardInterrupt`` outside a run (a run handles Ctrl-C itself): ``interrupted``, exit 130
  (``terminated``, 143, for SIGTERM: an exception with ``exit_code``, ``signals.Interrupted``);
* a signal recorded while the command ran (``signals.command_signals``) that ``main()`` did not
  end with: ``interrupted`` / ``terminated``, exit 128 + its number (a signal is never lost);
* any other exception is unexpected: ``PROG: unexpected error: Type: message (full traceback:
  FILE)``, exit 1; FILE is a new file in the temporary folder (``tempfile.gettempdir()``)
  holding the command line and the traceback.

``SystemExit`` passes through (argparse's exit 2 for a bad command line).
"""
from __future__ import annotations

import os
import sys
import tempfile
import time
import traceback
from typing import Callable

EXIT_BROKEN_PIPE = 141
EXIT_INTERRUPTED = 130


def _say(line: str) -> None:
    try:
        print(line, file=sys.stderr, flush=True)
    except (OSError, ValueError):  # stderr gone too: the exit code is all that is left
        pass


def _silence_stdout() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def write_traceback(prog: str, exc: BaseException) -> str | None:
    """The full traceback of ``exc`` with the command line, in a new file; its path (None if
    no file could be written)."""
    try:
        fd, path = tempfile.mkstemp(prefix=f"{prog}-traceback-", suffix=".txt")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S%z')}  pid {os.getpid()}  Python {sys.version.split()[0]}\n")
            f.write("command: " + " ".join(sys.argv) + "\n\n")
            f.write("".join(traceback.format_exception(exc)))
        return path
    except OSError:
        return None


def _signal_code(code: int, prog: str) -> int:
    from .signals import ENDINGS, pending

    sig = pending()
    if sig and code != ENDINGS[sig][1]:
        _say(f"{prog}: {ENDINGS[sig][0]}")
        return ENDINGS[sig][1]
    return code


def guarded_main(main: Callable[[], int], prog: str) -> int:
    from .signals import hold

    try:
        code = int(main() or 0)
        hold()   # from here on a signal only sets the flag: the exit code says it
        sys.stdout.flush()   # a pipe is block-buffered: a closed reader shows here, not at exit
        return _signal_code(code, prog)
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except KeyboardInterrupt as e:
        hold()
        code = getattr(e, "exit_code", None)
        if code is None:
            from .signals import ENDINGS, pending

            code = ENDINGS[pending()][1] if pending() else EXIT_INTERRUPTED
        _say(f"{prog}: {'terminated' if code == 143 else 'interrupted'}")
        return code
    except Exception as exc:  # noqa: BLE001 - the one place every unexpected error ends
        hold()
        first = (str(exc).strip().splitlines() or [""])[0]
        path = write_traceback(prog, exc)
        where = f"full traceback: {path}" if path else "no traceback file could be written"
        _say(f"{prog}: unexpected error: {type(exc).__name__}: {first} ({where})")
        return 1
