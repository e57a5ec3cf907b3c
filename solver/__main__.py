"""python -m solver PROBLEM.json -o SOLUTION.json"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile

from . import Problem, solve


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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m solver",
                                     description="Solve a spacetime-constraints viseme problem (JSON) to curves (JSON).")
    parser.add_argument("problem", help="problem file (JSON, see README 'Solver')")
    parser.add_argument("-o", "--output", help="solution file to write (default: standard output)")
    parser.add_argument("--tol", type=float, default=1e-9, help="convergence tolerance (default 1e-9)")
    args = parser.parse_args(argv)
    try:
        with open(args.problem, "r", encoding="utf-8") as fh:
            data = json.load(fh)
        problem = Problem.from_dict(data)
    except OSError as exc:
        print(f"{args.problem}: cannot read: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except UnicodeDecodeError:
        print(f"{args.problem}: not a UTF-8 text file", file=sys.stderr)
        return 2
    except json.JSONDecodeError as exc:
        print(f"{args.problem}: invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}", file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"{args.problem}: {exc}", file=sys.stderr)
        return 2
    try:
        result = solve(problem, tol=args.tol)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    text = json.dumps(result.to_dict(), indent=1)
    if args.output:
        try:
            _write_atomic(args.output, text)
        except OSError as exc:
            print(f"{args.output}: cannot write: {exc.strerror or exc}", file=sys.stderr)
            return 2
    else:
        sys.stdout.write(text + "\n")
    print(f"{result.status}: {len(result.parameter_names)} parameters x {result.trajectory.shape[0]} frames, "
          f"{result.iterations} iterations, {result.solve_time * 1e3:.1f} ms"
          + (f", {len(result.violations)} limit(s) relaxed" if result.violations else ""), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
