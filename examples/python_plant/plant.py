#!/usr/bin/env python3
"""The unicycle of Section VI (Fontes & Magni 2003) as a Python plant, on
the minmax_mpc_plant package (`pip install ./python`).

The package does the contract: node `mmpc/<run-id>/plant`, the handshake
(δ, mode, x0, t_max, Θ, X, U and the dimensions from the scenario
announcement; a PlantReport back), lockstep or realtime clocking, command
checks, the watchdog, flags and events. This file is only the physics.
Run it next to `minmax-mpc run --plant external --run-id ID` (README.md).
"""

import argparse
import math
import sys

from minmax_mpc_plant import run_plant


def unicycle(d):
    """ẋ = (1+d)(u1+u2)cos θ, ẏ = (1+d)(u1+u2)sin θ, θ̇ = (1+d)(u1−u2), u held."""

    def step(x, u, dt):
        v, w = (1 + d) * (u[0] + u[1]), (1 + d) * (u[0] - u[1])
        px, py, th = x
        if abs(w) < 1e-12:  # straight line
            return [px + v * dt * math.cos(th), py + v * dt * math.sin(th), th]
        # exact arc (v = 0: rotation on the spot)
        th1 = th + w * dt
        return [px + v / w * (math.sin(th1) - math.sin(th)), py - v / w * (math.cos(th1) - math.cos(th)), th1]

    return step


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run-id", required=True)
    p.add_argument("--disturbance", type=float, default=0.0, help="constant d, |d| <= 0.2")
    p.add_argument("--x0", help="x,y,theta (default: the scenario's; another is a warning)")
    p.add_argument("--delta", type=float, help="s (default: the scenario's; another is refused)")
    p.add_argument("--mode", choices=["realtime", "lockstep"], help="default: the scenario's")
    args = p.parse_args()
    from minmax_mpc_plant.contract import Mode

    stats = run_plant(
        args.run_id,
        unicycle(args.disturbance),
        name="python plant.py",
        disturbance=f"const:{args.disturbance}",
        x0=[float(v) for v in args.x0.split(",")] if args.x0 else None,
        delta_s=args.delta,
        mode=Mode[args.mode.upper()] if args.mode else None,
    )
    print(f"{stats.outcome} at t = {stats.t_final_s:.3f} s after {stats.samples} samples, x = {stats.x_final}, "
          f"overruns {stats.overruns}, watchdog trips {stats.watchdog_trips}")
    return stats.exit_code


if __name__ == "__main__":
    sys.exit(main())
