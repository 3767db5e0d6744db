# GENERATED from the Rust contract (shared/src/contract/python.rs). Do not edit.
# Regenerate: MMPC_REGENERATE_PYTHON=1 cargo test -p shared --lib python_module
"""The run's payloads, codes, QoS and service names, as the Rust side defines them."""

import ctypes
import enum
from typing import NamedTuple

CONTRACT_VERSION = 1
STATE_CAPACITY = 8
CONTROL_CAPACITY = 4
DISTURBANCE_CAPACITY = 4
EVENT_TEXT_CAPACITY = 224
RUN_ID_CAPACITY = 64
NAME_CAPACITY = 32
BACKPRESSURE_WINDOW = 256
TIME_TOLERANCE_S = 1e-6
PLANT_GRACE_S = 3.0
STALL_INTERVALS = 10.0
FINAL_ANSWER_TIMEOUT_S = 2.0
REPORT_REFRESH_S = 0.1
RECORDER_STALL_S = 2.0


class StateFlags(enum.IntFlag):
    """Bits of StateSample.flags."""

    IN_TARGET = 1
    LEFT_X = 2
    FINAL = 4
    WATCHDOG = 8
    STOPPED = 16
    LOCKSTEP = 32
    TIME_LIMIT = 64


class CommandStatus(enum.IntEnum):
    """Values of Command.status."""

    APPLY = 0
    STOP = 1


class Mode(enum.IntEnum):
    """Values of the handshake's mode."""

    REALTIME = 0
    LOCKSTEP = 1


class PlantKind(enum.IntEnum):
    """Values of PlantReport.kind."""

    SIMULATOR = 1
    HARDWARE = 2
    OTHER = 3


class EventSource(enum.IntEnum):
    """Values of Event.source."""

    PLANT = 1
    CONTROLLER = 2
    RECORDER = 3
    LAUNCHER = 4


class EventLevel(enum.IntEnum):
    """Values of Event.level."""

    INFO = 1
    WARN = 2
    ERROR = 3


class EventCode(enum.IntEnum):
    """Event codes (Event.code); the names are the contract's snake_case names, upper-cased."""

    STARTED = 1
    STOPPING = 2
    WAITING_FOR_CONTROLLER = 3
    HANDSHAKE_CONFIRMED = 4
    TARGET_REACHED = 10
    LEFT_STATE_CONSTRAINT = 11
    TIME_LIMIT = 12
    SAMPLE_NOT_FINITE = 20
    SAMPLE_OUTSIDE_X = 21
    SAMPLE_OUT_OF_ORDER = 22
    SAMPLE_REPEATED = 23
    SAMPLE_WRONG_DIMENSION = 24
    POLICY_FAILED = 25
    COMMAND_OUT_OF_BOUNDS = 30
    COMMAND_WRONG_DIMENSION = 31
    COMMAND_BAD_STATUS = 32
    COMMAND_STOP = 33
    COMMAND_STALE = 34
    WATCHDOG_TRIPPED = 40
    WATCHDOG_CLEARED = 41
    DEADLINE_OVERRUN = 42
    SAMPLE_GAP = 43
    PLANT_STALLED = 44
    PEER_GONE = 50
    PEER_APPEARED = 51
    PLANT_LOST = 52
    HANDSHAKE_MISMATCH = 60
    DELTA_MISMATCH = 61
    MODE_MISMATCH = 62
    TARGET_CLAIM_MISMATCH = 63
    X0_DIFFERS = 64
    LEFT_X_CLAIM_MISMATCH = 65
    TIME_LIMIT_CLAIM_MISMATCH = 66
    MEASUREMENT_LOST = 70
    ACTUATION_LOST = 71
    RECORDER_BEHIND = 72
    SAMPLES_DROPPED = 73


# A STOP with one of these reasons: the controller refuses the run (launcher exit 6).
REFUSAL_CODES = frozenset({EventCode.HANDSHAKE_MISMATCH, EventCode.DELTA_MISMATCH, EventCode.MODE_MISMATCH, EventCode.TARGET_CLAIM_MISMATCH, EventCode.LEFT_X_CLAIM_MISMATCH, EventCode.TIME_LIMIT_CLAIM_MISMATCH})


class Qos(NamedTuple):
    """The settings every process opens a topic with (open_or_create)."""

    history: int
    buffer: int
    publishers: int
    subscribers: int
    nodes: int
    notifiers: int
    listeners: int


QOS = {
    "state": Qos(history=1, buffer=1024, publishers=2, subscribers=8, nodes=12, notifiers=4, listeners=8),
    "command": Qos(history=0, buffer=1024, publishers=2, subscribers=8, nodes=12, notifiers=4, listeners=8),
    "diagnostics": Qos(history=0, buffer=1024, publishers=2, subscribers=8, nodes=12, notifiers=4, listeners=8),
    "ground_truth": Qos(history=0, buffer=1024, publishers=2, subscribers=8, nodes=12, notifiers=4, listeners=8),
    "events": Qos(history=0, buffer=1024, publishers=8, subscribers=8, nodes=12, notifiers=8, listeners=8),
    "scenario": Qos(history=1, buffer=16, publishers=2, subscribers=8, nodes=12, notifiers=4, listeners=8),
    "plant_report": Qos(history=1, buffer=16, publishers=2, subscribers=8, nodes=12, notifiers=4, listeners=8),
    "recorder_progress": Qos(history=1, buffer=4, publishers=2, subscribers=8, nodes=12, notifiers=4, listeners=8),
}


def service_names(run_id: str) -> dict:
    """The service name of every topic of run `run_id`."""
    return {
        "state": f"mmpc/{run_id}/plant/state",
        "command": f"mmpc/{run_id}/controller/command",
        "diagnostics": f"mmpc/{run_id}/controller/diagnostics",
        "ground_truth": f"mmpc/{run_id}/plant/ground_truth",
        "events": f"mmpc/{run_id}/events",
        "scenario": f"mmpc/{run_id}/scenario",
        "plant_report": f"mmpc/{run_id}/plant/report",
        "recorder_progress": f"mmpc/{run_id}/recorder/progress",
    }


def node_name(run_id: str, role: str) -> str:
    """The iceoryx2 node name liveness and the restart rule look for."""
    return f"mmpc/{run_id}/{role}"


class StateSample(ctypes.Structure):
    """mmpc.StateSample.v1, 96 bytes, alignment 8."""

    _fields_ = [
        ("sequence", ctypes.c_uint64),
        ("time_s", ctypes.c_double),
        ("state", ctypes.c_double * 8),
        ("state_dim", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("overruns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "mmpc.StateSample.v1"


class Command(ctypes.Structure):
    """mmpc.Command.v1, 72 bytes, alignment 8."""

    _fields_ = [
        ("answers_sequence", ctypes.c_uint64),
        ("control", ctypes.c_double * 4),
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


class Diagnostics(ctypes.Structure):
    """mmpc.Diagnostics.v1, 1632 bytes, alignment 8."""

    _fields_ = [
        ("answers_sequence", ctypes.c_uint64),
        ("time_s", ctypes.c_double),
        ("value", ctypes.c_double),
        ("value_kaux", ctypes.c_double),
        ("solve_time_us", ctypes.c_double),
        ("policy", ctypes.c_uint32),
        ("lambda_intervals", ctypes.c_uint32),
        ("lambda_row_len", ctypes.c_uint32),
        ("control_dim", ctypes.c_uint32),
        ("state_dim", ctypes.c_uint32),
        ("prediction_len", ctypes.c_uint32),
        ("lambda", ctypes.c_double * 64),
        ("prediction", ctypes.c_double * 128),
        ("solve_status", ctypes.c_uint8 * 32),
    ]

    @staticmethod
    def type_name() -> str:
        return "mmpc.Diagnostics.v1"


class GroundTruth(ctypes.Structure):
    """mmpc.GroundTruth.v1, 96 bytes, alignment 8."""

    _fields_ = [
        ("sequence", ctypes.c_uint64),
        ("time_s", ctypes.c_double),
        ("disturbance", ctypes.c_double * 4),
        ("disturbance_dim", ctypes.c_uint32),
        ("control_dim", ctypes.c_uint32),
        ("control_applied", ctypes.c_double * 4),
        ("running_cost", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "mmpc.GroundTruth.v1"


class Event(ctypes.Structure):
    """mmpc.Event.v1, 256 bytes, alignment 8."""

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
    """mmpc.Scenario.v1, 264 bytes, alignment 8."""

    _fields_ = [
        ("contract_version", ctypes.c_uint32),
        ("mode", ctypes.c_uint32),
        ("delta_s", ctypes.c_double),
        ("t_max_s", ctypes.c_double),
        ("watchdog_timeout_s", ctypes.c_double),
        ("state_dim", ctypes.c_uint32),
        ("control_dim", ctypes.c_uint32),
        ("x0", ctypes.c_double * 8),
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
    """mmpc.PlantReport.v1, 168 bytes, alignment 8."""

    _fields_ = [
        ("contract_version", ctypes.c_uint32),
        ("mode", ctypes.c_uint32),
        ("delta_s", ctypes.c_double),
        ("x0", ctypes.c_double * 8),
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


# As Rust lays them out (size, alignment, field offsets); tests/test_contract.py
# checks that ctypes agrees.
LAYOUT = {
    "StateSample": {"size": 96, "align": 8, "offsets": {"sequence": 0, "time_s": 8, "state": 16, "state_dim": 80, "flags": 84, "overruns": 88}},
    "Command": {"size": 72, "align": 8, "offsets": {"answers_sequence": 0, "control": 8, "control_dim": 40, "status": 44, "compute_time_us": 48, "command_sequence": 56, "reason": 64, "_reserved": 68}},
    "Diagnostics": {"size": 1632, "align": 8, "offsets": {"answers_sequence": 0, "time_s": 8, "value": 16, "value_kaux": 24, "solve_time_us": 32, "policy": 40, "lambda_intervals": 44, "lambda_row_len": 48, "control_dim": 52, "state_dim": 56, "prediction_len": 60, "lambda": 64, "prediction": 576, "solve_status": 1600}},
    "GroundTruth": {"size": 96, "align": 8, "offsets": {"sequence": 0, "time_s": 8, "disturbance": 16, "disturbance_dim": 48, "control_dim": 52, "control_applied": 56, "running_cost": 88}},
    "Event": {"size": 256, "align": 8, "offsets": {"time_s": 0, "sequence": 8, "source": 16, "level": 20, "code": 24, "text_len": 28, "text": 32}},
    "ScenarioAnnouncement": {"size": 264, "align": 8, "offsets": {"contract_version": 0, "mode": 4, "delta_s": 8, "t_max_s": 16, "watchdog_timeout_s": 24, "state_dim": 32, "control_dim": 36, "x0": 40, "target_eps1": 104, "target_eps2": 112, "state_radius": 120, "d_max": 128, "control_min": 136, "control_max": 144, "prediction_horizon_s": 152, "formulas": 160, "run_id_len": 164, "run_id": 168, "model": 232}},
    "PlantReport": {"size": 168, "align": 8, "offsets": {"contract_version": 0, "mode": 4, "delta_s": 8, "x0": 16, "state_dim": 80, "kind": 84, "pid": 88, "name_len": 92, "name": 96, "disturbance": 128, "watchdog_timeout_s": 160}},
}
