"""The paper's Figures 1-5 (Section IV), redrawn with tourplan's estimators.

    python examples/paper_figures.py [OUT_DIR]      (default examples/figures/)

Fig. 1: the k estimate converging without process noise; Fig. 2: with process noise R_w = 40
(the paper's value), with the steady-state variance of eq. 56 drawn; Fig. 3: the flight path to a
target whose location is uncertain (the vehicle steers towards the current estimate, eq. 65);
Figs. 4-5: the A and B estimates of that flight. The scenario numbers other than R_w = 40 are
ours (the paper's are not restated here); every run is seeded.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tourplan import Mission, Target, Vehicle  # noqa: E402
from tourplan.estimation import track_along_path  # noqa: E402
from tourplan.simulate import default_planner, simulate_run  # noqa: E402
from tourplan.verification import steady_state_variance  # noqa: E402

K_TRUE, RADIUS, SPEED, BANDWIDTH = 10.0, 15.0, 2.0, 1.5
R_W = 40.0  # the paper's process-noise intensity for Fig. 2


def _approach_and_loiter() -> np.ndarray:
    """From 150 m out straight to the loiter circle of radius 15 m, then three laps."""
    angles = np.linspace(np.pi, np.pi + 6 * np.pi, 3 * 360 + 1)
    circle = np.column_stack([RADIUS * np.cos(angles), RADIUS * np.sin(angles)])
    return np.vstack([[-150.0, 0.0], circle])


def k_convergence(out: Path, process_noise: float, number: int) -> None:
    """Fig. 1 (R_w = 0) or Fig. 2 (R_w = 40): k estimate with its 2-sigma band."""
    truth = np.array([0.0, 0.0, 0.0, K_TRUE])
    result = track_along_path("low-snr", _approach_and_loiter(), speed=SPEED,
                              bandwidth=BANDWIDTH, truth=truth,
                              prior_mean=np.array([0.0, 0.0, 0.0, 14.0]),
                              prior_variance=np.array([1.0, 0.0, 0.0, 9.0]),
                              process_noise=process_noise, dt=0.05,
                              rng=np.random.default_rng(number))
    t, k, var = result.times, result.mean[:, 3], result.variance[:, 3]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    top.plot(t, k, lw=0.8, label="estimate of k")
    top.fill_between(t, k - 2 * np.sqrt(var), k + 2 * np.sqrt(var), alpha=0.2,
                     label="2-sigma band")
    top.axhline(K_TRUE, color="k", ls="--", lw=1, label="true k")
    top.set_ylim(K_TRUE - 8, K_TRUE + 8)
    top.set_ylabel("k")
    top.legend(fontsize="small")
    bottom.semilogy(t, var, label="P_k")
    if process_noise > 0:
        level = steady_state_variance(process_noise, K_TRUE, RADIUS, BANDWIDTH)
        bottom.axhline(level, color="tab:red", ls=":",
                       label=f"eq. 56: sqrt(R_w R_v / C^2) = {level:.3g}")
    bottom.set_xlabel("t, s (approach, then loiter at r = 15 m)")
    bottom.set_ylabel("variance of k")
    bottom.legend(fontsize="small")
    title = "without process noise" if process_noise == 0 else f"with process noise R_w = {R_W:g}"
    top.set_title(f"Fig. {number}: convergence of the k estimate {title}")
    fig.tight_layout()
    fig.savefig(out / f"fig{number}_k_estimate.png", dpi=110)
    plt.close(fig)


def uncertain_location(out: Path) -> None:
    """Figs. 3-5: a closed-loop flight to a target believed at (200, 150), truly elsewhere."""
    target = Target("t", 200.0, 150.0, k=K_TRUE, info=6.0, sigma_pos=15.0, true_x=218.0,
                    true_y=133.0, true_k=K_TRUE)
    mission = Mission((target,), (Vehicle("v", 0.0, 0.0, speed=SPEED, bandwidth=BANDWIDTH),))
    run = simulate_run(mission, rng=np.random.default_rng(5),
                       planner=default_planner(iterations=50), dt=0.5)
    path, t = run.paths["v"], run.history_times
    mean, var = run.history_mean[:, 0], run.history_variance[:, 0]

    fig, ax = plt.subplots(figsize=(7, 5))
    ax.plot(path[:, 0], path[:, 1], label="flown path")
    ax.plot(mean[:, 1], mean[:, 2], ".", ms=2, color="tab:orange", label="estimate over time")
    ax.plot(target.x, target.y, "x", color="grey", ms=9, label="prior estimate")
    ax.plot(*run.truth[0, 1:3], "o", mfc="none", color="tab:green", ms=9, label="true target")
    ax.plot(*run.estimate[0, 1:3], "+", color="tab:red", ms=11, label="final estimate")
    ax.set_aspect("equal")
    ax.set_xlabel("x, m")
    ax.set_ylabel("y, m")
    ax.set_title(f"Fig. 3: flight path with an uncertain target location (t_f = "
                 f"{run.mission_time:.0f} s, {run.replans} re-plans)")
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(out / "fig3_uncertain_location_path.png", dpi=110)
    plt.close(fig)

    for number, q, name in ((4, 1, "A"), (5, 2, "B")):
        fig, ax = plt.subplots(figsize=(7, 4))
        band = 2 * np.sqrt(var[:, q])
        ax.plot(t, mean[:, q], label=f"estimate of {name}")
        ax.fill_between(t, mean[:, q] - band, mean[:, q] + band, alpha=0.2, label="2-sigma band")
        ax.axhline(run.truth[0, q], color="k", ls="--", lw=1, label=f"true {name}")
        ax.set_xlabel("t, s")
        ax.set_ylabel(f"{name}, m")
        ax.set_title(f"Fig. {number}: convergence of the {name} estimate")
        ax.legend(fontsize="small")
        fig.tight_layout()
        fig.savefig(out / f"fig{number}_{name}_estimate.png", dpi=110)
        plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0] if args else Path(__file__).parent / "figures")
    out.mkdir(parents=True, exist_ok=True)
    k_convergence(out, 0.0, 1)
    k_convergence(out, R_W, 2)
    uncertain_location(out)
    print(f"wrote Figs. 1-5 to {out}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
