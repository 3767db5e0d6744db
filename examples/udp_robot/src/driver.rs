//! The plant side: a [`PlantDriver`] that reads and commands the robot over
//! UDP. Everything safety-critical (watchdog, command checks, deadlines,
//! events) is the runtime's; this file only speaks the protocol.
//!
//! * `read_state` sends a state request and waits up to `reply_timeout`
//!   for the reply with the same id. No reply in time (a datagram lost
//!   either way) is [`Measurement::Lost`]: the runtime skips the sample and
//!   reports `measurement_lost`. A late reply to an older request is
//!   dropped by its id, never taken for the current one.
//! * `apply` sends a command datagram (new id) each time; the runtime calls
//!   it at least once per δ, which keeps the robot's own watchdog quiet.
//! * Each reply carries the newest command id the robot received; if that
//!   is older than the newest command sent before the request, the command
//!   was lost on the way: `actuation_lost`, once per lost command.
//! * `stop` sends `u = 0` three times (one may be lost).
//! * After `max_consecutive_lost` lost readings in a row (default: about
//!   one second), the robot is unreachable: an error ends the run (the
//!   runtime has held `u = 0` since the watchdog timeout anyway).

use crate::protocol::{decode, encode, Datagram, MAX_DATAGRAM};
use plant::runtime::{
    DriverContext, DriverIdentity, DriverTiming, IntervalTruth, Measurement, PlantDriver,
};
use shared::contract::{EventCode, EventLevel};
use shared::unicycle::{UnicycleControl, UnicycleState};
use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};
use thiserror::Error;

/// Settings of the driver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UdpDriverSettings {
    /// The robot's address.
    pub robot: SocketAddr,
    /// How long `read_state` waits for the reply (default 6 ms, about a
    /// third of δ: the rest of the interval is the controller's).
    pub reply_timeout: Duration,
    /// Lost readings in a row after which the robot counts as unreachable.
    pub max_consecutive_lost: u32,
    /// How long `on_start` tries to reach the robot.
    pub connect_timeout: Duration,
}

impl UdpDriverSettings {
    /// Defaults for a robot at `robot`.
    pub fn new(robot: SocketAddr) -> Self {
        Self {
            robot,
            reply_timeout: Duration::from_millis(6),
            max_consecutive_lost: 60,
            connect_timeout: Duration::from_secs(2),
        }
    }
}

/// The UDP link failed for good.
#[derive(Debug, Error)]
pub enum UdpDriverError {
    /// The socket could not be opened or used.
    #[error("UDP socket to the robot at {robot}: {source}")]
    Socket {
        /// The robot's address.
        robot: SocketAddr,
        /// The I/O error.
        source: std::io::Error,
    },
    /// No reply from the robot at all.
    #[error("the robot at {robot} did not answer within {waited:?}")]
    Unreachable {
        /// The robot's address.
        robot: SocketAddr,
        /// How long the driver tried.
        waited: Duration,
    },
}

/// The driver.
pub struct UdpDriver {
    socket: UdpSocket,
    settings: UdpDriverSettings,
    next_request_id: u64,
    next_command_id: u64,
    /// The newest command id sent before the current request.
    last_sent_command: u64,
    /// Commands up to this id have been reported lost (or confirmed).
    reported_lost_up_to: u64,
    consecutive_lost: u32,
    buf: [u8; MAX_DATAGRAM],
}

impl UdpDriver {
    /// Opens a socket on 127.0.0.1 towards the robot.
    pub fn new(settings: UdpDriverSettings) -> Result<Self, UdpDriverError> {
        let socket_error = |source| UdpDriverError::Socket {
            robot: settings.robot,
            source,
        };
        let socket = UdpSocket::bind(("127.0.0.1", 0)).map_err(socket_error)?;
        socket.connect(settings.robot).map_err(socket_error)?;
        Ok(Self {
            socket,
            settings,
            next_request_id: 1,
            next_command_id: 1,
            last_sent_command: 0,
            reported_lost_up_to: 0,
            consecutive_lost: 0,
            buf: [0; MAX_DATAGRAM],
        })
    }

    fn socket_error(&self, source: std::io::Error) -> UdpDriverError {
        UdpDriverError::Socket {
            robot: self.settings.robot,
            source,
        }
    }

    fn send(&mut self, datagram: &Datagram) -> Result<(), UdpDriverError> {
        let len = encode(datagram, &mut self.buf);
        match self.socket.send(&self.buf[..len]) {
            // A robot that is not (yet) listening is a lost datagram.
            Ok(_) => Ok(()),
            Err(e) if e.kind() == ErrorKind::ConnectionRefused => Ok(()),
            Err(e) => Err(self.socket_error(e)),
        }
    }

    /// One request; the reply within `timeout`, if any.
    fn request(&mut self, timeout: Duration) -> Result<Option<([f64; 3], u64)>, UdpDriverError> {
        let id = self.next_request_id;
        self.next_request_id += 1;
        self.send(&Datagram::StateRequest { id })?;
        let deadline = Instant::now() + timeout;
        let mut buf = [0u8; 512];
        loop {
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            let wait = (deadline - now).max(Duration::from_micros(10));
            self.socket
                .set_read_timeout(Some(wait))
                .map_err(|e| self.socket_error(e))?;
            match self.socket.recv(&mut buf) {
                Ok(len) => {
                    if let Ok(Datagram::StateReply {
                        id: reply_id,
                        state,
                        last_command_id,
                        ..
                    }) = decode(&buf[..len])
                    {
                        if reply_id == id {
                            return Ok(Some((state, last_command_id)));
                        }
                    }
                    // A late reply to an older request, or garbage: drop.
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::ConnectionRefused
                    ) => {}
                Err(e) => return Err(self.socket_error(e)),
            }
        }
    }
}

impl PlantDriver for UdpDriver {
    type Error = UdpDriverError;
    const TIMING: DriverTiming = DriverTiming::WallClock;

    /// Waits until the robot answers (retrying a lost request).
    fn on_start(&mut self, context: &mut DriverContext<'_>) -> Result<(), Self::Error> {
        let started = Instant::now();
        while started.elapsed() < self.settings.connect_timeout {
            if self.request(Duration::from_millis(50))?.is_some() {
                context.event(
                    EventLevel::Info,
                    EventCode::Started,
                    &format!("robot at {} answers", self.settings.robot),
                );
                return Ok(());
            }
        }
        Err(UdpDriverError::Unreachable {
            robot: self.settings.robot,
            waited: self.settings.connect_timeout,
        })
    }

    fn read_state(&mut self, context: &mut DriverContext<'_>) -> Result<Measurement, Self::Error> {
        let sent_before = self.last_sent_command;
        let Some((state, last_command_id)) = self.request(self.settings.reply_timeout)? else {
            self.consecutive_lost += 1;
            if self.consecutive_lost > self.settings.max_consecutive_lost {
                return Err(UdpDriverError::Unreachable {
                    robot: self.settings.robot,
                    waited: self.settings.reply_timeout * self.consecutive_lost,
                });
            }
            return Ok(Measurement::Lost {
                reason: "no state reply from the robot within the reply timeout",
            });
        };
        self.consecutive_lost = 0;
        if last_command_id < sent_before && sent_before > self.reported_lost_up_to {
            context.event(
                EventLevel::Warn,
                EventCode::ActuationLost,
                &format!(
                    "command #{sent_before} did not reach the robot (it holds #{last_command_id})"
                ),
            );
        }
        self.reported_lost_up_to = self.reported_lost_up_to.max(sent_before);
        Ok(Measurement::Fresh(UnicycleState::from(state)))
    }

    fn apply(
        &mut self,
        control: &UnicycleControl,
        _: &mut DriverContext<'_>,
    ) -> Result<Option<IntervalTruth>, Self::Error> {
        let id = self.next_command_id;
        self.next_command_id += 1;
        self.send(&Datagram::Command {
            id,
            u: [control[0], control[1]],
        })?;
        self.last_sent_command = id;
        Ok(None)
    }

    fn stop(&mut self, _: &mut DriverContext<'_>) -> Result<(), Self::Error> {
        for _ in 0..3 {
            let id = self.next_command_id;
            self.next_command_id += 1;
            self.send(&Datagram::Command { id, u: [0.0, 0.0] })?;
        }
        Ok(())
    }

    /// Reported in the handshake as hardware named `udp robot <address>`.
    fn identity(&self) -> DriverIdentity {
        DriverIdentity {
            name: format!("udp robot {}", self.settings.robot),
            ..DriverIdentity::by_timing(Self::TIMING)
        }
    }
}
