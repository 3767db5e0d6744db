"""do-mpc multi-stage robust NMPC on the unicycle of Fontes & Magni (2003), Section VI.

Same plant, parameters, states and disturbances as `minmax-mpc sim`; the one
deliberate difference is the control set: do-mpc needs continuous controls,
so u is relaxed from the bang-bang vertices to the box [-1, 1]^2.

Multi-stage formulation (do-mpc's robust MPC, Lucia et al.): the uncertain
parameter d takes the values {0, +d_max, -d_max}; with n_robust = 1 the
scenario tree branches on the first interval and each branch then keeps its
d over the horizon. Objective: the paper's L = x^2 + y^2 + theta^2 over the
horizon plus the paper's terminal cost W = (r^3 + |theta|^3)/3 + r theta^2.
The state constraint X (||(x, y)|| <= R) is a nonlinear constraint; the
non-convex terminal cone S of the paper is not imposed (it is not a smooth
constraint an NLP solver can handle).

The plant is integrated here in Python with RK4 (32 sub-steps per interval,
d constant per interval, the cost integral carried as a fourth state with
the wrapped heading, as the Rust plant does for non-bang-bang controls).
"""

import math
import time

import casadi as ca
import do_mpc
import numpy as np

# The paper's parameters (UnicycleParams::paper(Corrected)).
D_MAX = 0.2
RADIUS = 1.0
EPS0 = 0.04
EPS1 = 0.1
EPS2 = 0.25
T_P = 2.0 * math.pi / 3.0


def default_delta():
    """The corrected delta of Section VI-E that divides T_p (as in Rust)."""
    bound = min(EPS1, EPS2, math.atan(EPS0 / RADIUS) / (2.0 * (1.0 + D_MAX)))
    intervals = max(math.ceil(T_P / bound), 1)
    return T_P / intervals


def wrap(theta):
    """Wrap into [-pi, pi)."""
    return (theta + math.pi) % (2.0 * math.pi) - math.pi


def in_target(state):
    return math.hypot(state[0], state[1]) <= EPS1 and abs(wrap(state[2])) <= EPS2


def plant_step(state, u, d, dt, substeps=32):
    """RK4 over one interval with u, d held; returns (next state, integral of L)."""

    def f(z):
        gain = 1.0 + d
        v = gain * (u[0] + u[1])
        th = z[2]
        return np.array(
            [v * math.cos(th), v * math.sin(th), gain * (u[0] - u[1]),
             z[0] ** 2 + z[1] ** 2 + wrap(th) ** 2]
        )

    z = np.array([state[0], state[1], state[2], 0.0])
    h = dt / substeps
    stayed = True
    for _ in range(substeps):
        k1 = f(z)
        k2 = f(z + 0.5 * h * k1)
        k3 = f(z + 0.5 * h * k2)
        k4 = f(z + h * k3)
        z = z + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        stayed = stayed and math.hypot(z[0], z[1]) <= RADIUS
    return np.array([z[0], z[1], z[2]]), z[3], stayed


def build_mpc(delta, horizon_steps, robust=1):
    model = do_mpc.model.Model("continuous")
    x = model.set_variable("_x", "x")
    y = model.set_variable("_x", "y")
    th = model.set_variable("_x", "theta")
    u1 = model.set_variable("_u", "u1")
    u2 = model.set_variable("_u", "u2")
    d = model.set_variable("_p", "d")
    model.set_rhs("x", (1 + d) * (u1 + u2) * ca.cos(th))
    model.set_rhs("y", (1 + d) * (u1 + u2) * ca.sin(th))
    model.set_rhs("theta", (1 + d) * (u1 - u2))
    model.setup()

    mpc = do_mpc.controller.MPC(model)
    mpc.settings.n_horizon = horizon_steps
    mpc.settings.t_step = delta
    mpc.settings.n_robust = robust
    mpc.settings.store_full_solution = False
    mpc.settings.state_discretization = "collocation"
    mpc.settings.collocation_type = "radau"
    mpc.settings.collocation_deg = 1
    mpc.settings.collocation_ni = 1
    mpc.settings.nlpsol_opts = {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": 0,
        "ipopt.max_iter": 200,
    }
    r = ca.sqrt(x ** 2 + y ** 2 + 1e-12)
    abs_th = ca.sqrt(th ** 2 + 1e-12)
    lterm = x ** 2 + y ** 2 + th ** 2
    mterm = (r ** 3 + abs_th ** 3) / 3.0 + r * th ** 2
    mpc.set_objective(lterm=lterm, mterm=mterm)
    mpc.set_rterm(u1=1e-6, u2=1e-6)
    for name in ("u1", "u2"):
        mpc.bounds["lower", "_u", name] = -1.0
        mpc.bounds["upper", "_u", name] = 1.0
    mpc.set_nl_cons("in_X", x ** 2 + y ** 2, ub=RADIUS ** 2)
    mpc.set_uncertainty_values(d=np.array([0.0, D_MAX, -D_MAX]))
    mpc.setup()
    return mpc


def disturbance_value(spec, interval):
    if spec == "none":
        return 0.0
    if spec.startswith("const:"):
        return float(spec.split(":", 1)[1])
    raise ValueError(f"disturbance {spec!r}: the peer runs only none and const:D")


def closed_loop(x0, disturbance, t_max, delta=None, horizon_steps=None, robust=1):
    """Runs do-mpc in closed loop; the report has the fields of `sim --json`."""
    delta = delta or default_delta()
    horizon_steps = horizon_steps or round(T_P / delta)
    setup_started = time.perf_counter()
    mpc = build_mpc(delta, horizon_steps, robust)
    state = np.array([x0[0], x0[1], wrap(x0[2])])
    mpc.x0 = state.reshape(-1, 1)
    mpc.set_initial_guess()
    setup_s = time.perf_counter() - setup_started
    max_steps = math.ceil(t_max / delta)
    cost, max_radius, times, statuses = 0.0, math.hypot(state[0], state[1]), [], []
    reached, left_x, k = False, False, 0
    while k < max_steps:
        if in_target(state):
            reached = True
            break
        started = time.perf_counter()
        u = mpc.make_step(state.reshape(-1, 1)).ravel()
        times.append((time.perf_counter() - started) * 1e6)
        statuses.append(mpc.solver_stats.get("return_status", "?"))
        u = np.clip(u, -1.0, 1.0)
        state, running, stayed = plant_step(state, u, disturbance_value(disturbance, k), delta)
        k += 1
        cost += running
        max_radius = max(max_radius, math.hypot(state[0], state[1]))
        if not stayed:
            left_x = True
            break
    if not reached and not left_x and in_target(state):
        reached = True
    times_sorted = sorted(times)

    def at(q):
        return times_sorted[round((len(times_sorted) - 1) * q)] if times_sorted else None

    return {
        "reached": reached,
        "t_reach_s": k * delta if reached else None,
        "cost": cost,
        "max_radius": max_radius,
        "steps": k,
        "x_final": [float(v) for v in state],
        "left_x": left_x,
        "disturbance": disturbance,
        "delta_s": delta,
        "horizon_steps": horizon_steps,
        "setup_s": setup_s,
        "solve_us": {
            "mean": sum(times) / len(times) if times else None,
            "p50": at(0.5),
            "p99": at(0.99),
            "max": at(1.0),
        },
        "ipopt_not_solved": sum(1 for s in statuses if s not in ("Solve_Succeeded", "Solved_To_Acceptable_Level")),
    }
