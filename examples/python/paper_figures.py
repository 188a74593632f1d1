"""Plans and simulates the paper's scenario and draws its Fig. 5 (the robots' paths, theta1 = 30 deg,
theta2 = 80 deg) and Fig. 8 (the error of each distance between robots against the desired 10 m).

    python3 examples/python/paper_figures.py --out figures
"""

import argparse
import itertools
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import formation


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("."), help="folder for the PNG files")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    plan = formation.plan()  # the default scenario is the paper's setting
    run = formation.simulate(plan)
    rows = run.table()
    robots = plan.robots
    track = {name: {key: rows[key][rows["robot"] == name] for key in ("t", "x", "y", "x_ref", "y_ref")}
             for name in robots}

    # Fig. 5: the planned paths, the simulated ones and the formation's triangle every 40 s.
    figure, axes = plt.subplots(figsize=(7, 5))
    for index, name in enumerate(robots):
        axes.plot(track[name]["x"], track[name]["y"], color=f"C{index}", linewidth=2.5, alpha=0.5,
                  label=f"{name} simulated")
        axes.plot(track[name]["x_ref"], track[name]["y_ref"], "--", color=f"C{index}", linewidth=1,
                  label=f"{name} planned")
    for t in np.arange(0.0, plan.duration, 40.0):
        corners = [plan.reference(name, t) for name in robots]
        xs = [c["x"] for c in corners] + [corners[0]["x"]]
        ys = [c["y"] for c in corners] + [corners[0]["y"]]
        axes.plot(xs, ys, color="0.6", linewidth=0.8)
    axes.set(xlabel="x (m)", ylabel="y (m)", title="Fig. 5: paths, θ1 = 30°, θ2 = 80°", aspect="equal")
    axes.legend(fontsize=7, ncol=2)
    figure.tight_layout()
    figure.savefig(args.out / "fig5_paths.png", dpi=120)

    # Fig. 8: each pair's distance minus the desired side, from the simulated true positions.
    side = formation.default_scenario()["formation"]["side"]
    figure, axes = plt.subplots(figsize=(7, 4))
    for a, b in itertools.combinations(robots, 2):
        distance = np.hypot(track[a]["x"] - track[b]["x"], track[a]["y"] - track[b]["y"])
        axes.plot(track[a]["t"], distance - side, linewidth=1, label=f"{a}–{b}")
    axes.axhline(0.0, color="0.5", linewidth=0.8)
    axes.set(xlabel="t (s)", ylabel="distance − desired (m)",
             title=f"Fig. 8: formation error (RMS {run.summary['formation_rms_error_m'] * 100:.1f} cm)")
    axes.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(args.out / "fig8_formation_error.png", dpi=120)
    print(f"wrote {args.out / 'fig5_paths.png'} and {args.out / 'fig8_formation_error.png'}")


if __name__ == "__main__":
    main()
