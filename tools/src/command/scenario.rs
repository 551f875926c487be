//! `herd scenario list` and `herd scenario show NAME`.

use anyhow::{Result, anyhow};
use herding::Scenario;

use super::{Verdict, print};
use crate::cli::ScenarioCommand;

/// Runs a `scenario` subcommand.
pub fn run(command: &ScenarioCommand) -> Result<Verdict> {
    match command {
        ScenarioCommand::List => {
            let mut text = String::new();
            for name in Scenario::builtin_names() {
                text.push_str(name);
                text.push('\n');
            }
            print(&text)?;
        }
        ScenarioCommand::Show { name } => {
            let toml = Scenario::builtin_text(name).ok_or_else(|| {
                anyhow!("unknown scenario `{name}` (known: {})", Scenario::builtin_names().join(", "))
            })?;
            print(toml)?;
            if !toml.ends_with('\n') {
                print("\n")?;
            }
        }
    }
    Ok(Verdict::Success)
}
