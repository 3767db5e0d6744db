//! The robot's UDP byte protocol: three fixed-size datagrams, little-endian.
//!
//! Fixed sizes and a magic number so that a stray or truncated datagram is
//! recognised and dropped, never half-read; an id in every datagram so that
//! a reply that arrives after its deadline is never taken for the next one.
//!
//! | offset | field | type | |
//! |---|---|---|---|
//! | 0 | magic | 4 bytes | `MMRB` |
//! | 4 | version | u8 | 1 |
//! | 5 | kind | u8 | 1 state request, 2 state reply, 3 command |
//! | 6 | reserved | u16 | 0 |
//! | 8 | id | u64 | request id (echoed by the reply) or command id |
//!
//! * **State request** (driver → robot, 16 bytes): the header only.
//! * **State reply** (robot → driver, 56 bytes): 16 `robot_time_s` f64
//!   (seconds since the robot started), 24 `x` f64 (m), 32 `y` f64 (m),
//!   40 `theta` f64 (rad), 48 `last_command_id` u64 (the newest command the
//!   robot received, 0 none).
//! * **Command** (driver → robot, 32 bytes): 16 `u1` f64, 24 `u2` f64
//!   (wheel commands in `[−1, 1]`; `0, 0` stops). The robot applies a
//!   command only if its id is newer than every one before (datagrams may
//!   be reordered), and holds `u = 0` if no command arrived for its own
//!   command timeout (its hardware watchdog).
//!
//! ```
//! use udp_robot::protocol::{decode, encode, Datagram, MAX_DATAGRAM};
//! let mut buf = [0u8; MAX_DATAGRAM];
//! let n = encode(&Datagram::Command { id: 7, u: [0.5, -0.5] }, &mut buf);
//! assert_eq!(n, 32);
//! assert_eq!(decode(&buf[..n]), Ok(Datagram::Command { id: 7, u: [0.5, -0.5] }));
//! ```

use thiserror::Error;

/// First four bytes of every datagram.
pub const MAGIC: [u8; 4] = *b"MMRB";
/// Protocol version.
pub const VERSION: u8 = 1;
/// The largest datagram (a state reply).
pub const MAX_DATAGRAM: usize = 56;

const KIND_REQUEST: u8 = 1;
const KIND_REPLY: u8 = 2;
const KIND_COMMAND: u8 = 3;

/// One datagram of the protocol.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Datagram {
    /// Driver → robot: measure now and reply.
    StateRequest {
        /// Request id, echoed by the reply.
        id: u64,
    },
    /// Robot → driver: the measurement.
    StateReply {
        /// The request this answers.
        id: u64,
        /// Robot clock, seconds since it started.
        robot_time_s: f64,
        /// `[x, y, θ]`, metres, metres, radians (with measurement noise).
        state: [f64; 3],
        /// The newest command id the robot received (0: none).
        last_command_id: u64,
    },
    /// Driver → robot: hold `u` from now on.
    Command {
        /// Command id, increasing.
        id: u64,
        /// `[u1, u2]`.
        u: [f64; 2],
    },
}

/// A datagram that is not one of the protocol's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum DecodeError {
    /// Fewer than 16 bytes, or a size that does not match the kind.
    #[error("datagram of {len} bytes does not match kind {kind}")]
    Size {
        /// Bytes received.
        len: usize,
        /// The kind byte (0 if too short to have one).
        kind: u8,
    },
    /// The first four bytes are not `MMRB`, or the version is not 1.
    #[error("not a robot datagram (bad magic or version)")]
    Header,
    /// An unknown kind byte.
    #[error("unknown datagram kind {kind}")]
    Kind {
        /// The kind byte.
        kind: u8,
    },
}

fn f64_at(bytes: &[u8], at: usize) -> f64 {
    f64::from_le_bytes(word(bytes, at))
}

fn u64_at(bytes: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(word(bytes, at))
}

fn word(bytes: &[u8], at: usize) -> [u8; 8] {
    let mut out = [0u8; 8];
    out.copy_from_slice(&bytes[at..at + 8]);
    out
}

/// Writes `datagram` into `buf` and returns its length.
pub fn encode(datagram: &Datagram, buf: &mut [u8; MAX_DATAGRAM]) -> usize {
    buf.fill(0);
    buf[..4].copy_from_slice(&MAGIC);
    buf[4] = VERSION;
    let mut put = |at: usize, bytes: [u8; 8]| buf[at..at + 8].copy_from_slice(&bytes);
    match *datagram {
        Datagram::StateRequest { id } => {
            put(8, id.to_le_bytes());
            buf[5] = KIND_REQUEST;
            16
        }
        Datagram::StateReply {
            id,
            robot_time_s,
            state,
            last_command_id,
        } => {
            put(8, id.to_le_bytes());
            put(16, robot_time_s.to_le_bytes());
            for (i, v) in state.iter().enumerate() {
                put(24 + 8 * i, v.to_le_bytes());
            }
            put(48, last_command_id.to_le_bytes());
            buf[5] = KIND_REPLY;
            56
        }
        Datagram::Command { id, u } => {
            put(8, id.to_le_bytes());
            put(16, u[0].to_le_bytes());
            put(24, u[1].to_le_bytes());
            buf[5] = KIND_COMMAND;
            32
        }
    }
}

/// Reads one datagram.
pub fn decode(bytes: &[u8]) -> Result<Datagram, DecodeError> {
    if bytes.len() < 16 {
        return Err(DecodeError::Size {
            len: bytes.len(),
            kind: bytes.get(5).copied().unwrap_or(0),
        });
    }
    if bytes[..4] != MAGIC || bytes[4] != VERSION {
        return Err(DecodeError::Header);
    }
    let kind = bytes[5];
    let expected = match kind {
        KIND_REQUEST => 16,
        KIND_REPLY => 56,
        KIND_COMMAND => 32,
        kind => return Err(DecodeError::Kind { kind }),
    };
    if bytes.len() != expected {
        return Err(DecodeError::Size {
            len: bytes.len(),
            kind,
        });
    }
    let id = u64_at(bytes, 8);
    Ok(match kind {
        KIND_REQUEST => Datagram::StateRequest { id },
        KIND_REPLY => Datagram::StateReply {
            id,
            robot_time_s: f64_at(bytes, 16),
            state: [f64_at(bytes, 24), f64_at(bytes, 32), f64_at(bytes, 40)],
            last_command_id: u64_at(bytes, 48),
        },
        _ => Datagram::Command {
            id,
            u: [f64_at(bytes, 16), f64_at(bytes, 24)],
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_datagram_round_trips_and_has_its_documented_size() {
        let mut buf = [0u8; MAX_DATAGRAM];
        for (datagram, size) in [
            (Datagram::StateRequest { id: u64::MAX }, 16),
            (
                Datagram::StateReply {
                    id: 3,
                    robot_time_s: 1.25,
                    state: [0.1, -0.2, 3.0],
                    last_command_id: 9,
                },
                56,
            ),
            (
                Datagram::Command {
                    id: 1,
                    u: [-1.0, 1.0],
                },
                32,
            ),
        ] {
            let n = encode(&datagram, &mut buf);
            assert_eq!(n, size);
            assert_eq!(decode(&buf[..n]), Ok(datagram));
        }
        // The documented offsets: x of a reply at byte 24, u2 of a command at 24.
        let n = encode(
            &Datagram::Command {
                id: 1,
                u: [0.0, 0.75],
            },
            &mut buf,
        );
        assert_eq!(f64_at(&buf[..n], 24), 0.75);
    }

    #[test]
    fn truncated_foreign_and_unknown_datagrams_are_refused() {
        let mut buf = [0u8; MAX_DATAGRAM];
        let n = encode(
            &Datagram::Command {
                id: 1,
                u: [0.0, 0.0],
            },
            &mut buf,
        );
        assert!(matches!(
            decode(&buf[..n - 1]),
            Err(DecodeError::Size { .. })
        ));
        assert!(matches!(decode(&buf[..8]), Err(DecodeError::Size { .. })));
        let mut foreign = buf;
        foreign[0] = b'X';
        assert_eq!(decode(&foreign[..n]), Err(DecodeError::Header));
        let mut unknown = buf;
        unknown[5] = 9;
        assert_eq!(decode(&unknown[..n]), Err(DecodeError::Kind { kind: 9 }));
    }
}
