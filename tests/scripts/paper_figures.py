"""Draw the seed paper's Figures 3 and 4 with the project's solver, and a model comparison.

    .venv/bin/python tests/scripts/paper_figures.py [--out resources/figures]

Writes fig3.png and fig4.png (panel a: the acceleration bound from least constrained, solid, to
most constrained, dotted; panel b: one viseme's dominance, solid = highest) and models.png
(spacetime vs Cohen-Massaro vs natural spline on the Fig. 4 problem). Same problems as
tests/test_solver_paper.py: fps 100, 101 frames, the paper's frame numbers as 1/100 s, free ends.
A script, not a test: pytest collects only test_*.py.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from solver import Parameter, Problem, Target, solve  # noqa: E402
from solver.baselines import cohen_massaro, cubic_spline  # noqa: E402

FPS = 100.0
N_FRAMES = 101
FIG3 = ((25, -100.0, 1.0), (50, 100.0, 1.0), (75, -100.0, 1.0))
FIG4 = ((10, 20.0, 0.6), (30, 20.0, 0.1), (50, 20.0, 0.05), (70, 90.0, 1.0), (90, 20.0, 0.6))
# Solid (first) to dotted (last), as in the paper's panels.
STYLES = ("-", (0, (7, 2)), "--", "-.", ":")
REPO = Path(__file__).resolve().parents[2]


def make(targets, accel_limit=None) -> Problem:
    tg = tuple(Target(time=f / FPS, mean=m, weight=w) for f, m, w in targets)
    return Problem(fps=FPS, n_frames=N_FRAMES, parameters=(Parameter("p", targets=tg, accel_limit=accel_limit),))


def with_weight(targets, index, weight):
    return tuple((f, m, weight if i == index else w) for i, (f, m, w) in enumerate(targets))


def curve(problem: Problem) -> np.ndarray:
    r = solve(problem)
    if r.status != "optimal":
        print(f"  warning: solver status {r.status!r} ({r.message})")
    return r.curve("p")


def mark_targets(ax, targets) -> None:
    f = np.array([t[0] for t in targets])
    m = np.array([t[1] for t in targets])
    ax.plot(f, m, "o", ms=7, mfc="none", mec="tab:red", mew=1.5, zorder=5, label="viseme means")
    for i, (fi, mi, wi) in enumerate(targets):
        ax.annotate(f"$\\mu_{i}$", (fi, mi), textcoords="offset points", xytext=(6, 6), fontsize=8, color="tab:red")


def shade_free_ends(ax, targets) -> None:
    """The paper's problems have no rest pose: outside the first/last viseme nothing holds the curve,
    and it runs off linearly (to -400 in Fig. 3). Grey those stretches so the eye stays on the targets."""
    first, last = targets[0][0], targets[-1][0]
    for lo, hi in ((0, first), (last, N_FRAMES - 1)):
        ax.axvspan(lo, hi, color="0.92", zorder=0)
    ax.text(first / 2, 0.02, "free end", transform=ax.get_xaxis_transform(), ha="center", fontsize=7, color="0.4")
    ax.text((last + N_FRAMES - 1) / 2, 0.02, "free end", transform=ax.get_xaxis_transform(), ha="center",
            fontsize=7, color="0.4")


def panel(ax, targets, runs, title: str, ylim: tuple[float, float]) -> None:
    """runs: (label, problem) from solid to dotted."""
    frames = np.arange(N_FRAMES)
    for (label, problem), style in zip(runs, STYLES):
        x = curve(problem)
        ax.plot(frames, x, color="black", ls=style, lw=1.3, label=label)
        print(f"  {title[:4]} {label:>22}: S(t_i) = {np.round(x[[t[0] for t in targets]], 2)}")
    mark_targets(ax, targets)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("frame (1/100 s)")
    ax.set_xlim(0, N_FRAMES - 1)
    ax.set_ylim(*ylim)
    shade_free_ends(ax, targets)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")


def figure(path: Path, targets, limits, weight_index, weights, weight_limit, name: str,
           ylim: tuple[float, float]) -> None:
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    panel(a, targets, [(f"|S''| <= {lim:g} /s^2", make(targets, lim)) for lim in limits],
          f"({name}a) acceleration bound: solid least, dotted most constrained", ylim)
    panel(b, targets,
          [(f"$\\omega_{weight_index}$ = {w:g}", make(with_weight(targets, weight_index, w), weight_limit)) for w in weights],
          f"({name}b) dominance of viseme {weight_index} (|S''| <= {weight_limit:g} /s^2)", ylim)
    a.set_ylabel("parameter value")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}")


def models(path: Path, accel_limit: float) -> None:
    problem, loose = make(FIG4, accel_limit), make(FIG4)
    frames = np.arange(N_FRAMES)
    fig, ax = plt.subplots(figsize=(7.5, 4.4))
    ax.plot(frames, curve(problem), "k-", lw=1.6, label=f"spacetime, |S''| <= {accel_limit:g} /s^2")
    ax.plot(frames, curve(loose), "k:", lw=1.2, label="spacetime, no bound (= spline from $\\mu_0$ to $\\mu_4$)")
    cm = cohen_massaro(problem)
    ax.plot(frames, cm.curve("p"), color="tab:blue", lw=1.6, label="Cohen-Massaro (weights as dominance)")
    ax.plot(frames, cubic_spline(problem).curve("p"), color="tab:green", ls="--", lw=1.4, label="natural cubic spline")
    mark_targets(ax, FIG4)
    for f, m, w in FIG4:
        ax.annotate(f"$\\omega$={w:g}", (f, m), textcoords="offset points", xytext=(-14, -16), fontsize=7, color="gray")
    ax.set_title("Fig. 4 problem: spacetime vs Cohen-Massaro vs spline", fontsize=10)
    ax.set_xlabel("frame (1/100 s)")
    ax.set_ylabel("parameter value")
    ax.set_xlim(0, N_FRAMES - 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower center")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}  ({cm.message})")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "resources" / "figures", help="output folder")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    figure(args.out / "fig3.png", FIG3, (1e4, 5e3, 3e3, 2e3, 1e3), 0, (1.0, 0.75, 0.5, 0.25, 0.0), 3e3, "3",
           (-180.0, 180.0))
    figure(args.out / "fig4.png", FIG4, (1e4, 3e3, 1e3, 300.0, 100.0), 3, (1.0, 0.7, 0.4, 0.2, 0.1), 1e3, "4",
           (-5.0, 105.0))
    models(args.out / "models.png", 1e3)


if __name__ == "__main__":
    main()
