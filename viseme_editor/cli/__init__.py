"""``viseme-solve``: mouth curves from an alignment file, or from audio and its transcript, without the GUI.

    viseme-solve INPUT [options]                          one input (viseme_editor.cli.solve)
    viseme-solve batch INPUTS... -o OUTDIR [options]      many, in parallel (viseme_editor.cli.batch)
    viseme-solve --help | --version

The options both commands share are in viseme_editor.cli.options. Exit status: 0 success (also for
the solver's "relaxed" status, with a warning on stderr naming the missed visemes), 1 bad input or a
file that cannot be read or written (batch: any job failed), 2 bad usage, 3 the solver did not
finish, 4 an internal error, 130 interrupted. Every failure is one line on stderr and leaves no
output file; an output never replaces a file the command reads (``-o`` naming an input is bad usage,
a batch output that would be an input fails that job). Set VISEME_SOLVE_DEBUG=1 for tracebacks of internal errors.
"""

from __future__ import annotations

import logging
import os
import sys
from contextlib import contextmanager
from typing import Iterator, Sequence

from viseme_editor.core.errors import InputError
from viseme_editor.cli.options import PROG, UsageError
from viseme_editor.cli.status import (EXIT_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_USAGE, CommandFailed,
                                      fail)

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """The ``viseme-solve`` command: dispatch, and every failure as one line with its exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    with _library_logs_quiet():
        try:
            return _dispatch(argv)
        except UsageError as e:
            return fail(f"{e} (see {PROG}{' batch' if argv[:1] == ['batch'] else ''} --help)", EXIT_USAGE)
        except CommandFailed as e:
            return fail(str(e), e.code)
        except InputError as e:
            return fail(str(e), EXIT_INPUT)
        except OSError as e:
            where = f"{e.filename}: " if getattr(e, "filename", None) else ""
            return fail(f"{where}{e.strerror or e}", EXIT_INPUT)
        except ValueError as e:
            return fail(str(e), EXIT_INPUT)
        except KeyboardInterrupt:
            return fail("interrupted", EXIT_INTERRUPTED)
        except Exception as e:  # a bug: still one line, unless asked for the traceback
            if os.environ.get("VISEME_SOLVE_DEBUG"):
                raise
            return fail(f"internal error ({type(e).__name__}: {e}); set VISEME_SOLVE_DEBUG=1 for details",
                        EXIT_INTERNAL)


def _dispatch(argv: list[str]) -> int:
    if argv[:1] == ["batch"]:
        from viseme_editor.cli.batch import batch_main

        return batch_main(argv[1:])
    from viseme_editor.cli.solve import solve_main

    return solve_main(argv)


@contextmanager
def _library_logs_quiet() -> Iterator[None]:
    """Library warnings (g2p guesses ...) go into the output's notes, not raw onto stderr; restored
    after, so that calling main() in a process that logs (tests, the editor) changes nothing there."""
    logger = logging.getLogger("viseme_editor")
    quiet = logging.NullHandler()
    was_propagating = logger.propagate
    logger.addHandler(quiet)
    logger.propagate = False
    try:
        yield
    finally:
        logger.removeHandler(quiet)
        logger.propagate = was_propagating
