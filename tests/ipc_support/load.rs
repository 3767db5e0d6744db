//! CPU load for the tests that must hold under it: busy-loop threads that
//! keep the cores busy while a run goes on (the lossless lockstep tests).
//! The IPC bench includes this file too (`#[path]`), for the load of its
//! real-time priority comparison, so tests and bench load the machine the
//! same way.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

/// Busy-loop threads, running until [`CpuHogs::stop`] (or drop).
pub struct CpuHogs {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

impl CpuHogs {
    /// Starts `count` threads that each spin on arithmetic the optimiser
    /// cannot remove.
    pub fn start(count: usize) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let threads = (0..count)
            .map(|_| {
                let stop = Arc::clone(&stop);
                std::thread::spawn(move || {
                    let mut x = 0u64;
                    while !stop.load(Ordering::Relaxed) {
                        x = std::hint::black_box(
                            x.wrapping_mul(6364136223846793005).wrapping_add(1),
                        );
                    }
                })
            })
            .collect();
        Self { stop, threads }
    }

    /// Stops the threads and waits for them.
    pub fn stop(mut self) {
        self.stop_and_join();
    }

    fn stop_and_join(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for thread in self.threads.drain(..) {
            thread.join().unwrap();
        }
    }
}

impl Drop for CpuHogs {
    /// A failing test does not leave its hogs spinning.
    fn drop(&mut self) {
        self.stop_and_join();
    }
}
