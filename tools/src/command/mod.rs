//! One module per `herd` command; each returns a [`Verdict`] that `main` maps to the exit code.

pub mod eval;
pub mod experiment;
pub mod replay;
pub mod run;
pub mod scenario;
pub mod sim;
pub mod stability;
pub mod train;

use std::io::Write;

/// What a command that ran to completion found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Exit 0: delivered, or the command completed.
    Success,
    /// Exit 1: the mission ended in a breach or a timeout.
    MissionFailed,
    /// Exit 3: the mission succeeded, but the run was required to meet its latency
    /// budget (`herd run --require-budget`) and did not.
    BudgetMissed,
    /// Exit 130 (128 + SIGINT, the shell's convention): Ctrl-C or SIGTERM stopped the run.
    Interrupted,
}

/// One "wrote PATH" line per file, for the end of a command's report.
pub fn wrote<'a>(paths: impl IntoIterator<Item = &'a std::path::PathBuf>) -> String {
    paths.into_iter().map(|path| format!("wrote {}\n", path.display())).collect()
}

/// Writes `text` to stdout (a closed pipe surfaces as an `io::Error` for `main`).
pub fn print(text: &str) -> std::io::Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()
}
