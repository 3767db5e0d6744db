"""Write a plant for minmax-mpc in Python.

* :mod:`minmax_mpc_plant.contract` — payloads (``ctypes`` structures), flag
  bits, codes, QoS and service names, generated from the Rust contract.
* :mod:`minmax_mpc_plant.ports` — the topics with the contract's QoS, and
  waiting in a WaitSet (not ``Listener.timed_wait``, which overshoots).
* :mod:`minmax_mpc_plant.runtime` — handshake, lockstep and realtime
  clocks, command checks, watchdog, flags, events: give it ``step``.

Minimal plant::

    from minmax_mpc_plant import run_plant
    stats = run_plant("my-run", lambda x, u, dt: my_model(x, u, dt))
"""

from . import contract
from .contract import Command, Event, PlantReport, ScenarioAnnouncement, StateSample
from .ports import Reader, Terminated, Writer, create_node, read_scenario
from .runtime import PlantRuntime, Scenario, Stats, Watchdog, check_command, run_plant, wrap_to_pi

__all__ = [
    "contract", "Command", "Event", "PlantReport", "ScenarioAnnouncement", "StateSample",
    "Reader", "Terminated", "Writer", "create_node", "read_scenario",
    "PlantRuntime", "Scenario", "Stats", "Watchdog", "check_command", "run_plant", "wrap_to_pi",
]
