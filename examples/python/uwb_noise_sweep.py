"""Sweeps the UWB range noise sigma over 0.02-0.5 m on the paper's scenario and plots the formation's RMS
error and the UWB fixes' RMS error against sigma, beside the Cramer-Rao bound of a fix along the path.

    python3 examples/python/uwb_noise_sweep.py --out figures
"""

import argparse
import copy
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import formation


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("."), help="folder for the PNG file")
    parser.add_argument("--sigmas", type=float, nargs="+", default=[0.02, 0.05, 0.1, 0.2, 0.3, 0.5], help="m")
    parser.add_argument("--seeds", type=int, default=3, help="runs per sigma")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    base = formation.default_scenario()
    plan = formation.plan(base)
    anchors = np.array(base["uwb"]["anchors"], dtype=float)
    tag_height = base["uwb"]["tag_height"]
    # Every robot's planned positions: where the bound is evaluated.
    t = plan.times
    positions = np.concatenate([np.column_stack([r["x"], r["y"]]) for r in (plan.reference(n, t) for n in plan.robots)])

    formation_rms, fix_rms, bound_rms = [], [], []
    for sigma in args.sigmas:
        scenario = copy.deepcopy(base)
        scenario["uwb"]["range_noise_std"] = sigma
        sigma_plan = formation.plan(scenario)
        runs = [formation.simulate(sigma_plan, seed=seed).summary for seed in range(1, args.seeds + 1)]
        formation_rms.append(np.mean([s["formation_rms_error_m"] for s in runs]))
        fix_rms.append(np.sqrt(np.mean([r["uwb_rmse_m"] ** 2 for s in runs for r in s["robots"]])))
        bounds = formation.position_crb(anchors, positions, tag_height=tag_height, range_noise_std=sigma)
        bound_rms.append(np.sqrt(np.mean(np.trace(bounds, axis1=1, axis2=2))))
        print(f"sigma {sigma:.3f} m: formation RMS {formation_rms[-1]:.4f} m, UWB fix RMS {fix_rms[-1]:.4f} m, "
              f"Cramér–Rao bound {bound_rms[-1]:.4f} m")

    figure, axes = plt.subplots(figsize=(6.5, 4.5))
    axes.loglog(args.sigmas, bound_rms, "k--", label="Cramér–Rao bound of one fix, √tr(CRB)")
    axes.loglog(args.sigmas, fix_rms, "o-", label="UWB fix RMS error (simulated)")
    axes.loglog(args.sigmas, formation_rms, "s-", label="formation RMS error (simulated, EKF + control)")
    axes.set(xlabel="UWB range noise σ (m)", ylabel="RMS error (m)",
             title=f"Formation error against UWB noise ({args.seeds} seeds per σ)")
    axes.grid(True, which="both", linewidth=0.3)
    axes.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(args.out / "uwb_noise_sweep.png", dpi=120)
    print(f"wrote {args.out / 'uwb_noise_sweep.png'}")


if __name__ == "__main__":
    main()
