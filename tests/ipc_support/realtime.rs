//! A realtime run with an external plant, as the tests that act on a
//! running system start it: the launcher (`run --plant external --mode
//! realtime --policy kaux --x0 0,0,0 --json --quiet`) writes the run's
//! scenario file, and the plant this test spawns on that file ignores Θ
//! (`--ignore-target`), so the run lasts exactly its `--t-max`.

use super::{external_launcher_command, spawn, wait_until};
use shared::contract::ports::{create_node, Receiver};
use shared::contract::{ServiceNames, StateSample, STATE_QOS};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::Duration;

/// The two processes of a started realtime run.
pub struct RealtimeRun {
    /// The run's id.
    pub id: String,
    /// `minmax-mpc run`: its stdout (the JSON summary) is piped.
    pub launcher: Child,
    /// `minmax-mpc plant --ignore-target`, started on the run's scenario.
    pub plant: Child,
    /// The scenario file the launcher wrote for the plant.
    pub scenario: PathBuf,
}

impl RealtimeRun {
    /// Starts the launcher of run `id` with its output under `output_dir`
    /// and `extra` flags (say `--delta`, `--t-max`), its stderr to
    /// `stderr`; waits for the scenario file, then spawns the plant.
    pub fn start(id: &str, output_dir: &Path, extra: &[&str], stderr: Stdio) -> Self {
        let mut args = vec!["--x0", "0,0,0", "--quiet"];
        args.extend_from_slice(extra);
        let launcher = external_launcher_command(id, output_dir, "realtime", &args)
            .stderr(stderr)
            .spawn()
            .unwrap();
        let scenario = output_dir.join(id).join("scenario.toml");
        wait_until("the scenario file", Duration::from_secs(30), || {
            scenario.exists()
        });
        let plant = spawn(&[
            "plant",
            "--run-id",
            id,
            "--scenario",
            scenario.to_str().unwrap(),
            "--ignore-target",
        ]);
        Self {
            id: id.to_string(),
            launcher,
            plant,
            scenario,
        }
    }

    /// Waits until the plant has published the state sample `sequence`
    /// (or a later one), watching the state service from a node of its own
    /// named `watcher`; panics after 30 s.
    pub fn wait_for_sample(&self, watcher: &str, sequence: u64) {
        let names = ServiceNames::new(&self.id).unwrap();
        let node = create_node(watcher).unwrap();
        let states = Receiver::<StateSample>::open(&node, &names.state, &STATE_QOS).unwrap();
        wait_until(
            &format!("sample {sequence}"),
            Duration::from_secs(30),
            || {
                std::iter::from_fn(|| states.receive().ok().flatten())
                    .any(|s| s.sequence >= sequence)
            },
        );
    }
}
