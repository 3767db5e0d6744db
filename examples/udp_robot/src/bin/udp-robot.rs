//! `udp-robot`: the robot process. Listens on a UDP address, integrates its
//! own physics in wall time and answers the protocol of
//! `udp_robot::protocol` through a link with the latency, noise and loss
//! given on the command line. Prints `listening on ADDR` first (so a script
//! can pass the port on), its link counts when it exits.

use anyhow::Context;
use clap::Parser;
use std::io::Write;
use std::net::UdpSocket;
use std::time::{Duration, Instant};
use udp_robot::robot::RobotSettings;
use udp_robot::server::Robot;

/// The robot and its link.
#[derive(Debug, Parser)]
#[command(name = "udp-robot")]
struct Args {
    /// UDP address to listen on (port 0: any free port).
    #[arg(long, default_value = "127.0.0.1:47800")]
    listen: String,
    /// Initial state `x,y,theta` (metres, metres, radians).
    #[arg(
        long,
        allow_hyphen_values = true,
        default_value = "-0.7071,0.7071,-0.7854"
    )]
    x0: String,
    /// Probability that a datagram is lost, each direction.
    #[arg(long, default_value_t = 0.0)]
    loss: f64,
    /// One-way latency of every datagram, milliseconds.
    #[arg(long, default_value_t = 1.0)]
    latency_ms: f64,
    /// Standard deviation of the position measurement noise, metres.
    #[arg(long, default_value_t = 0.0)]
    noise_pos: f64,
    /// Standard deviation of the heading measurement noise, radians.
    #[arg(long, default_value_t = 0.0)]
    noise_theta: f64,
    /// Constant disturbance d acting on the robot.
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.0)]
    disturbance: f64,
    /// Seed of the loss and noise generator.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The robot's own watchdog: u = 0 after this many ms without a command.
    #[arg(long, default_value_t = 100.0)]
    command_timeout_ms: f64,
    /// Exit after this many seconds.
    #[arg(long, default_value_t = 600.0)]
    duration_s: f64,
}

fn millis(field: &str, value: f64) -> anyhow::Result<Duration> {
    Duration::try_from_secs_f64(value * 1e-3)
        .map_err(|_| anyhow::anyhow!("--{field} {value}: must be a finite number ≥ 0"))
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let x0: Vec<f64> = args
        .x0
        .split(',')
        .map(|v| v.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--x0 '{}': expected x,y,theta", args.x0))?;
    let [x, y, theta] = x0[..] else {
        anyhow::bail!("--x0 '{}': expected three numbers x,y,theta", args.x0);
    };
    let settings = RobotSettings {
        x0: [x, y, theta],
        disturbance: args.disturbance,
        latency: millis("latency-ms", args.latency_ms)?,
        loss: args.loss,
        noise_pos_m: args.noise_pos,
        noise_theta_rad: args.noise_theta,
        command_timeout: millis("command-timeout-ms", args.command_timeout_ms)?,
        seed: args.seed,
        ..RobotSettings::default()
    };
    settings.validate()?;
    let duration = Duration::try_from_secs_f64(args.duration_s)
        .map_err(|_| anyhow::anyhow!("--duration-s {}: must be ≥ 0", args.duration_s))?;
    let socket = UdpSocket::bind(&args.listen)
        .with_context(|| format!("--listen {}: cannot bind", args.listen))?;
    let addr = socket.local_addr()?;
    println!("listening on {addr}");
    std::io::stdout().flush()?;
    let mut robot = Robot::new(socket, settings);
    let counts = robot.run_until(Instant::now() + duration)?;
    eprintln!("udp-robot: {counts:?}, final state {:?}", robot.state());
    Ok(())
}
