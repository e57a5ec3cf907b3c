"""`python -m solver` run in a subprocess on files that must not hang it, exhaust it or print a
traceback, and on problems that end at the iteration limit (exit status 3, the count of the result)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import solver
from solver.__main__ import MAX_PROBLEM_BYTES

sys.path.insert(0, os.path.dirname(__file__))
from problem_factory import ALL_LIMITS, infeasible_problem, random_problem  # noqa: E402

EXIT_BAD_INPUT, EXIT_NOT_FINISHED = 2, 3
SMALL = {"fps": 30, "n_frames": 31, "parameters": [
    {"name": "jaw_open", "accel_limit": 50.0, "targets": [{"time": 0.5, "mean": 0.7, "sigma": 0.1}]}]}


def run_solver(*args, timeout: float = 60) -> subprocess.CompletedProcess:
    """The command; a TimeoutExpired (a test failure) if it blocks."""
    return subprocess.run([sys.executable, "-m", "solver", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def one_line(proc: subprocess.CompletedProcess, code: int, *names: str) -> str:
    assert proc.returncode == code, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and proc.stderr.endswith("\n"), proc.stderr
    for name in names:
        assert str(name) in lines[0], (name, lines[0])
    return lines[0]


def write_problem(path: Path, problem: solver.Problem | dict) -> Path:
    path.write_text(json.dumps(problem if isinstance(problem, dict) else problem.to_dict()))
    return path


# ----------------------------------------------------------------------------- files that are not problems


def test_a_fifo_is_refused_without_opening_it(tmp_path):
    pipe = tmp_path / "problem.json"
    os.mkfifo(pipe)  # no writer ever comes: opening it would block for ever
    out = tmp_path / "solution.json"
    one_line(run_solver(pipe, "-o", out, timeout=30), EXIT_BAD_INPUT, pipe, "not a regular file")
    assert not out.exists()


def test_dev_zero_is_refused_at_once():
    one_line(run_solver("/dev/zero", timeout=30), EXIT_BAD_INPUT, "/dev/zero", "not a regular file")


def test_a_file_over_the_size_limit_is_refused_without_reading_it(tmp_path):
    big = tmp_path / "big.json"
    with open(big, "wb") as fh:  # sparse: no disk space, and reading it would take 256 MB of memory
        fh.truncate(MAX_PROBLEM_BYTES + 1)
    line = one_line(run_solver(big, timeout=30), EXIT_BAD_INPUT, big, "256 MB")
    assert MAX_PROBLEM_BYTES == 256 * 2**20 and "limit" in line


def test_a_folder_and_a_missing_file_are_one_line(tmp_path):
    one_line(run_solver(tmp_path), EXIT_BAD_INPUT, tmp_path, "folder")
    one_line(run_solver(tmp_path / "none.json"), EXIT_BAD_INPUT, "none.json")


@pytest.mark.parametrize("opener", ["[", '{"a":'])
def test_deeply_nested_json_is_a_one_line_error(tmp_path, opener):
    deep = tmp_path / "deep.json"
    closer = "]" if opener == "[" else "}"
    deep.write_text(opener * 100_000 + "1" + closer * 100_000)
    line = one_line(run_solver(deep), EXIT_BAD_INPUT, deep)
    assert "nested too deeply" in line


def test_an_output_that_is_the_problem_file_is_refused(tmp_path):
    problem = write_problem(tmp_path / "p.json", SMALL)
    os.symlink("p.json", tmp_path / "link.json")
    before = problem.read_bytes()
    for output in (problem, tmp_path / "link.json", tmp_path / "." / "p.json"):
        one_line(run_solver(problem, "-o", output), EXIT_BAD_INPUT, f"-o {output}", "problem file")
        assert problem.read_bytes() == before and (tmp_path / "link.json").is_symlink()


def test_usage_errors_are_one_line_with_status_2(tmp_path):
    problem = write_problem(tmp_path / "p.json", SMALL)
    one_line(run_solver(problem, "--max-iter", "x"), EXIT_BAD_INPUT, "--max-iter")
    one_line(run_solver(problem, "--max-iter", "0"), EXIT_BAD_INPUT, "max_iter")
    one_line(run_solver(), EXIT_BAD_INPUT, "problem")


def test_help_documents_the_exit_codes():
    proc = run_solver("--help")
    assert proc.returncode == 0
    text = " ".join(proc.stdout.split())
    for part in ("0 solved (optimal or relaxed)", "2 bad usage", "3 the solver did not finish", "--max-iter"):
        assert part in text, part


# ----------------------------------------------------------------------------- the solver's status


def iteration_counts(text: str) -> list[int]:
    return [int(n) for n in re.findall(r"(\d+) iterations", text)]


def unfinished_problem() -> tuple[solver.Problem, int]:
    """A problem whose interior point splits off converged parameters, then ends at the limit: the
    budget is spent over several calls (where a message once named only the last call's share)."""
    return random_problem(2, n_frames=240, n_params=4, limit="mixed"), 9


def test_the_iteration_limit_is_exit_status_3_with_the_results_count(tmp_path):
    problem, max_iter = unfinished_problem()
    expected = solver.solve(problem, max_iter=max_iter)
    assert expected.status == solver.MAX_ITERATIONS and expected.iterations == max_iter
    path = write_problem(tmp_path / "p.json", problem)
    out = tmp_path / "solution.json"
    proc = run_solver(path, "-o", out, "--max-iter", max_iter)
    line = one_line(proc, EXIT_NOT_FINISHED, "max_iterations")
    assert iteration_counts(line) == [expected.iterations]
    assert not out.exists() and proc.stdout == ""  # no solution for a solve that did not finish
    proc = run_solver(path, "--max-iter", max_iter)
    one_line(proc, EXIT_NOT_FINISHED, "max_iterations")
    assert proc.stdout == ""


def test_optimal_and_relaxed_are_exit_status_0_with_the_results_count(tmp_path):
    for name, problem, status in (("ok", unfinished_problem()[0], solver.OPTIMAL),
                                  ("relaxed", infeasible_problem(3, n_frames=200, n_params=2), solver.RELAXED)):
        expected = solver.solve(problem)
        assert expected.status == status
        out = tmp_path / f"{name}.json"
        line = one_line(run_solver(write_problem(tmp_path / f"{name}_p.json", problem), "-o", out), 0, status)
        assert iteration_counts(line) == [expected.iterations]
        solution = json.loads(out.read_text())
        assert solution["status"] == status and solution["iterations"] == expected.iterations


@pytest.mark.parametrize("limit", ALL_LIMITS)
def test_a_results_message_never_names_another_count_than_its_iterations(limit):
    for seed in range(4):
        problem = random_problem(seed, n_frames=240, n_params=4, limit=limit, extras=seed % 2 == 1)
        for max_iter in (3, 9, 15, 100):
            result = solver.solve(problem, max_iter=max_iter)
            assert result.iterations <= max_iter
            assert set(iteration_counts(result.message)) <= {result.iterations}, (seed, max_iter, result.message)
