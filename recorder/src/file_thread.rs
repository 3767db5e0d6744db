//! The recording's file writes, on a thread of their own.
//!
//! The mcap writer buffers a chunk in memory, compresses it when it closes
//! (every flush interval, or when it is full) and hands the bytes to its
//! inner writer. With a `File` as the inner writer the `write(2)` ran on the
//! receive thread: a slow or full disk held it for as long as the write
//! took, and meanwhile no subscriber was drained. [`FileThread`] is that
//! inner writer instead. It gathers the bytes into a buffer and hands the
//! buffer, at each flush or every [`BATCH_BYTES`], to a writer thread over a
//! bounded crossbeam channel; the thread writes it to the file and sends the
//! emptied buffer back, so once the few buffers exist nothing is allocated.
//!
//! A full channel (the disk is slower than the run) never drops bytes: the
//! receive thread waits until the writer has taken a buffer. In lockstep
//! that wait holds the plant back through the recorder's progress
//! (`shared::contract::backpressure`), so nothing is lost; in realtime the
//! subscribers may overflow meanwhile, so every wait is counted
//! ([`WriterStalls`]) and the recorder reports it on `/log` and in its
//! summary. The thread's first I/O error is final: it writes nothing more
//! (a later write would land after a torn record) and every later write,
//! flush or close returns that error, with its OS cause.

use crossbeam::channel::{self, Receiver, Sender, TrySendError};
use std::io::{self, Seek, SeekFrom, Write};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Buffers waiting for the writer thread before the receive thread waits:
/// with a 0.25 s flush interval, 2 s of a disk that does not answer.
pub const QUEUE_DEPTH: usize = 8;

/// A buffer is handed over once it holds this many bytes, flush or not.
pub const BATCH_BYTES: usize = 1 << 20;

/// How often, and for how long, the receive thread waited for the writer
/// thread (the queue was full).
#[derive(Debug, Default)]
pub struct WriterStalls {
    count: AtomicU64,
    waited_ns: AtomicU64,
}

impl WriterStalls {
    /// Hand-overs that found the queue full.
    pub fn count(&self) -> u64 {
        self.count.load(Ordering::Relaxed)
    }

    /// The total time those hand-overs waited.
    pub fn waited(&self) -> Duration {
        Duration::from_nanos(self.waited_ns.load(Ordering::Relaxed))
    }

    fn add(&self, waited: Duration) {
        self.count.fetch_add(1, Ordering::Relaxed);
        let ns = u64::try_from(waited.as_nanos()).unwrap_or(u64::MAX);
        self.waited_ns.fetch_add(ns, Ordering::Relaxed);
    }
}

/// The writer thread's first failure, kept to be returned again.
#[derive(Debug, Clone)]
struct Failure {
    os_code: Option<i32>,
    kind: io::ErrorKind,
    text: String,
}

impl Failure {
    fn of(error: &io::Error) -> Self {
        Self {
            os_code: error.raw_os_error(),
            kind: error.kind(),
            text: error.to_string(),
        }
    }

    fn error(&self) -> io::Error {
        match self.os_code {
            Some(code) => io::Error::from_raw_os_error(code),
            None => io::Error::new(self.kind, self.text.clone()),
        }
    }
}

type SharedFailure = Arc<Mutex<Option<Failure>>>;

fn failure_of(shared: &SharedFailure) -> Option<io::Error> {
    let failure = shared
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    failure.as_ref().map(Failure::error)
}

fn thread_gone() -> io::Error {
    io::Error::other("the recording's writer thread is gone")
}

/// An inner writer for the mcap writer that writes on a thread of its own
/// (see the module docs).
pub struct FileThread {
    buffer: Vec<u8>,
    /// Buffers the thread has returned, ready for reuse.
    spare: Vec<Vec<u8>>,
    /// Buffers handed over and not yet returned.
    outstanding: usize,
    /// Bytes taken so far: the file position once the thread caught up.
    position: u64,
    full: Option<Sender<Vec<u8>>>,
    empty: Receiver<Vec<u8>>,
    failure: SharedFailure,
    stalls: Arc<WriterStalls>,
    /// Flushes wait until the thread has written everything (the start:
    /// an unwritable file must fail at once).
    synchronous: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl FileThread {
    /// Starts the writer thread on `target`, with at most `depth` buffers
    /// queued (≥ 1) before a hand-over waits.
    pub fn spawn<W: Write + Send + 'static>(mut target: W, depth: usize) -> io::Result<Self> {
        let depth = depth.max(1);
        let (full, queued) = channel::bounded::<Vec<u8>>(depth);
        let (returned, empty) = channel::bounded::<Vec<u8>>(depth + 2);
        let failure: SharedFailure = Arc::default();
        let thread_failure = Arc::clone(&failure);
        let thread = std::thread::Builder::new()
            .name("recording-writer".into())
            .spawn(move || {
                for mut buffer in queued {
                    let failed = thread_failure
                        .lock()
                        .unwrap_or_else(|poisoned| poisoned.into_inner())
                        .is_some();
                    if !failed {
                        let written = shared::timeline::span(
                            shared::timeline::Stage::FlushBegin,
                            shared::timeline::Stage::FlushEnd,
                            || target.write_all(&buffer).and_then(|()| target.flush()),
                        );
                        if let Err(error) = written {
                            *thread_failure
                                .lock()
                                .unwrap_or_else(|poisoned| poisoned.into_inner()) =
                                Some(Failure::of(&error));
                        }
                    }
                    buffer.clear();
                    // The receive side may be gone (closing): nothing to do.
                    let _ = returned.send(buffer);
                }
            })?;
        Ok(Self {
            buffer: Vec::with_capacity(BATCH_BYTES),
            spare: Vec::with_capacity(depth + 2),
            outstanding: 0,
            position: 0,
            full: Some(full),
            empty,
            failure,
            stalls: Arc::default(),
            synchronous: Arc::default(),
            thread: Some(thread),
        })
    }

    /// The stall counters, shared (they stay readable while the mcap
    /// writer owns this writer).
    pub fn stalls(&self) -> Arc<WriterStalls> {
        Arc::clone(&self.stalls)
    }

    /// The switch, shared: while it is `true` each flush waits until
    /// everything is on the file; `false` (the default) only hands it over.
    pub fn synchronous(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.synchronous)
    }

    fn check(&self) -> io::Result<()> {
        match failure_of(&self.failure) {
            Some(error) => Err(error),
            None => Ok(()),
        }
    }

    fn take_returned(&mut self) {
        while let Ok(buffer) = self.empty.try_recv() {
            self.outstanding = self.outstanding.saturating_sub(1);
            self.spare.push(buffer);
        }
    }

    /// Hands the current buffer to the thread; waits (and counts the wait)
    /// if the queue is full.
    fn hand_over(&mut self) -> io::Result<()> {
        if self.buffer.is_empty() {
            return Ok(());
        }
        self.take_returned();
        let next = self
            .spare
            .pop()
            .unwrap_or_else(|| Vec::with_capacity(BATCH_BYTES));
        let buffer = std::mem::replace(&mut self.buffer, next);
        let full = self.full.as_ref().ok_or_else(thread_gone)?;
        match full.try_send(buffer) {
            Ok(()) => {}
            Err(TrySendError::Full(buffer)) => {
                let started = Instant::now();
                full.send(buffer).map_err(|_| thread_gone())?;
                self.stalls.add(started.elapsed());
            }
            Err(TrySendError::Disconnected(_)) => return Err(thread_gone()),
        }
        self.outstanding += 1;
        Ok(())
    }

    /// Waits until the thread has written every buffer handed over.
    fn drain(&mut self) -> io::Result<()> {
        while self.outstanding > 0 {
            let buffer = self.empty.recv().map_err(|_| thread_gone())?;
            self.outstanding -= 1;
            self.spare.push(buffer);
        }
        self.check()
    }

    /// Hands over what is buffered, waits until the thread has written it
    /// all and ends the thread; returns the thread's first error.
    pub fn close(mut self) -> io::Result<()> {
        self.hand_over()?;
        self.end_thread()?;
        self.check()
    }

    fn end_thread(&mut self) -> io::Result<()> {
        self.full = None;
        match self.thread.take() {
            Some(thread) => thread.join().map_err(|_| thread_gone()),
            None => Ok(()),
        }
    }
}

impl Write for FileThread {
    fn write(&mut self, data: &[u8]) -> io::Result<usize> {
        self.check()?;
        self.buffer.extend_from_slice(data);
        self.position += data.len() as u64;
        if self.buffer.len() >= BATCH_BYTES {
            self.hand_over()?;
        }
        Ok(data.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        self.check()?;
        self.hand_over()?;
        if self.synchronous.load(Ordering::Relaxed) {
            self.drain()?;
        }
        Ok(())
    }
}

/// The mcap writer needs `Seek` but, with seeking disabled, only asks
/// where it is: the stream position is answered, any real seek refused.
impl Seek for FileThread {
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        match to {
            SeekFrom::Current(0) => Ok(self.position),
            SeekFrom::Start(at) if at == self.position => Ok(self.position),
            _ => Err(io::Error::new(
                io::ErrorKind::Unsupported,
                format!("the recording is written in order; cannot seek to {to:?}"),
            )),
        }
    }
}

impl Drop for FileThread {
    /// Like a `BufWriter`: what is buffered is written (best effort) and
    /// the thread finishes the queue before the drop returns.
    fn drop(&mut self) {
        let _ = self.hand_over();
        let _ = self.end_thread();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A target that records what reached it, optionally held at a gate.
    #[derive(Clone, Default)]
    struct Target {
        written: Arc<Mutex<Vec<u8>>>,
    }

    impl Write for Target {
        fn write(&mut self, data: &[u8]) -> io::Result<usize> {
            self.written.lock().unwrap().extend_from_slice(data);
            Ok(data.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    /// Blocks each write until the test lets one through.
    struct Gated {
        target: Target,
        gate: Receiver<()>,
    }

    impl Write for Gated {
        fn write(&mut self, data: &[u8]) -> io::Result<usize> {
            self.gate.recv().map_err(|_| thread_gone())?;
            self.target.write(data)
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn every_byte_arrives_in_order_across_flushes_and_batches() {
        let target = Target::default();
        let mut writer = FileThread::spawn(target.clone(), 1).unwrap();
        let mut expected = Vec::new();
        for i in 0..12_000u32 {
            let record = vec![(i % 251) as u8; (i % 700) as usize + 1];
            writer.write_all(&record).unwrap();
            expected.extend_from_slice(&record);
            // Small flushes, and stretches of > BATCH_BYTES without one.
            if i % 37 == 0 && i < 1000 || i % 4000 == 0 {
                writer.flush().unwrap();
            }
        }
        assert!(expected.len() > 2 * BATCH_BYTES, "crosses batches");
        assert_eq!(writer.stream_position().unwrap(), expected.len() as u64);
        assert!(writer.seek(SeekFrom::Start(0)).is_err());
        writer.close().unwrap();
        assert!(*target.written.lock().unwrap() == expected);
    }

    #[test]
    fn a_full_queue_waits_and_counts_but_loses_nothing() {
        let target = Target::default();
        let (open, gate) = channel::unbounded();
        let gated = Gated {
            target: target.clone(),
            gate,
        };
        let mut writer = FileThread::spawn(gated, 1).unwrap();
        let stalls = writer.stalls();
        std::thread::scope(|scope| {
            let writing = scope.spawn(move || {
                // One buffer in the thread, one queued, the third waits.
                for byte in 0..3u8 {
                    writer.write_all(&[byte]).unwrap();
                    writer.flush().unwrap();
                    // Let the thread take the first buffer off the queue.
                    std::thread::sleep(Duration::from_millis(20));
                }
                writer.close().unwrap();
            });
            std::thread::sleep(Duration::from_millis(300));
            assert_eq!(stalls.count(), 0, "still waiting, not yet counted");
            for _ in 0..3 {
                open.send(()).unwrap();
            }
            writing.join().unwrap();
        });
        assert_eq!(*target.written.lock().unwrap(), vec![0, 1, 2]);
        assert_eq!(stalls.count(), 1);
        assert!(stalls.waited() > Duration::ZERO);
    }

    struct Full;

    impl Write for Full {
        fn write(&mut self, _: &[u8]) -> io::Result<usize> {
            Err(io::Error::from_raw_os_error(ENOSPC))
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    /// Linux's "No space left on device".
    const ENOSPC: i32 = 28;

    #[test]
    fn the_threads_error_comes_back_with_its_os_cause() {
        let mut writer = FileThread::spawn(Full, 2).unwrap();
        writer.synchronous().store(true, Ordering::Relaxed);
        writer.write_all(b"header").unwrap();
        let error = writer.flush().unwrap_err();
        assert_eq!(error.raw_os_error(), Some(ENOSPC), "{error}");
        assert!(error.to_string().contains("No space left on device"));
        // Final: every later call fails the same way.
        assert!(writer.write_all(b"more").is_err());
        assert_eq!(writer.close().unwrap_err().raw_os_error(), Some(ENOSPC));
    }
}
