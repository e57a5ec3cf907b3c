"""python -m solver PROBLEM.json [-o SOLUTION.json] [--tol X] [--max-iter N]

Exit status: 0 solved (status optimal or relaxed); 2 bad usage, or a problem file that cannot be
used (missing, not a regular file, over 256 MB, not UTF-8, invalid or too deeply nested JSON, a bad
problem), or a solution that cannot be written; 3 the solver did not finish (any other status, e.g.
max_iterations: no solution is written); 4 an internal error; 130 interrupted. Every message is one
line on stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import stat
import sys
import tempfile
from typing import NoReturn

from . import Problem, solve
from .api import DEFAULT_MAX_ITER, DEFAULT_TOL
from .result import OPTIMAL, RELAXED, SolveResult

PROG = "python -m solver"
MAX_PROBLEM_BYTES = 256 * 1024 * 1024
EXIT_OK, EXIT_BAD_INPUT, EXIT_NOT_FINISHED, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 2, 3, 4, 130
EXIT_CODES = ("Exit status: 0 solved (optimal or relaxed), 2 bad usage or a bad problem file or an unwritable "
              "solution, 3 the solver did not finish (max_iterations, inaccurate, cancelled: nothing is "
              "written), 4 internal error, 130 interrupted.")


class BadInput(Exception):
    """A problem file or an output that cannot be used: exit status 2, the message is one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        say(f"{PROG}: error: {message} (see {PROG} --help)")
        sys.exit(EXIT_BAD_INPUT)


def say(line: str) -> None:
    """`line` on stderr as one line (a message quoted from a file may hold line breaks)."""
    print(" ".join(line.splitlines()), file=sys.stderr)


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # the output does not exist yet
        return os.path.realpath(a) == os.path.realpath(b)
    except ValueError:
        return False


def read_problem(path: str) -> Problem:
    """The problem in the JSON file at `path`; BadInput naming the file otherwise. Pipes and devices
    are refused before they are opened (reading one can block or never end), and the size is capped."""
    try:
        info = os.stat(path)
    except (OSError, ValueError) as exc:
        raise BadInput(f"{path}: cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise BadInput(f"{path}: is a folder, not a problem file")
    if not stat.S_ISREG(info.st_mode):
        raise BadInput(f"{path}: is not a regular file (a pipe or a device?)")
    too_large = f"{path}: is larger than the {MAX_PROBLEM_BYTES // 2**20} MB limit of a problem file"
    if info.st_size > MAX_PROBLEM_BYTES:
        raise BadInput(too_large)
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_PROBLEM_BYTES + 1)  # the size may have grown since stat
    except OSError as exc:
        raise BadInput(f"{path}: cannot read: {exc.strerror or exc}") from None
    if len(data) > MAX_PROBLEM_BYTES:
        raise BadInput(too_large)
    try:
        return Problem.from_dict(json.loads(data.decode("utf-8")))
    except UnicodeDecodeError:
        raise BadInput(f"{path}: not a UTF-8 text file") from None
    except json.JSONDecodeError as exc:
        raise BadInput(f"{path}: invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}") from None
    except RecursionError:
        raise BadInput(f"{path}: the JSON is nested too deeply to read") from None
    except MemoryError:
        raise BadInput(f"{path}: too large to read into memory") from None
    except ValueError as exc:
        raise BadInput(f"{path}: {exc}") from None


def _write_atomic(path: str, text: str) -> None:
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".solution-", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_solution(result: SolveResult, output: str | None) -> None:
    text = json.dumps(result.to_dict(), indent=1)
    if output is None:
        sys.stdout.write(text + "\n")
        sys.stdout.flush()
        return
    try:
        _write_atomic(output, text)
    except OSError as exc:
        raise BadInput(f"{output}: cannot write: {exc.strerror or exc}") from None


def summary(result: SolveResult) -> str:
    """One line: status, size, the solve's iterations and time; the solver's message when it did not finish."""
    line = (f"{result.status}: {len(result.parameter_names)} parameters x {result.trajectory.shape[0]} frames, "
            f"{result.iterations} iterations, {result.solve_time * 1e3:.1f} ms")
    if result.violations:
        line += f", {len(result.violations)} limit(s) relaxed"
    if result.status not in (OPTIMAL, RELAXED):
        line += f" ({result.message})"
    return line


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, epilog=EXIT_CODES,
                description="Solve a spacetime-constraints viseme problem (JSON) to curves (JSON).")
    p.add_argument("problem", help="problem file (JSON, see README 'Solver')")
    p.add_argument("-o", "--output", help="solution file to write (default: standard output)")
    p.add_argument("--tol", type=float, default=DEFAULT_TOL, help=f"convergence tolerance (default {DEFAULT_TOL:g})")
    p.add_argument("--max-iter", type=int, default=DEFAULT_MAX_ITER, metavar="N",
                   help=f"iteration limit (default {DEFAULT_MAX_ITER}); reaching it is exit status 3")
    return p


def _run(args: argparse.Namespace) -> int:
    if args.output is not None and _same_file(args.output, args.problem):
        raise BadInput(f"-o {args.output} would overwrite the problem file {args.problem} (the same file); "
                       "choose another output")
    problem = read_problem(args.problem)
    try:
        result = solve(problem, tol=args.tol, max_iter=args.max_iter)
    except ValueError as exc:
        raise BadInput(f"error: {exc}") from None
    if result.status not in (OPTIMAL, RELAXED):
        say(summary(result))
        return EXIT_NOT_FINISHED
    write_solution(result, args.output)
    say(summary(result))
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return _run(args)
    except BadInput as exc:
        say(str(exc))
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        say("interrupted")
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # the reader of stdout went away: nothing more to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except Exception as exc:  # a bug: still one line
        say(f"internal error ({type(exc).__name__}: {exc})")
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
