"""The run's topics over iceoryx2, with the contract's QoS and correct waiting.

Each topic is a publish-subscribe service plus an event service of the same
name; the writer notifies after every send, the reader sleeps on the event
service. Sleeping is done in a ``WaitSet``: the Python ``Listener.timed_wait``
overshoots its timeout by 6-13 ms (docs/plant-contract.md, "Waiting in
Python"), far too much for a realtime deadline; the WaitSet wakes within
about 0.7 ms.
"""

import iceoryx2 as iox2

from . import contract


class Terminated(Exception):
    """SIGINT or SIGTERM arrived while waiting."""


def create_node(run_id: str, role: str = "plant"):
    """The iceoryx2 node ``mmpc/<run_id>/<role>``: the name the launcher's
    and controller's liveness checks and the restart rule look for.
    iceoryx2's log level comes from IOX2_LOG_LEVEL (default: warnings)."""
    iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
    name = iox2.NodeName.new(contract.node_name(run_id, role))
    return iox2.NodeBuilder.new().name(name).create(iox2.ServiceType.Ipc)


def _open(node, service_name: str, payload, qos: contract.Qos):
    name = iox2.ServiceName.new(service_name)
    pubsub = (
        node.service_builder(name)
        .publish_subscribe(payload)
        .history_size(qos.history)
        .subscriber_max_buffer_size(qos.buffer)
        .max_publishers(qos.publishers)
        .max_subscribers(qos.subscribers)
        .max_nodes(qos.nodes)
        .enable_safe_overflow(True)
        .open_or_create()
    )
    event = (
        node.service_builder(name)
        .event()
        .max_notifiers(qos.notifiers)
        .max_listeners(qos.listeners)
        .max_nodes(qos.nodes)
        .open_or_create()
    )
    return pubsub, event


class Writer:
    """Publishes one topic and notifies its readers after every send."""

    def __init__(self, node, run_id: str, topic: str, payload):
        pubsub, event = _open(node, contract.service_names(run_id)[topic], payload, contract.QOS[topic])
        self._publisher = pubsub.publisher_builder().create()
        self._notifier = event.notifier_builder().create()

    def send(self, value) -> None:
        self._publisher.send_copy(value)
        self._notifier.notify()

    def refresh(self, notify: bool = True) -> None:
        """Connects subscribers that appeared since (they get the history)."""
        self._publisher.update_connections()
        if notify:
            self._notifier.notify()


class Reader:
    """Subscribes to one topic; :meth:`wait` sleeps in a WaitSet until the
    writer notifies, the timeout passes, or a termination signal arrives."""

    def __init__(self, node, run_id: str, topic: str, payload):
        pubsub, event = _open(node, contract.service_names(run_id)[topic], payload, contract.QOS[topic])
        self._payload = payload
        self._pubsub = pubsub
        self._subscriber = pubsub.subscriber_builder().create()
        self._listener = event.listener_builder().create()
        self._waitset = iox2.WaitSetBuilder.new().create(iox2.ServiceType.Ipc)
        self._guard = self._waitset.attach_notification(self._listener)

    def receive(self):
        """The next value (a copy), or None."""
        received = self._subscriber.receive()
        if received is None:
            return None
        return self._payload.from_buffer_copy(received.payload().contents)

    def publisher_count(self) -> int:
        """How many writers the topic has now (e.g. whether a recorder
        publishes its progress)."""
        return self._pubsub.dynamic_config.number_of_publishers

    def drain(self):
        """Every value received so far, oldest first."""
        values = []
        while (value := self.receive()) is not None:
            values.append(value)
        return values

    def wait(self, timeout_s: float) -> bool:
        """Sleeps until notified or ``timeout_s``; True if notified. Raises
        :class:`Terminated` on SIGINT/SIGTERM."""
        micros = max(0, int(timeout_s * 1e6))
        triggered, result = self._waitset.wait_and_process_with_timeout(iox2.Duration.from_micros(micros))
        if result in (iox2.WaitSetRunResult.Interrupt, iox2.WaitSetRunResult.TerminationRequest):
            raise Terminated()
        # Consume the notifications, or the WaitSet wakes at once next time.
        self._listener.try_wait()
        return bool(triggered)


def read_scenario(node, run_id: str, timeout_s: float = 30.0) -> contract.ScenarioAnnouncement:
    """The run's scenario announcement (history 1, so it arrives even when
    the controller announced it long before). Raises TimeoutError naming
    the service if none arrives within ``timeout_s``."""
    import time

    reader = Reader(node, run_id, "scenario", contract.ScenarioAnnouncement)
    deadline = time.monotonic() + timeout_s
    while True:
        values = reader.drain()
        if values:
            return values[-1]
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            name = contract.service_names(run_id)["scenario"]
            raise TimeoutError(f"no scenario announced on {name} within {timeout_s} s (is the controller running?)")
        reader.wait(min(remaining, contract.REPORT_REFRESH_S))
