//! The robot process's loop: physics in wall time, the impaired link, the
//! robot's own command watchdog.
//!
//! One thread, a fixed-rate loop like a robot's firmware: each tick (1 ms)
//! it drains the socket, integrates and acts on what is due, then sleeps
//! to the next tick or delayed datagram, whichever is first. Received
//! datagrams may be dropped (loss), then wait out the latency before they
//! act; replies are measured when the request acts, then wait out the
//! latency and may be dropped again on the way back.

use crate::protocol::{decode, encode, Datagram, MAX_DATAGRAM};
use crate::robot::{Physics, Rng, RobotSettings};
use std::collections::VecDeque;
use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::time::Instant;

/// What the robot counted (printed when it exits).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkCounts {
    /// Datagrams received (before loss).
    pub received: u64,
    /// Received datagrams dropped by the simulated loss.
    pub dropped_in: u64,
    /// Replies dropped by the simulated loss.
    pub dropped_out: u64,
    /// Datagrams that are not the protocol's.
    pub malformed: u64,
    /// Commands applied.
    pub commands: u64,
    /// Times the robot's own watchdog stopped it.
    pub watchdog_stops: u64,
}

/// The robot: a socket, its physics and its link.
pub struct Robot {
    socket: UdpSocket,
    settings: RobotSettings,
    physics: Physics,
    rng: Rng,
    started: Instant,
    last_step: Instant,
    last_command_at: Option<Instant>,
    last_command_id: u64,
    inbound: VecDeque<(Instant, SocketAddr, Datagram)>,
    outbound: VecDeque<(Instant, SocketAddr, Datagram)>,
    counts: LinkCounts,
}

impl Robot {
    /// A robot listening on `socket`.
    pub fn new(socket: UdpSocket, settings: RobotSettings) -> Self {
        let now = Instant::now();
        Self {
            socket,
            physics: Physics::new(&settings),
            rng: Rng::new(settings.seed),
            settings,
            started: now,
            last_step: now,
            last_command_at: None,
            last_command_id: 0,
            inbound: VecDeque::new(),
            outbound: VecDeque::new(),
            counts: LinkCounts::default(),
        }
    }

    /// The true state (for the exit report).
    pub fn state(&self) -> [f64; 3] {
        self.physics.state()
    }

    /// Runs until `until` passes; returns the counts.
    pub fn run_until(&mut self, until: Instant) -> std::io::Result<LinkCounts> {
        // A robot's control loop: every tick (the physics step, 1 ms by
        // default) drain the socket, integrate, act on what is due. The
        // tick is slept with nanosleep, which is precise; a socket
        // timeout (SO_RCVTIMEO) rounds up to kernel ticks, several ms.
        self.socket.set_nonblocking(true)?;
        let mut buf = [0u8; 512];
        while Instant::now() < until {
            loop {
                match self.socket.recv_from(&mut buf) {
                    Ok((len, from)) => self.receive(&buf[..len], from),
                    Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                    // An ICMP "port unreachable" from a driver that left.
                    Err(e) if e.kind() == ErrorKind::ConnectionRefused => {}
                    Err(e) => return Err(e),
                }
            }
            self.step_physics();
            self.release()?;
            let now = Instant::now();
            let next = [
                Some(self.last_step + self.settings.step),
                self.inbound.front().map(|d| d.0),
                self.outbound.front().map(|d| d.0),
            ]
            .into_iter()
            .flatten()
            .min()
            .unwrap_or(now);
            std::thread::sleep(next.saturating_duration_since(now));
        }
        Ok(self.counts)
    }

    fn receive(&mut self, bytes: &[u8], from: SocketAddr) {
        self.counts.received += 1;
        let Ok(datagram) = decode(bytes) else {
            self.counts.malformed += 1;
            return;
        };
        if self.rng.chance(self.settings.loss) {
            self.counts.dropped_in += 1;
            return;
        }
        let due = Instant::now() + self.settings.latency;
        self.inbound.push_back((due, from, datagram));
    }

    fn step_physics(&mut self) {
        let now = Instant::now();
        let silent = self
            .last_command_at
            .is_some_and(|at| now.duration_since(at) > self.settings.command_timeout);
        if silent && self.physics.control() != [0.0, 0.0] {
            self.physics.set_control([0.0, 0.0]);
            self.counts.watchdog_stops += 1;
        }
        self.physics
            .advance(now.duration_since(self.last_step).as_secs_f64());
        self.last_step = now;
    }

    fn release(&mut self) -> std::io::Result<()> {
        let now = Instant::now();
        while self.inbound.front().is_some_and(|d| d.0 <= now) {
            let Some((_, from, datagram)) = self.inbound.pop_front() else {
                break;
            };
            self.act(from, datagram);
        }
        let mut buf = [0u8; MAX_DATAGRAM];
        while self.outbound.front().is_some_and(|d| d.0 <= now) {
            let Some((_, to, datagram)) = self.outbound.pop_front() else {
                break;
            };
            if self.rng.chance(self.settings.loss) {
                self.counts.dropped_out += 1;
                continue;
            }
            let len = encode(&datagram, &mut buf);
            match self.socket.send_to(&buf[..len], to) {
                Ok(_) => {}
                // The driver went away; a robot keeps running.
                Err(e) if e.kind() == ErrorKind::ConnectionRefused => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }

    fn act(&mut self, from: SocketAddr, datagram: Datagram) {
        match datagram {
            Datagram::StateRequest { id } => {
                let [x, y, theta] = self.physics.state();
                let noise = |rng: &mut Rng, sigma: f64| {
                    if sigma > 0.0 {
                        sigma * rng.normal()
                    } else {
                        0.0
                    }
                };
                let (sp, st) = (self.settings.noise_pos_m, self.settings.noise_theta_rad);
                let state = [
                    x + noise(&mut self.rng, sp),
                    y + noise(&mut self.rng, sp),
                    theta + noise(&mut self.rng, st),
                ];
                let reply = Datagram::StateReply {
                    id,
                    robot_time_s: self.started.elapsed().as_secs_f64(),
                    state,
                    last_command_id: self.last_command_id,
                };
                let due = Instant::now() + self.settings.latency;
                self.outbound.push_back((due, from, reply));
            }
            Datagram::Command { id, u } if id > self.last_command_id => {
                self.last_command_id = id;
                self.last_command_at = Some(Instant::now());
                self.physics.set_control(u);
                self.counts.commands += 1;
            }
            // An older (reordered) command, or a reply sent to the robot.
            Datagram::Command { .. } | Datagram::StateReply { .. } => {}
        }
    }
}
