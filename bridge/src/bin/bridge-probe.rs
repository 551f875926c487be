//! `bridge-probe`: what an outside peer can read from and put into a constellation's
//! Zenoh link. Prints a JSON report (peers connected, messages read, messages put).
//!
//! ```text
//! bridge-probe --connect tcp/10.77.0.1:7447 --key herd/lab --seconds 3 --put-to base
//! bridge-probe --connect tcp/10.77.0.1:7447 --key herd/lab --user team --password-file team.pw
//! ```

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Parser;
use herding_bridge::link::Credentials;
use herding_bridge::probe::{Probe, run};

/// Connects to a constellation's Zenoh link as an outside peer and reports what it could do.
#[derive(Debug, Parser)]
#[command(name = "bridge-probe", version)]
struct Args {
    /// The endpoint of a host's bridge, e.g. tcp/10.77.0.1:7447.
    #[arg(long, value_name = "ENDPOINT")]
    connect: String,
    /// The constellation key (`[link] key`; a constellation's default: `herd/<name>`).
    #[arg(long, value_name = "KEY")]
    key: String,
    /// Present this user name (with --password-file).
    #[arg(long, requires = "password_file")]
    user: Option<String>,
    /// The file whose first line is the password.
    #[arg(long, value_name = "FILE", requires = "user")]
    password_file: Option<PathBuf>,
    /// How long to read, s.
    #[arg(long, default_value_t = 3.0, value_name = "S")]
    seconds: f64,
    /// Put junk every 50 ms on these hosts' observation, decision and status keys.
    #[arg(long, value_name = "HOST")]
    put_to: Vec<String>,
}

fn main() -> ExitCode {
    match body() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bridge-probe: error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn body() -> Result<()> {
    let args = Args::parse();
    if !(args.seconds.is_finite() && args.seconds > 0.0 && args.seconds < 3600.0) {
        anyhow::bail!("--seconds {} must lie in (0, 3600)", args.seconds);
    }
    let credentials = match (&args.user, &args.password_file) {
        (Some(user), Some(file)) => Some(Credentials::read(user, file)?),
        _ => None,
    };
    let scratch = std::env::temp_dir();
    let probe = Probe {
        connect: &args.connect,
        key: &args.key,
        credentials,
        duration: Duration::from_secs_f64(args.seconds),
        put_to: args.put_to.clone(),
        scratch: &scratch,
    };
    let report = run(&probe)?;
    println!("{}", serde_json::to_string(&report).context("cannot encode the report")?);
    Ok(())
}
