"""The plant runtime: everything the contract asks of a plant, around your
model's ``step``.

You give it a function ``step(x, u, dt) -> x_next`` (your simulator or a
call to your robot); it does the rest, as the Rust plant runtime does:

* names the node ``mmpc/<run_id>/plant`` (liveness, restart);
* reads the scenario announcement (the handshake) — δ, mode, x0, t_max,
  Θ, X, U, the dimensions and the watchdog timeout all come from there —
  and publishes a :class:`~minmax_mpc_plant.contract.PlantReport` of what it
  will do, refreshed every 100 ms so a late controller still gets it;
* samples at ``t_k = k δ``: lockstep (advance on the answer to sample k) or
  realtime (absolute deadlines ``start + k δ``, slept in a WaitSet, overruns
  counted and reported);
* checks every command (dimension, status, finite and in U) and holds
  ``u = 0`` on a rejected or STOP command;
* realtime watchdog: a command answering ``t_j`` is held while
  ``t_k - t_j < timeout``, else ``u = 0`` with ``WATCHDOG`` flagged;
* the flags (IN_TARGET, LEFT_X, FINAL, TIME_LIMIT, ...), the end of run
  (FINAL, wait for its answer, linger 300 ms), events and latency figures;
* lockstep: the recorder's backpressure, as the Rust plant
  (shared/src/contract/backpressure.rs): sample k is not published until a
  living recorder has taken in k - BACKPRESSURE_WINDOW, so the recording
  loses nothing however loaded the machine; a recorder that takes nothing
  in for RECORDER_STALL_S is reported (``recorder_behind``) and no longer
  waited for.

Approximation: X is checked at the samples (a ``step`` that leaves X and
comes back within one interval is not seen), as for any real robot.
"""

import ctypes
import math
import os
import time
from dataclasses import dataclass, field
from typing import Callable, List, Optional, Sequence

from . import contract as c
from .ports import Reader, Terminated, Writer, create_node, read_scenario

# How long the plant waits for the answer to its FINAL sample, s.
FINAL_ANSWER_LOCKSTEP_S = 1.0
# Ports stay open this long after the final sample, s (readers get it).
FINAL_LINGER_S = 0.3
# A realtime sample later than this fraction of δ is an overrun.
OVERRUN_TOLERANCE = 0.1
# The last stretch before a deadline is slept with time.sleep (precise).
FINE_WAIT_S = 0.001
# Exit codes, as `minmax-mpc plant`: 0 reached, 3 time limit or stopped,
# 4 left X, 6 refused by the controller's handshake check.
EXIT_CODES = {"reached": 0, "time_limit": 3, "interrupted": 3, "left_x": 4, "refused": 6}

StepFn = Callable[[List[float], List[float], float], Sequence[float]]


def wrap_to_pi(angle: float) -> float:
    """``angle`` wrapped to [-π, π), as the controller wraps it."""
    wrapped = (angle + math.pi) % (2 * math.pi) - math.pi
    return wrapped - 2 * math.pi if wrapped >= math.pi else wrapped


def _text(field_bytes) -> str:
    raw = bytes(field_bytes)
    return raw.split(b"\0", 1)[0].decode("utf-8", "replace")


def _put_text(array, text: str) -> int:
    data = text.encode("utf-8")[: len(array)]
    while data:
        try:
            data.decode("utf-8")
            break
        except UnicodeDecodeError:
            data = data[:-1]
    for i, b in enumerate(data):
        array[i] = b
    return len(data)


@dataclass
class Scenario:
    """The run's scenario, read from the announcement."""

    run_id: str
    model: str
    mode: c.Mode
    delta_s: float
    t_max_s: float
    watchdog_timeout_s: float
    state_dim: int
    control_dim: int
    x0: List[float]
    target_eps1: float
    target_eps2: float
    state_radius: float
    control_min: float
    control_max: float

    @classmethod
    def from_announcement(cls, a: c.ScenarioAnnouncement) -> "Scenario":
        state_dim = min(a.state_dim, c.STATE_CAPACITY)
        return cls(
            run_id=bytes(a.run_id[: min(a.run_id_len, c.RUN_ID_CAPACITY)]).decode("utf-8", "replace"),
            model=_text(a.model),
            mode=c.Mode(a.mode),
            delta_s=a.delta_s,
            t_max_s=a.t_max_s,
            watchdog_timeout_s=a.watchdog_timeout_s,
            state_dim=state_dim,
            control_dim=min(a.control_dim, c.CONTROL_CAPACITY),
            x0=list(a.x0[:state_dim]),
            target_eps1=a.target_eps1,
            target_eps2=a.target_eps2,
            state_radius=a.state_radius,
            control_min=a.control_min,
            control_max=a.control_max,
        )

    @property
    def max_steps(self) -> int:
        """The final sample's k: ``⌈t_max / δ⌉``."""
        return math.ceil(self.t_max_s / self.delta_s)

    def in_target(self, x: Sequence[float]) -> bool:
        """x ∈ Θ, the controller's formula for the announced model."""
        if self.model == "unicycle":
            return math.hypot(x[0], x[1]) <= self.target_eps1 and abs(wrap_to_pi(x[2])) <= self.target_eps2
        raise NotImplementedError(f"model '{self.model}': pass in_target= to PlantRuntime")

    def in_state_constraint(self, x: Sequence[float]) -> bool:
        """x ∈ X for the announced model."""
        if self.model == "unicycle":
            return math.hypot(x[0], x[1]) <= self.state_radius
        raise NotImplementedError(f"model '{self.model}': pass in_state_constraint= to PlantRuntime")


def check_command(command: c.Command, scenario: Scenario):
    """``(u, None)`` for a valid APPLY, ``(None, None)`` for a STOP, and
    ``(None, (code, text))`` for a command the plant must reject."""
    if command.control_dim != scenario.control_dim:
        return None, (c.EventCode.COMMAND_WRONG_DIMENSION,
                      f"control_dim = {command.control_dim}, the model has {scenario.control_dim}")
    if command.status == c.CommandStatus.STOP:
        return None, None
    if command.status != c.CommandStatus.APPLY:
        return None, (c.EventCode.COMMAND_BAD_STATUS, f"status = {command.status}")
    u = list(command.control[: scenario.control_dim])
    for i, v in enumerate(u):
        if not (math.isfinite(v) and scenario.control_min <= v <= scenario.control_max):
            return None, (c.EventCode.COMMAND_OUT_OF_BOUNDS,
                          f"control[{i}] = {v} outside [{scenario.control_min}, {scenario.control_max}]")
    return u, None


class Watchdog:
    """Which control to hold over the interval opened by sample k (the
    contract's rule, as plant/src/watchdog.rs)."""

    def __init__(self, timeout_s: float, delta_s: float):
        self.timeout_s, self.delta_s = timeout_s, delta_s
        self.newest = None  # (answers_sequence, u or None for a stop)
        self.tripped = False
        self.trips = 0

    def record(self, answers: int, u: Optional[List[float]]) -> bool:
        """Records a command (u None: a stop or rejected one); False if older
        than the newest one (ignored)."""
        if self.newest is not None and answers < self.newest[0]:
            return False
        self.newest = (answers, u)
        return True

    def hold_for(self, k: int):
        """``(u or None, flag, transition)``: what to hold over interval k,
        its flag (0, STOPPED or WATCHDOG) and "tripped"/"cleared"/None."""
        fresh = None
        if self.newest is not None:
            j, u = self.newest
            if j <= k and (k - j) * self.delta_s < self.timeout_s - 1e-9 * self.delta_s:
                fresh = self.newest
        if fresh is None:
            held, flag = None, c.StateFlags.WATCHDOG
        elif fresh[1] is None:
            held, flag = None, c.StateFlags.STOPPED
        else:
            held, flag = fresh[1], 0
        transition = None
        if flag == c.StateFlags.WATCHDOG and not self.tripped and self.newest is not None:
            self.tripped, self.trips, transition = True, self.trips + 1, "tripped"
        elif flag != c.StateFlags.WATCHDOG and self.tripped:
            self.tripped, transition = False, "cleared"
        return held, int(flag), transition


def must_wait(k: int, recorded: Optional[int]) -> bool:
    """A lockstep plant about to publish sample k must wait, given the newest
    sequence the recorder has taken in (None: nothing yet); as
    ``shared::contract::backpressure::must_wait``."""
    return k > (c.BACKPRESSURE_WINDOW if recorded is None else recorded + c.BACKPRESSURE_WINDOW)


class RecorderBackpressure:
    """What a lockstep plant knows of the recorder's progress (the newest
    state sequence it took in, on the ``recorder_progress`` topic, history 1)."""

    # How long one wait for the recorder's progress sleeps, s.
    POLL_S = 0.005

    def __init__(self, node, run_id: str):
        self._reader = Reader(node, run_id, "recorder_progress", ctypes.c_uint64)
        self.recorded: Optional[int] = None
        # The recorder stalled and was reported: not waited for until it
        # takes samples in again.
        self.given_up = False

    def update(self) -> bool:
        """Takes in the recorder's newest progress; True if it advanced."""
        before = self.recorded
        while (value := self._reader.receive()) is not None:
            v = int(value.value)
            self.recorded = v if self.recorded is None else max(self.recorded, v)
        return self.recorded != before

    def hold(self, k: int, report) -> None:
        """Returns when sample k may be published: the recorder took in
        k - BACKPRESSURE_WINDOW, or there is no recorder, or it stalled for
        RECORDER_STALL_S (then ``report(text)`` is called once). Raises
        :class:`Terminated` on SIGINT/SIGTERM."""
        if self.update():
            self.given_up = False
        if self.given_up or not must_wait(k, self.recorded):
            return
        since = time.monotonic()
        while True:
            if self._reader.publisher_count() == 0:
                return  # no recorder (or it left): nothing to wait for
            self._reader.wait(self.POLL_S)
            self.update()
            if not must_wait(k, self.recorded):
                return
            if time.monotonic() - since >= c.RECORDER_STALL_S:
                self.given_up = True
                report(f"the recorder took in nothing for {c.RECORDER_STALL_S:.1f} s (newest sample "
                       f"{self.recorded}, plant at {k}): lockstep no longer waits for it, the recording "
                       f"may miss samples")
                return


class LatencySummary:
    """A bounded streaming summary of latencies (µs): count, min, max, mean
    and a fixed histogram of logarithmic buckets, 1 % wide from 0.1 µs to
    about 10 s, plus one bucket below and one above. A long run keeps the
    same few kB however many samples it takes (the plant used to keep every
    value: about 33 bytes a sample, 170 MB a day at 60 Hz). The
    percentiles come from the histogram, within one bucket (1 %)."""

    LOWEST_US = 0.1
    GROWTH = 1.01
    BUCKETS = 1854  # ceil(log(1e7 / 0.1) / log(1.01)) + 2

    def __init__(self) -> None:
        self.count = 0
        self.min = math.inf
        self.max = -math.inf
        self._sum = 0.0
        self._buckets = [0] * self.BUCKETS

    def _bucket(self, value: float) -> int:
        if not value > self.LOWEST_US:  # also NaN
            return 0
        index = 1 + int(math.log(value / self.LOWEST_US) / math.log(self.GROWTH))
        return min(index, self.BUCKETS - 1)

    def _value_of(self, index: int) -> float:
        """The upper edge of bucket ``index`` (clamped to the extremes seen)."""
        edge = self.LOWEST_US * self.GROWTH ** index
        return min(max(edge, self.min), self.max)

    def add(self, value: float) -> None:
        self.count += 1
        self.min = min(self.min, value)
        self.max = max(self.max, value)
        self._sum += value
        self._buckets[self._bucket(value)] += 1

    def __len__(self) -> int:
        return self.count

    @property
    def mean(self) -> float:
        return self._sum / self.count if self.count else math.nan

    def percentile(self, q: float) -> float:
        """The value at quantile ``q`` (nearest rank), within one bucket."""
        if not self.count:
            return math.nan
        rank = min(self.count, max(1, int(q * (self.count - 1) + 0.5) + 1))
        seen = 0
        for index, n in enumerate(self._buckets):
            seen += n
            if seen >= rank:
                return self._value_of(index)
        return self.max

    def histogram(self) -> List[List[float]]:
        """``[upper edge µs, count]`` of every non-empty bucket, increasing."""
        return [[self._value_of(i), n] for i, n in enumerate(self._buckets) if n]

    def to_dict(self) -> Optional[dict]:
        """The summary as the Rust plant writes it into ``plant-stats.json``
        (``count``, ``p50``, ``p99``, ``max``) plus ``min`` and ``mean``;
        ``None`` without a value."""
        if not self.count:
            return None
        return {"count": self.count, "p50": self.percentile(0.5), "p99": self.percentile(0.99),
                "max": self.max, "min": self.min, "mean": self.mean}


def _percentiles(values: LatencySummary) -> str:
    if not values.count:
        return "no latency samples"
    return f"p50 {values.percentile(0.5):.1f} p99 {values.percentile(0.99):.1f} max {values.max:.1f}"


@dataclass
class Stats:
    """What the run did (also the text of the final `stopping` event)."""

    outcome: str = "interrupted"
    samples: int = 0
    overruns: int = 0
    watchdog_trips: int = 0
    rejected_commands: int = 0
    stale_commands: int = 0
    x_final: List[float] = field(default_factory=list)
    t_final_s: float = 0.0
    ipc_latency_us: LatencySummary = field(default_factory=LatencySummary)

    @property
    def exit_code(self) -> int:
        return EXIT_CODES.get(self.outcome, 1)


class PlantRuntime:
    """One plant run. ``mode``, ``delta_s`` and ``x0`` default to the
    scenario's; give others only for a plant that cannot follow it (the
    controller then refuses a wrong mode or δ, and warns on another x0)."""

    def __init__(self, run_id: str, step: StepFn, *, name: str = "python plant",
                 kind: c.PlantKind = c.PlantKind.OTHER, disturbance: str = "unknown",
                 mode: Optional[c.Mode] = None, delta_s: Optional[float] = None,
                 x0: Optional[Sequence[float]] = None, scenario_timeout_s: float = 30.0,
                 in_target: Optional[Callable] = None, in_state_constraint: Optional[Callable] = None):
        self.run_id, self.step, self.name, self.kind = run_id, step, name, kind
        self.node = create_node(run_id, "plant")
        self.scenario = Scenario.from_announcement(read_scenario(self.node, run_id, scenario_timeout_s))
        s = self.scenario
        self.mode = c.Mode(mode if mode is not None else s.mode)
        self.delta_s = delta_s if delta_s is not None else s.delta_s
        self.x = list(x0 if x0 is not None else s.x0)
        self.in_target = in_target or s.in_target
        self.in_state_constraint = in_state_constraint or s.in_state_constraint
        self.watchdog = Watchdog(s.watchdog_timeout_s, self.delta_s)
        self.stats = Stats()
        self.k = 0
        self._interval_flags = 0
        self._answered = False
        self._sent_at = time.perf_counter()
        self._left_x = False
        self._refused = False
        self._last_refresh = 0.0
        self._report = Writer(self.node, run_id, "plant_report", c.PlantReport)
        self._state = Writer(self.node, run_id, "state", c.StateSample)
        self._events = Writer(self.node, run_id, "events", c.Event)
        self.commands = Reader(self.node, run_id, "command", c.Command)
        self._report.send(self.report(disturbance))

    def report(self, disturbance: str) -> c.PlantReport:
        """The handshake confirmation: what this plant will do."""
        r = c.PlantReport(contract_version=c.CONTRACT_VERSION, mode=int(self.mode), delta_s=self.delta_s,
                          state_dim=len(self.x), kind=int(self.kind), pid=os.getpid(),
                          watchdog_timeout_s=self.scenario.watchdog_timeout_s if self.mode == c.Mode.REALTIME else 0.0)
        for i, v in enumerate(self.x[: c.STATE_CAPACITY]):
            r.x0[i] = v
        r.name_len = _put_text(r.name, self.name)
        _put_text(r.disturbance, disturbance)
        return r

    # -- contract I/O -----------------------------------------------------
    def event(self, level: c.EventLevel, code: c.EventCode, text: str) -> None:
        e = c.Event(time_s=self.k * self.delta_s, sequence=self.k, source=c.EventSource.PLANT,
                    level=int(level), code=int(code))
        e.text_len = _put_text(e.text, text)
        self._events.send(e)

    def refresh(self, force: bool = False) -> None:
        """Every 100 ms: connect late subscribers (controller, recorder) and
        hand them the history (the report and the current sample)."""
        now = time.monotonic()
        if force or now - self._last_refresh >= c.REPORT_REFRESH_S:
            self._last_refresh = now
            self._report.refresh()
            self._state.refresh()

    def flags(self) -> int:
        """The flags of sample k; sets ``stats.outcome`` if it is final."""
        flags = self._interval_flags
        if self.mode == c.Mode.LOCKSTEP:
            flags |= c.StateFlags.LOCKSTEP
        if self._left_x:
            flags |= c.StateFlags.LEFT_X | c.StateFlags.FINAL
            self.stats.outcome = "left_x"
        elif self.in_target(self.x):
            flags |= c.StateFlags.IN_TARGET | c.StateFlags.FINAL
            self.stats.outcome = "reached"
        elif self.k >= self.scenario.max_steps:
            flags |= c.StateFlags.TIME_LIMIT | c.StateFlags.FINAL
            self.stats.outcome = "time_limit"
        return int(flags)

    def publish(self) -> bool:
        """Publishes sample k; True if it is the final one."""
        flags = self.flags()
        sample = c.StateSample(sequence=self.k, time_s=self.k * self.delta_s, state_dim=len(self.x),
                               flags=flags, overruns=self.stats.overruns)
        for i, v in enumerate(self.x):
            sample.state[i] = v
        self._sent_at = time.perf_counter()
        self._state.send(sample)
        self.stats.samples += 1
        self.stats.t_final_s, self.stats.x_final = sample.time_s, list(self.x)
        if flags & c.StateFlags.FINAL:
            code = {"reached": c.EventCode.TARGET_REACHED, "left_x": c.EventCode.LEFT_STATE_CONSTRAINT}
            self.event(c.EventLevel.INFO, code.get(self.stats.outcome, c.EventCode.TIME_LIMIT),
                       f"final sample at t = {sample.time_s:.4f} s")
            return True
        return False

    def take(self, command: c.Command):
        """Checks a command; returns u (None: hold zero). Notes the latency of
        the first answer to sample k and a refusal by the controller."""
        if command.answers_sequence == self.k and not self._answered:
            self._answered = True
            round_trip_us = (time.perf_counter() - self._sent_at) * 1e6
            self.stats.ipc_latency_us.add(round_trip_us - command.compute_time_us)
        u, rejection = check_command(command, self.scenario)
        if rejection is not None:
            self.stats.rejected_commands += 1
            self.event(c.EventLevel.WARN, rejection[0],
                       f"rejected the command answering sample {command.answers_sequence}: {rejection[1]}; holding u = 0")
        elif u is None and command.reason in c.REFUSAL_CODES:
            # The controller refuses the run (handshake_mismatch, a false
            # claim, ...): stop, do not go on.
            self._refused = True
        return u

    def end_interval(self, u: Optional[List[float]], flag: int) -> None:
        """Holds u (zero if None) over [t_k, t_k+1) and moves to k + 1."""
        held = u if u is not None else [0.0] * self.scenario.control_dim
        self.x = [float(v) for v in self.step(list(self.x), held, self.delta_s)]
        if len(self.x) > 2 and self.scenario.model == "unicycle":
            self.x[2] = wrap_to_pi(self.x[2])
        if not (all(math.isfinite(v) for v in self.x) and self.in_state_constraint(self.x)):
            self._left_x = True
        self._interval_flags = flag
        self.k += 1

    def await_final_answer(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if any(cmd.answers_sequence == self.k for cmd in self.commands.drain()):
                return
            self.commands.wait(min(deadline - time.monotonic(), c.REPORT_REFRESH_S))

    # -- the two clocks -----------------------------------------------------
    def run(self) -> Stats:
        """Runs until the final sample or a signal; returns the statistics."""
        self.event(c.EventLevel.INFO, c.EventCode.STARTED,
                   f"{self.name} started ({self.mode.name.lower()}, δ = {self.delta_s:.6f} s)")
        self.refresh(force=True)
        try:
            if self.mode == c.Mode.LOCKSTEP:
                self._lockstep()
            else:
                self._realtime()
        except (Terminated, KeyboardInterrupt):
            self.stats.outcome = "interrupted"
        if self._refused:
            self.stats.outcome = "refused"
        self.stats.watchdog_trips = self.watchdog.trips
        s = self.stats
        self.event(c.EventLevel.INFO, c.EventCode.STOPPING,
                   f"{s.outcome} after {s.samples} samples; overruns {s.overruns}, watchdog trips "
                   f"{s.watchdog_trips}, rejected commands {s.rejected_commands}; IPC latency µs "
                   f"{_percentiles(s.ipc_latency_us)}")
        if s.outcome not in ("interrupted", "refused"):
            time.sleep(FINAL_LINGER_S)
        return s

    def _lockstep(self) -> None:
        try:
            recorder = RecorderBackpressure(self.node, self.run_id)
        except Exception as error:  # noqa: BLE001 - iceoryx2 raises its own types
            # A plant that cannot open the topic runs as before (no recorder
            # can be attached through it either).
            self.event(c.EventLevel.WARN, c.EventCode.RECORDER_BEHIND,
                       f"cannot open the recorder's progress topic ({error}): lockstep does not wait for it")
            recorder = None
        while not self._refused:
            if recorder is not None:
                recorder.hold(self.k, lambda text: self.event(c.EventLevel.WARN, c.EventCode.RECORDER_BEHIND, text))
            if self.publish():
                self.await_final_answer(FINAL_ANSWER_LOCKSTEP_S)
                return
            self._answered = False
            command = None
            while command is None:
                for cmd in self.commands.drain():
                    if cmd.answers_sequence == self.k and command is None:
                        command = cmd
                    else:
                        self.stats.stale_commands += 1
                if command is None and not self.commands.wait(c.REPORT_REFRESH_S):
                    # Nothing for 100 ms: a controller that (re)connected
                    # late gets the current sample and the report again.
                    self.refresh(force=True)
            u = self.take(command)
            self.end_interval(u, 0 if u is not None else int(c.StateFlags.STOPPED))

    def _realtime(self) -> None:
        delta = self.delta_s
        start = time.perf_counter()
        while not self._refused:
            lateness = time.perf_counter() - (start + self.k * delta)
            if lateness > OVERRUN_TOLERANCE * delta:
                self.stats.overruns += 1
                if self.stats.overruns <= 10 or self.stats.overruns % 100 == 0:
                    self.event(c.EventLevel.WARN, c.EventCode.DEADLINE_OVERRUN,
                               f"sample published {lateness * 1e6:.0f} µs after its instant "
                               f"(overrun {self.stats.overruns})")
            if self.publish():
                self.await_final_answer(max(2 * delta, 0.2))
                return
            self._answered = False
            deadline = start + (self.k + 1) * delta
            while True:
                for cmd in self.commands.drain():
                    if cmd.answers_sequence > self.k:
                        self.stats.stale_commands += 1  # from another plant instance: ignored
                        continue
                    self.watchdog.record(cmd.answers_sequence, self.take(cmd))
                remaining = deadline - time.perf_counter()
                if remaining <= 0:
                    break
                if remaining > 2 * FINE_WAIT_S:
                    self.commands.wait(remaining - FINE_WAIT_S)
                else:
                    time.sleep(remaining)
            self.refresh()
            u, flag, transition = self.watchdog.hold_for(self.k)
            if transition == "tripped":
                self.event(c.EventLevel.WARN, c.EventCode.WATCHDOG_TRIPPED,
                           "no fresh command within the watchdog timeout: holding u = 0")
            elif transition == "cleared":
                self.event(c.EventLevel.INFO, c.EventCode.WATCHDOG_CLEARED, "fresh commands are back: resuming")
            self.end_interval(u, flag)


def run_plant(run_id: str, step: StepFn, **options) -> Stats:
    """Runs one plant (see :class:`PlantRuntime` for the options)."""
    return PlantRuntime(run_id, step, **options).run()
