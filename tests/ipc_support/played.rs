//! A test that plays the plant of a run against the real controller
//! process: it sends the states and reads the commands and events, on the
//! run's services, from a node of its own.

use super::{peers, spawn};
use shared::contract::ports::{create_node, IpcNode, Receiver, Sender};
use shared::contract::{
    Command, Event, ServiceNames, StateSample, COMMAND_QOS, EVENTS_QOS, STATE_QOS,
};
use std::path::Path;
use std::process::Child;
use std::time::{Duration, Instant};

/// The plant's side of run `id`'s services.
pub struct PlayedPlant {
    /// The run's id.
    pub id: String,
    /// The run's service names.
    pub names: ServiceNames,
    /// The test's node.
    pub node: IpcNode,
    /// The controller's commands.
    pub commands: Receiver<Command>,
    /// The run's events.
    pub events: Receiver<Event>,
    /// The states the test sends.
    pub states: Sender<StateSample>,
}

impl PlayedPlant {
    /// Opens the ports of run `id` on a node named `node_name`.
    pub fn open(id: &str, node_name: &str) -> Self {
        let names = ServiceNames::new(id).unwrap();
        let node = create_node(node_name).unwrap();
        let commands = Receiver::<Command>::open(&node, &names.command, &COMMAND_QOS).unwrap();
        let events = Receiver::<Event>::open(&node, &names.events, &EVENTS_QOS).unwrap();
        let states = Sender::<StateSample>::open(&node, &names.state, &STATE_QOS).unwrap();
        Self {
            id: id.to_string(),
            names,
            node,
            commands,
            events,
            states,
        }
    }

    /// Spawns `minmax-mpc controller` for the run on `scenario` and waits
    /// up to `timeout` until it publishes commands; kills it and panics
    /// otherwise.
    pub fn spawn_controller(&self, scenario: &Path, timeout: Duration) -> Child {
        let mut controller = spawn(&[
            "controller",
            "--run-id",
            &self.id,
            "--scenario",
            scenario.to_str().unwrap(),
        ]);
        let deadline = Instant::now() + timeout;
        while peers(&self.node, &self.names).1 == 0 {
            if Instant::now() > deadline {
                let _ = controller.kill();
                panic!("timed out waiting for the controller");
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        controller
    }
}
