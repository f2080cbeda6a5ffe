"""The ``planner`` command line.

Exit codes: 0 success, 2 bad input (one line naming the file and the field), 3 a solve that did
not produce a verified plan, 1 a bug (with its traceback); 130 (SIGINT) and 143 (SIGTERM)
interrupted, with one line and no traceback (``planner.interrupts``); 141 when the reader of
its output went away (``planner robots | head -1``: SIGPIPE's code, nothing printed).
"""

from __future__ import annotations

import os
import select
import sys
import warnings
from collections.abc import Sequence

from planner import codegen, interrupts
from planner.cli.commands import parse_coordinates, parse_gain
from planner.cli.parser import build_parser, join_vector_options
from planner.errors import EXIT_BAD_INPUT, PlannerError, PlannerWarning

EXIT_BROKEN_PIPE = 128 + 13  # as a process killed by SIGPIPE

__all__ = ["build_parser", "entry", "join_vector_options", "main", "parse_coordinates",
           "parse_gain"]


def main(argv: Sequence[str] | None = None, *, restore: bool = True) -> int:
    """The command line on ``argv`` (default ``sys.argv[1:]``); its exit code. ``restore``:
    the signal handlers found before come back when the command ends (a caller in Python);
    the process's entry point (``entry``) keeps one-line handlers to its exit instead."""
    parser = build_parser()
    args = parser.parse_args(join_vector_options(list(sys.argv[1:] if argv is None else argv)))
    if not getattr(args, "run", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        try:  # in a worker thread: SIGINT and SIGTERM end it at once, exit 130 or 143
            code = interrupts.run(lambda: _held(args), f"running {args.command}",
                                  restore=restore)
            sys.stdout.flush()  # here, not at the exit: a closed pipe is then caught below
            return code
        except PlannerError as error:
            print(f"planner: error: {error}", file=sys.stderr)
            return error.exit_code
        except BrokenPipeError:
            if not _stdout_gone():  # another pipe (a child's, a socket's): a bug
                raise
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # exit's flush
            return EXIT_BROKEN_PIPE


def entry() -> None:
    """The ``planner`` command (and ``python -m planner``)."""
    sys.exit(main(restore=False))


def _stdout_gone() -> bool:
    """Whether standard output is a pipe whose reader has closed it (``| head -1``)."""
    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & (select.POLLERR | select.POLLHUP) for _, events in poller.poll(0))
    except (OSError, ValueError, AttributeError):  # no fd, no poll: assume it is the pipe
        return True


def _held(args) -> int:
    """The command, any background compile it queues started as it ends (not beside its
    solves, plots and files)."""
    with codegen.foreground():
        return args.run(args)


_python_show_warning = warnings.showwarning


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """planner's own warnings as one line (``planner: warning: ...``), others as Python shows
    them."""
    if issubclass(category, PlannerWarning):
        print(f"planner: warning: {message}", file=sys.stderr)
    else:
        _python_show_warning(message, category, filename, lineno, file, line)


if __name__ == "__main__":  # pragma: no cover
    entry()
