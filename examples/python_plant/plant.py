#!/usr/bin/env python3
"""The unicycle plant of Section VI (Fontes & Magni 2003) in Python, written
against docs/plant-contract.md and PyPI iceoryx2==0.10.0 alone.

It first reads the run's scenario (the handshake: mmpc/<run-id>/scenario,
history 1) for delta, x0, t_max, Theta and X, and reports what it will do on
mmpc/<run-id>/plant/report. It is a lockstep plant: it publishes the state
sample k on
mmpc/<run-id>/plant/state, sleeps on the event service of the command topic
until the command answering k arrives, checks it (dimension, status, bounds),
holds it over one interval delta and repeats, until the state is in the
target set Theta, leaves X, or t_max is reached. Run it next to
`minmax-mpc run --plant external --mode lockstep --run-id ID` (see README.md).
"""

import argparse
import ctypes
import math
import os
import sys
import time

import iceoryx2 as iox2

STATE_CAPACITY = 8
CONTROL_CAPACITY = 4

# state_flags (docs/plant-contract.md)
IN_TARGET, LEFT_X, FINAL, WATCHDOG, STOPPED, LOCKSTEP, TIME_LIMIT = (1 << i for i in range(7))
APPLY, STOP = 0, 1
# event codes used here
EV_STARTED, EV_TARGET_REACHED, EV_LEFT_X, EV_TIME_LIMIT = 1, 10, 11, 12
EV_COMMAND_OUT_OF_BOUNDS, EV_COMMAND_WRONG_DIMENSION, EV_COMMAND_BAD_STATUS = 30, 31, 32


class StateSample(ctypes.Structure):
    """mmpc.StateSample.v1, 96 bytes."""

    _fields_ = [
        ("sequence", ctypes.c_uint64),
        ("time_s", ctypes.c_double),
        ("state", ctypes.c_double * STATE_CAPACITY),
        ("state_dim", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("overruns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "mmpc.StateSample.v1"


class Command(ctypes.Structure):
    """mmpc.Command.v1, 72 bytes."""

    _fields_ = [
        ("answers_sequence", ctypes.c_uint64),
        ("control", ctypes.c_double * CONTROL_CAPACITY),
        ("control_dim", ctypes.c_uint32),
        ("status", ctypes.c_uint32),
        ("compute_time_us", ctypes.c_double),
        ("command_sequence", ctypes.c_uint64),
        ("reason", ctypes.c_uint32),
        ("_reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "mmpc.Command.v1"


class Event(ctypes.Structure):
    """mmpc.Event.v1, 256 bytes."""

    _fields_ = [
        ("time_s", ctypes.c_double),
        ("sequence", ctypes.c_uint64),
        ("source", ctypes.c_uint32),
        ("level", ctypes.c_uint32),
        ("code", ctypes.c_uint32),
        ("text_len", ctypes.c_uint32),
        ("text", ctypes.c_uint8 * 224),
    ]

    @staticmethod
    def type_name() -> str:
        return "mmpc.Event.v1"


class ScenarioAnnouncement(ctypes.Structure):
    """mmpc.Scenario.v1, 264 bytes: the run's scenario (the handshake)."""

    _fields_ = [
        ("contract_version", ctypes.c_uint32),
        ("mode", ctypes.c_uint32),
        ("delta_s", ctypes.c_double),
        ("t_max_s", ctypes.c_double),
        ("watchdog_timeout_s", ctypes.c_double),
        ("state_dim", ctypes.c_uint32),
        ("control_dim", ctypes.c_uint32),
        ("x0", ctypes.c_double * STATE_CAPACITY),
        ("target_eps1", ctypes.c_double),
        ("target_eps2", ctypes.c_double),
        ("state_radius", ctypes.c_double),
        ("d_max", ctypes.c_double),
        ("control_min", ctypes.c_double),
        ("control_max", ctypes.c_double),
        ("prediction_horizon_s", ctypes.c_double),
        ("formulas", ctypes.c_uint32),
        ("run_id_len", ctypes.c_uint32),
        ("run_id", ctypes.c_uint8 * 64),
        ("model", ctypes.c_uint8 * 32),
    ]

    @staticmethod
    def type_name() -> str:
        return "mmpc.Scenario.v1"


class PlantReport(ctypes.Structure):
    """mmpc.PlantReport.v1, 168 bytes: what this plant will do."""

    _fields_ = [
        ("contract_version", ctypes.c_uint32),
        ("mode", ctypes.c_uint32),
        ("delta_s", ctypes.c_double),
        ("x0", ctypes.c_double * STATE_CAPACITY),
        ("state_dim", ctypes.c_uint32),
        ("kind", ctypes.c_uint32),
        ("pid", ctypes.c_uint32),
        ("name_len", ctypes.c_uint32),
        ("name", ctypes.c_uint8 * 32),
        ("disturbance", ctypes.c_uint8 * 32),
        ("watchdog_timeout_s", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "mmpc.PlantReport.v1"


CONTRACT_VERSION = 1
MODE_REALTIME, MODE_LOCKSTEP = 0, 1
KIND_OTHER = 3

# QoS of docs/plant-contract.md: every process must use the same numbers.
QOS = {
    "state": dict(history=1, buffer=1024, publishers=2, subscribers=8, nodes=12, notifiers=4, listeners=8),
    "command": dict(history=0, buffer=1024, publishers=2, subscribers=8, nodes=12, notifiers=4, listeners=8),
    "events": dict(history=0, buffer=1024, publishers=8, subscribers=8, nodes=12, notifiers=8, listeners=8),
    "handshake": dict(history=1, buffer=16, publishers=2, subscribers=8, nodes=12, notifiers=4, listeners=8),
}


def open_topic(node, name, payload, qos):
    """The publish-subscribe service and its event twin of the same name."""
    service_name = iox2.ServiceName.new(name)
    pubsub = (
        node.service_builder(service_name)
        .publish_subscribe(payload)
        .history_size(qos["history"])
        .subscriber_max_buffer_size(qos["buffer"])
        .max_publishers(qos["publishers"])
        .max_subscribers(qos["subscribers"])
        .max_nodes(qos["nodes"])
        .enable_safe_overflow(True)
        .open_or_create()
    )
    event = (
        node.service_builder(service_name)
        .event()
        .max_notifiers(qos["notifiers"])
        .max_listeners(qos["listeners"])
        .max_nodes(qos["nodes"])
        .open_or_create()
    )
    return pubsub, event


def read_scenario(node, prefix, timeout_s=30.0):
    """The run's scenario: waits (on its event service) until the
    controller has announced it; history 1 delivers it to a late joiner."""
    service, event = open_topic(node, f"{prefix}/scenario", ScenarioAnnouncement, QOS["handshake"])
    subscriber = service.subscriber_builder().create()
    listener = event.listener_builder().create()
    waited = 0.0
    while waited < timeout_s:
        received = subscriber.receive()
        if received is not None:
            return ScenarioAnnouncement.from_buffer_copy(received.payload().contents)
        listener.timed_wait(iox2.Duration.from_millis(100))
        waited += 0.1
    raise SystemExit(f"no scenario announced on {prefix}/scenario within {timeout_s} s")


def step(x, u, d, dt):
    """One interval with u and d held: exact for bang-bang controls."""
    px, py, th = x
    gain = 1.0 + d
    if u[0] == u[1]:
        v = gain * (u[0] + u[1])
        return [px + v * dt * math.cos(th), py + v * dt * math.sin(th), th]
    if u[0] == -u[1]:
        th = th + gain * (u[0] - u[1]) * dt
        return [px, py, math.remainder(th, 2 * math.pi) if abs(th) >= math.pi else th]
    n = 100  # anything else: small Euler steps
    for _ in range(n):
        v = gain * (u[0] + u[1])
        px, py = px + v * dt / n * math.cos(th), py + v * dt / n * math.sin(th)
        th += gain * (u[0] - u[1]) * dt / n
    return [px, py, math.remainder(th, 2 * math.pi)]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run-id", required=True)
    p.add_argument("--x0", help="x,y,theta (default: the scenario's)")
    p.add_argument("--delta", type=float, help="seconds (default: the scenario's; another one is refused)")
    p.add_argument("--disturbance", type=float, default=0.0, help="constant d in [-0.2, 0.2]")
    # Faults, for the tests of the contract's checks:
    p.add_argument("--claim-target-at", type=int, help="flag IN_TARGET|FINAL at this sample, in Theta or not")
    p.add_argument("--hang-at", type=int, help="stop answering at this sample (sleep until killed)")
    args = p.parse_args()

    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    # Named mmpc/<run-id>/plant so that liveness and restart see this plant.
    node = iox2.NodeBuilder.new().name(iox2.NodeName.new(f"mmpc/{args.run_id}/plant")).create(iox2.ServiceType.Ipc)
    prefix = f"mmpc/{args.run_id}"
    scenario = read_scenario(node, prefix)
    delta = args.delta if args.delta is not None else scenario.delta_s
    x = [float(v) for v in args.x0.split(",")] if args.x0 else list(scenario.x0[:3])
    # Theta = {|(x, y)| <= eps1 and |wrap(theta)| <= eps2}, X = {|(x, y)| <= R}: from the scenario.
    radius, eps1, eps2 = scenario.state_radius, scenario.target_eps1, scenario.target_eps2
    max_steps = math.ceil(scenario.t_max_s / delta)
    # The report: what this plant will do (the controller compares it with the scenario).
    report_service, report_event = open_topic(node, f"{prefix}/plant/report", PlantReport, QOS["handshake"])
    report_publisher = report_service.publisher_builder().create()
    report_notifier = report_event.notifier_builder().create()
    report = PlantReport(contract_version=CONTRACT_VERSION, mode=MODE_LOCKSTEP, delta_s=delta, state_dim=3,
                         kind=KIND_OTHER, pid=os.getpid(), watchdog_timeout_s=0.0)
    report.x0[0], report.x0[1], report.x0[2] = x
    for field, text in (("name", "python plant.py"), ("disturbance", f"const:{args.disturbance}")):
        for i, b in enumerate(text.encode()[:32]):
            getattr(report, field)[i] = b
    report.name_len = len("python plant.py")
    report_publisher.send_copy(report)
    report_notifier.notify()
    command_service, command_event = open_topic(node, f"{prefix}/controller/command", Command, QOS["command"])
    commands = command_service.subscriber_builder().create()
    command_listener = command_event.listener_builder().create()
    state_service, state_event = open_topic(node, f"{prefix}/plant/state", StateSample, QOS["state"])
    state_publisher = state_service.publisher_builder().create()
    state_notifier = state_event.notifier_builder().create()
    events_service, events_event = open_topic(node, f"{prefix}/events", Event, QOS["events"])
    events_publisher = events_service.publisher_builder().create()
    events_notifier = events_event.notifier_builder().create()

    def event(level, code, k, text):
        e = Event(time_s=k * delta, sequence=k, source=1, level=level, code=code)
        data = text.encode()[:224]
        e.text_len = len(data)
        for i, b in enumerate(data):
            e.text[i] = b
        events_publisher.send_copy(e)
        events_notifier.notify()

    event(1, EV_STARTED, 0, "python plant started (lockstep)")
    k, prev_flags, left_x = 0, 0, False
    outcome = "interrupted"
    while True:
        flags = LOCKSTEP | prev_flags
        if left_x:
            flags |= LEFT_X | FINAL
            outcome = "left_x"
        elif math.hypot(x[0], x[1]) <= eps1 and abs(math.remainder(x[2], 2 * math.pi)) <= eps2:
            flags |= IN_TARGET | FINAL
            outcome = "reached"
        elif args.claim_target_at is not None and k >= args.claim_target_at:
            flags |= IN_TARGET | FINAL  # a claim the controller checks against Theta
            outcome = "reached"
        elif k >= max_steps:
            flags |= TIME_LIMIT | FINAL
            outcome = "time_limit"
        if args.hang_at is not None and k >= args.hang_at:
            while True:
                time.sleep(1.0)
        sample = StateSample(sequence=k, time_s=k * delta, state_dim=3, flags=flags)
        sample.state[0], sample.state[1], sample.state[2] = x
        state_publisher.send_copy(sample)
        state_notifier.notify()
        if flags & FINAL:
            code = {"reached": EV_TARGET_REACHED, "left_x": EV_LEFT_X}.get(outcome, EV_TIME_LIMIT)
            event(1, code, k, f"final sample at t = {k * delta:.4f} s")
            break
        command = None
        while command is None:
            while True:
                received = commands.receive()
                if received is None:
                    break
                c = received.payload().contents
                if c.answers_sequence == k:
                    command = Command.from_buffer_copy(c)
            if command is not None:
                break
            try:
                command_listener.timed_wait(iox2.Duration.from_millis(100))
            except Exception:  # a signal: stop
                return 3
            # a controller that connected late gets the history sample (and the report)
            state_publisher.update_connections()
            state_notifier.notify()
            report_publisher.update_connections()
            report_notifier.notify()
        u, prev_flags = [0.0, 0.0], 0
        if command.control_dim != 2:
            event(2, EV_COMMAND_WRONG_DIMENSION, k, f"control_dim = {command.control_dim}")
            prev_flags = STOPPED
        elif command.status == STOP:
            prev_flags = STOPPED
        elif command.status != APPLY:
            event(2, EV_COMMAND_BAD_STATUS, k, f"status = {command.status}")
            prev_flags = STOPPED
        elif not all(math.isfinite(v) and -1.0 <= v <= 1.0 for v in command.control[:2]):
            event(2, EV_COMMAND_OUT_OF_BOUNDS, k, f"control = {list(command.control[:2])}")
            prev_flags = STOPPED
        else:
            u = list(command.control[:2])
        x_next = step(x, u, args.disturbance, delta)
        left_x = math.hypot(x_next[0], x_next[1]) > radius
        x, k = x_next, k + 1
    print(f"{outcome} at t = {k * delta:.3f} s after {k} intervals, x = {x}")
    return {"reached": 0, "left_x": 4}.get(outcome, 3)


if __name__ == "__main__":
    sys.exit(main())
