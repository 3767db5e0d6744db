"""The runtime's pure rules: Θ/X, command checks, the watchdog, the
recorder's backpressure window."""

import math
import unittest

from minmax_mpc_plant import contract as c
from minmax_mpc_plant.runtime import (LatencySummary, Scenario, Stats, Watchdog, check_command,
                                     must_wait, wrap_to_pi)

DELTA = 0.0167


def scenario(**overrides):
    values = dict(run_id="t", model="unicycle", mode=c.Mode.REALTIME, delta_s=DELTA, t_max_s=1.0,
                  watchdog_timeout_s=2 * DELTA, state_dim=3, control_dim=2, x0=[0.6, 0.2, 1.0],
                  target_eps1=0.1, target_eps2=0.25, state_radius=1.0, control_min=-1.0, control_max=1.0)
    values.update(overrides)
    return Scenario(**values)


def command(control, status=c.CommandStatus.APPLY, dim=2):
    cmd = c.Command(answers_sequence=3, control_dim=dim, status=int(status))
    for i, v in enumerate(control):
        cmd.control[i] = v
    return cmd


class TargetTest(unittest.TestCase):
    def test_theta_and_x_use_the_announced_parameters(self):
        s = scenario()
        self.assertTrue(s.in_target([0.05, 0.05, 0.2]))
        self.assertFalse(s.in_target([0.05, 0.05, 0.3]))
        self.assertTrue(s.in_target([0.0, 0.0, 2 * math.pi - 0.1]))  # heading wrapped
        self.assertFalse(s.in_target([0.1, 0.05, 0.0]))
        self.assertTrue(scenario(target_eps1=0.2).in_target([0.1, 0.05, 0.0]))
        self.assertTrue(s.in_state_constraint([0.6, 0.8, 0.0]))
        self.assertFalse(s.in_state_constraint([0.7, 0.8, 0.0]))
        self.assertEqual(s.max_steps, math.ceil(1.0 / DELTA))

    def test_an_unknown_model_is_named(self):
        with self.assertRaisesRegex(NotImplementedError, "double_integrator"):
            scenario(model="double_integrator").in_target([0.0, 0.0])

    def test_wrap_to_pi(self):
        self.assertEqual(wrap_to_pi(math.pi), -math.pi)
        self.assertAlmostEqual(wrap_to_pi(3 * math.pi / 2), -math.pi / 2)


class CommandCheckTest(unittest.TestCase):
    def test_valid_stop_and_rejected_commands(self):
        s = scenario()
        self.assertEqual(check_command(command([1.0, -1.0]), s), ([1.0, -1.0], None))
        self.assertEqual(check_command(command([0, 0], c.CommandStatus.STOP), s), (None, None))
        cases = [
            (command([1.0, -1.0], dim=3), c.EventCode.COMMAND_WRONG_DIMENSION),
            (command([1.0, -1.0], status=7), c.EventCode.COMMAND_BAD_STATUS),
            (command([1.5, 0.0]), c.EventCode.COMMAND_OUT_OF_BOUNDS),
            (command([math.nan, 0.0]), c.EventCode.COMMAND_OUT_OF_BOUNDS),
            (command([0.0, -math.inf]), c.EventCode.COMMAND_OUT_OF_BOUNDS),
        ]
        for cmd, code in cases:
            u, rejection = check_command(cmd, s)
            self.assertIsNone(u)
            self.assertEqual(rejection[0], code)

    def test_the_control_dimension_comes_from_the_scenario(self):
        s = scenario(control_dim=1)
        self.assertEqual(check_command(command([0.5], dim=1), s), ([0.5], None))


class WatchdogTest(unittest.TestCase):
    def test_holds_commands_up_to_one_interval_old_with_the_default_timeout(self):
        w = Watchdog(2 * DELTA, DELTA)
        self.assertEqual(w.hold_for(0), (None, int(c.StateFlags.WATCHDOG), None))  # no command yet: no trip
        self.assertTrue(w.record(10, [0.5, -0.5]))
        self.assertEqual(w.hold_for(10), ([0.5, -0.5], 0, None))
        self.assertEqual(w.hold_for(11), ([0.5, -0.5], 0, None))
        self.assertEqual(w.hold_for(12), (None, int(c.StateFlags.WATCHDOG), "tripped"))
        self.assertEqual(w.hold_for(13)[2], None)
        self.assertTrue(w.record(13, [1.0, 1.0]))
        self.assertEqual(w.hold_for(13), ([1.0, 1.0], 0, "cleared"))
        self.assertEqual(w.trips, 1)

    def test_a_stop_holds_zero_and_older_commands_are_ignored(self):
        w = Watchdog(2 * DELTA, DELTA)
        w.record(5, None)
        self.assertFalse(w.record(4, [1.0, 1.0]))
        self.assertEqual(w.hold_for(5), (None, int(c.StateFlags.STOPPED), None))
        # A command answering a future sample is never fresh.
        w.record(9, [1.0, 1.0])
        self.assertEqual(w.hold_for(6)[1], int(c.StateFlags.WATCHDOG))


if __name__ == "__main__":
    unittest.main()


class BackpressureTest(unittest.TestCase):
    def test_the_window_is_the_rust_plants(self):
        # The examples of shared::contract::backpressure::must_wait.
        w = c.BACKPRESSURE_WINDOW
        self.assertEqual(w, 256)
        self.assertFalse(must_wait(w, None))
        self.assertTrue(must_wait(w + 1, None))
        self.assertFalse(must_wait(1000, 1000 - w))
        self.assertTrue(must_wait(1000, 1000 - w - 1))
        self.assertEqual(c.RECORDER_STALL_S, 2.0)


class LatencySummaryTest(unittest.TestCase):
    def test_stays_bounded_however_many_samples(self):
        stats = Stats()
        stats.ipc_latency_us.add(50.0)
        size = len(stats.ipc_latency_us._buckets)
        for i in range(200_000):
            stats.ipc_latency_us.add(10.0 + (i % 997) * 0.5)
        self.assertEqual(len(stats.ipc_latency_us._buckets), size)
        self.assertFalse(hasattr(stats.ipc_latency_us, "append"), "no list of every value")
        self.assertEqual(stats.ipc_latency_us.count, 200_001)

    def test_summary_matches_the_exact_figures_within_a_bucket(self):
        values = [float(v) for v in range(1, 1001)] + [0.01, -3.0, 5e7]
        summary = LatencySummary()
        for v in values:
            summary.add(v)
        s = sorted(values)
        exact = lambda q: s[min(len(s) - 1, int(q * (len(s) - 1) + 0.5))]  # noqa: E731
        for q in (0.5, 0.99):
            self.assertAlmostEqual(summary.percentile(q), exact(q), delta=exact(q) * 0.011)
        d = summary.to_dict()
        self.assertEqual(set(d), {"count", "p50", "p99", "max", "min", "mean"})
        self.assertEqual((d["count"], d["min"], d["max"]), (len(values), -3.0, 5e7))
        self.assertAlmostEqual(d["mean"], sum(values) / len(values))
        self.assertEqual(sum(n for _, n in summary.histogram()), len(values))
        self.assertIsNone(LatencySummary().to_dict())
