//! `herd`: the command line of the herding project (simulate, evaluate, inspect scenarios).
//!
//! The exit code is decided here and only here (see [`cli::EXIT_CODES`]): 0 success,
//! 1 a failed mission (breach or timeout), 2 bad input or a runtime error, 3 a run that
//! missed the latency budget it was required to meet, 130 interrupted (Ctrl-C). Errors print
//! as one line, `error: {:#}` (the context chain); a closed stdout pipe exits 0.

mod cli;
mod command;
mod experiment;
use herding_tools::figures;
mod mission;
mod several_swarms;

use std::process::ExitCode;

use clap::Parser;

use cli::{Cli, Command};
use command::Verdict;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(Verdict::Success) => ExitCode::from(0),
        Ok(Verdict::MissionFailed) => ExitCode::from(1),
        Ok(Verdict::BudgetMissed) => ExitCode::from(3),
        Ok(Verdict::Interrupted) => ExitCode::from(130),
        Err(error) if is_broken_pipe(&error) => ExitCode::from(0),
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: &Cli) -> anyhow::Result<Verdict> {
    figures::register_font()?;
    match &cli.command {
        Command::Sim(args) => command::sim::run(args),
        Command::Eval(args) => command::eval::run(args),
        Command::Scenario(command) => command::scenario::run(command),
        Command::Run(args) => command::run::run(args),
        Command::Train(args) => command::train::run(args),
        Command::Experiment(command) => command::experiment::run(command),
        Command::Stability(args) => command::stability::run(args),
        Command::Replay(args) => command::replay::run(args),
    }
}

fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error
        .chain()
        .any(|cause| cause.downcast_ref::<std::io::Error>().is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe))
}
