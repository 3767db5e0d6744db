#!/usr/bin/env python3
"""A Python lockstep plant that never ends in Θ (runs to t_max) with a
trivial step, so it publishes samples as fast as the controller answers:
the load for the recorder's backpressure test (tests/ipc_python.rs).
Prints `samples N` at the end."""

import argparse
import sys

from minmax_mpc_plant import PlantRuntime


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run-id", required=True)
    args = p.parse_args()
    runtime = PlantRuntime(args.run_id, lambda x, u, dt: x, name="fast lockstep plant",
                           in_target=lambda x: False)
    stats = runtime.run()
    print(f"samples {stats.samples}", flush=True)
    return stats.exit_code


if __name__ == "__main__":
    sys.exit(main())
