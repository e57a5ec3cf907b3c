"""The solve service: document states in, solver results out, off the GUI thread.

- engine.py: `SolveEngine` (no Qt): builds and caches problems, solves a `SolveRequest`, answers
  with a typed `SolveOutcome` (solved / cancelled / failed).
- wire.py: what crosses the pipes (state references and deltas, results as differences).
- process.py: `ProcessEngine`, the engine in a child process (same interface as `SolveEngine`).
- worker.py: `SolveWorker`, the one solver thread that runs one request at a time on an engine.
- runner.py: `SolveRunner` (Qt, GUI thread): the one place requests are coalesced (latest wins),
  the undo cache, and `full_solve()` for exports.
"""
