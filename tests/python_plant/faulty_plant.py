#!/usr/bin/env python3
"""A test fixture: the example's Python plant (examples/python_plant) with
faults the contract tests need (tests/contract_handshake.rs):

  --claim-target-at K   flag IN_TARGET | FINAL at sample K, in Θ or not
  --hang-at K           stop at sample K (sleep until killed)
  --unlisted            name the node mmpc/<run_id>/unlisted, so no node
                        listing ever shows a plant (as when one lives and
                        dies between two listings)

Everything else (--run-id, --delta, --x0, --mode, --disturbance) is the
example's."""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "examples", "python_plant"))
from plant import unicycle  # noqa: E402

import minmax_mpc_plant.runtime  # noqa: E402
from minmax_mpc_plant import PlantRuntime  # noqa: E402
from minmax_mpc_plant.contract import Mode, StateFlags  # noqa: E402


class FaultyRuntime(PlantRuntime):
    def __init__(self, *args, claim_target_at=None, hang_at=None, **kwargs):
        self.claim_target_at, self.hang_at = claim_target_at, hang_at
        super().__init__(*args, **kwargs)

    def flags(self):
        while self.hang_at is not None and self.k >= self.hang_at:
            time.sleep(1.0)
        flags = super().flags()
        if self.claim_target_at is not None and self.k >= self.claim_target_at and not flags & StateFlags.FINAL:
            flags |= StateFlags.IN_TARGET | StateFlags.FINAL  # a claim the controller checks against Θ
            self.stats.outcome = "reached"
        return int(flags)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--run-id", required=True)
    p.add_argument("--delta", type=float)
    p.add_argument("--x0")
    p.add_argument("--mode", choices=["realtime", "lockstep"])
    p.add_argument("--disturbance", type=float, default=0.0)
    p.add_argument("--claim-target-at", type=int)
    p.add_argument("--hang-at", type=int)
    p.add_argument("--unlisted", action="store_true")
    args = p.parse_args()
    if args.unlisted:
        create_node = minmax_mpc_plant.runtime.create_node
        minmax_mpc_plant.runtime.create_node = lambda run_id, role: create_node(run_id, "unlisted")
    stats = FaultyRuntime(
        args.run_id, unicycle(args.disturbance), name="faulty python plant",
        delta_s=args.delta, x0=[float(v) for v in args.x0.split(",")] if args.x0 else None,
        mode=Mode[args.mode.upper()] if args.mode else None,
        claim_target_at=args.claim_target_at, hang_at=args.hang_at,
    ).run()
    return stats.exit_code


if __name__ == "__main__":
    sys.exit(main())
