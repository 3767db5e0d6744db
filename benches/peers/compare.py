"""Peer comparison: our min-max MPC against do-mpc's multi-stage robust NMPC.

Runs, on this machine and in this one invocation, `minmax-mpc sim --json`
(k_aux and MPC N_c = 1, 2, 3 when the build has the MPC) and the do-mpc peer
(benches/peers/do_mpc_unicycle.py) from the same initial states under the same
disturbances, and writes docs/results/peers.md and peers.json.

Usage (after ./benches/peers/setup.sh and `cargo build --release`):

    benches/peers/.venv/bin/python benches/peers/compare.py \
        [--bin target/release/minmax-mpc] [--out docs/results] [--quick]
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import time
import warnings

warnings.filterwarnings("ignore")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import do_mpc_unicycle as peer  # noqa: E402

# A subset of src/experiments/states.rs (same names and numbers).
STATES = {
    "q2-rim-facing-in": (-0.7071, 0.7071, -0.7854),
    "x-rim-facing-out": (1.0, 0.0, 0.0),
    "q4-inside-north": (0.5, -0.5, 1.5),
    "q2-heading-pi": (-0.6, 0.2, 3.1),
}
QUICK_STATES = ["q2-rim-facing-in"]
# Every state without disturbance; the first also under -d_max. (do-mpc takes
# about 2 s per step here, so the full matrix would take an hour.)
DISTURBANCES = {name: ["none"] for name in STATES}
DISTURBANCES["q2-rim-facing-in"] = ["none", "const:-0.2"]


def ours(binary, x0, policy, nc, disturbance, t_max):
    args = [binary, "sim", "--json", f"--x0={x0[0]},{x0[1]},{x0[2]}",
            "--policy", policy, "--disturbance", disturbance, "--t-max", str(t_max)]
    if policy == "mpc":
        args += ["--nc", str(nc)]
    out = subprocess.run(args, capture_output=True, text=True)
    if out.returncode not in (0, 3, 4):
        return None, out.stderr.strip().splitlines()[-1] if out.stderr else f"exit {out.returncode}"
    return json.loads(out.stdout), None


def fmt(value, digits=3):
    return "—" if value is None else f"{value:.{digits}f}"


def time_cell(report):
    if report["reached"]:
        return fmt(report["t_reach_s"])
    return "left X" if report["left_x"] else "not reached"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bin", default="target/release/minmax-mpc")
    parser.add_argument("--out", default="docs/results")
    parser.add_argument("--quick", action="store_true", help="one state, no disturbance")
    parser.add_argument("--t-max", type=float, default=8.0)
    parser.add_argument("--ncs", default="1,2,3")
    parser.add_argument("--states", help="comma-separated subset of the state names")
    parser.add_argument("--reuse-peer", metavar="PEERS_JSON",
                        help="take the do-mpc runs from an earlier peers.json instead of re-running them")
    args = parser.parse_args()
    names = QUICK_STATES if args.quick else list(STATES)
    if args.states:
        names = args.states.split(",")
        unknown = [n for n in names if n not in STATES]
        if unknown:
            parser.error(f"--states: unknown {unknown}; known: {list(STATES)}")

    ncs = [int(n) for n in args.ncs.split(",")]
    reused = {}
    if args.reuse_peer:
        with open(args.reuse_peer) as f:
            for row in json.load(f)["runs"]:
                reused[(row["state"], row["disturbance"])] = row["do_mpc"]
    results = []
    for name in names:
        x0 = STATES[name]
        for disturbance in ["none"] if args.quick else DISTURBANCES[name]:
            row = {"state": name, "x0": x0, "disturbance": disturbance, "ours": {}}
            kaux, _ = ours(args.bin, x0, "kaux", 1, disturbance, args.t_max)
            row["ours"]["k_aux"] = kaux
            for nc in ncs:
                report, error = ours(args.bin, x0, "mpc", nc, disturbance, args.t_max)
                row["ours"][f"MPC Nc={nc}"] = report
                if error:
                    print(f"  our MPC Nc={nc}: {error}", file=sys.stderr)
            started = time.perf_counter()
            if (name, disturbance) in reused:
                row["do_mpc"] = reused[(name, disturbance)]
            else:
                row["do_mpc"] = peer.closed_loop(x0, disturbance, args.t_max)
            print(f"{name:<20} {disturbance:<11} do-mpc {time_cell(row['do_mpc']):>11} "
                  f"cost {row['do_mpc']['cost']:.4f} solve p50 {row['do_mpc']['solve_us']['p50'] / 1e3:.0f} ms "
                  f"({time.perf_counter() - started:.0f} s)", file=sys.stderr)
            results.append(row)
    os.makedirs(args.out, exist_ok=True)
    meta = {
        "machine": platform.platform(),
        "python": platform.python_version(),
        "do_mpc": peer.do_mpc.__version__,
        "casadi": peer.ca.__version__,
        "t_max_s": args.t_max,
        "delta_s": peer.default_delta(),
        "do_mpc_reused_from": args.reuse_peer,
        "command": " ".join(["benches/peers/.venv/bin/python", "benches/peers/compare.py"] + sys.argv[1:]),
    }
    with open(os.path.join(args.out, "peers.json"), "w") as f:
        json.dump({"meta": meta, "runs": results}, f, indent=2)
    with open(os.path.join(args.out, "peers.md"), "w") as f:
        f.write(render(meta, results))
    print(render(meta, results))


def render(meta, results):
    lines = [
        "# Peer comparison: min-max MPC vs do-mpc multi-stage NMPC",
        "",
        f"Machine: {meta['machine']}; do-mpc {meta['do_mpc']}, CasADi {meta['casadi']} "
        f"(IPOPT), Python {meta['python']}. δ = {meta['delta_s']:.6f} s, horizon T_p = 2π/3 "
        f"({round(peer.T_P / meta['delta_s'])} intervals) for both, t-max {meta['t_max_s']} s. "
        "do-mpc: continuous u ∈ [−1, 1]², scenarios d ∈ {0, ±d_max} branching on the first interval "
        "(n_robust = 1), cost ∫L + W, X as a nonlinear constraint, no terminal set S. "
        "Ours: `minmax-mpc sim --json` (bang-bang u, the paper's min-max over the scenario tree, S enforced).",
        "",
    ]
    if meta.get("do_mpc_reused_from"):
        lines += [
            f"Note: the do-mpc rows were taken from an earlier invocation on the same machine "
            f"(`--reuse-peer {meta['do_mpc_reused_from']}`), not re-run with ours.",
            "",
        ]
    lines += [
        "Ratio = do-mpc / ours (solve time: > 1 means ours is faster; cost: > 1 means ours is cheaper).",
        "",
        "| state | disturbance | controller | reached | t to Θ [s] | cost ∫L | solve p50 [µs] | solve p99 [µs] | p50 ratio | cost ratio |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in results:
        peer_report = row["do_mpc"]
        for label, report in list(row["ours"].items()) + [("do-mpc", peer_report)]:
            if report is None:
                lines.append(f"| {row['state']} | {row['disturbance']} | {label} | not available in this build | | | | | | |")
                continue
            times = report.get("solve_us") or {}
            p50 = times.get("p50")
            ratio_t = ratio_c = "—"
            if label != "do-mpc" and label != "k_aux" and p50:
                ratio_t = f"{peer_report['solve_us']['p50'] / p50:.0f}×"
            if label != "do-mpc" and report["cost"] > 0:
                ratio_c = f"{peer_report['cost'] / report['cost']:.3f}"
            lines.append(
                f"| {row['state']} | {row['disturbance']} | {label} | {'yes' if report['reached'] else 'no'} | "
                f"{time_cell(report)} | {report['cost']:.4f} | {fmt(p50, 0)} | {fmt(times.get('p99'), 0)} | "
                f"{ratio_t} | {ratio_c} |"
            )
    lines.append("")
    lines.append("Generated by `" + meta.get("command", "benches/peers/.venv/bin/python benches/peers/compare.py")
                 + "` (after `benches/peers/setup.sh && cargo build --release`).")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
