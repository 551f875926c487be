//! The command line of `herd`, as clap derive types. The doc comments are `--help`.

use clap::{Args, Parser, Subcommand, ValueEnum};
use herding::scenario::{HiddenSource, InitKind};

/// Exit codes, written once here for `--help` and once in `main.rs` for the process.
pub const EXIT_CODES: &str = "\
Exit codes:
  0  success (sim: the swarm was delivered; eval, scenario: the command completed)
  1  the mission failed (sim: breach or timeout)
  2  bad input or runtime error (unknown scenario, invalid file or --set, I/O failure)";

/// Herding a faster attacking swarm with a team of defenders: simulate, evaluate, inspect.
#[derive(Debug, Parser)]
#[command(name = "herd", version, after_help = EXIT_CODES)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The commands of `herd`.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Runs one mission (defending, then guiding) and writes summary.json, trajectory.csv
    /// and figures (PNG and SVG) into the output folder.
    #[command(after_help = EXIT_CODES)]
    Sim(SimArgs),
    /// Runs N independent missions in parallel (trial t uses seed S + t) and prints the
    /// success rate with its 95 % Wilson interval, steps and step time.
    #[command(after_help = EXIT_CODES)]
    Eval(EvalArgs),
    /// Lists or shows the scenarios embedded in the binary.
    #[command(subcommand, after_help = EXIT_CODES)]
    Scenario(ScenarioCommand),
}

/// What one mission is: scenario, seed, strategy, start and overrides.
#[derive(Debug, Clone, Args)]
pub struct MissionArgs {
    /// A builtin scenario name (see `herd scenario list`) or a path to a scenario TOML file.
    #[arg(long, default_value = "train", value_name = "NAME|FILE")]
    pub scenario: String,
    /// Seed of the start and of the sensing noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Who decides the formation in the defending phase.
    #[arg(long, value_enum, default_value_t = StrategyKind::Scripted)]
    pub strategy: StrategyKind,
    /// Where the formation starts relative to the swarm (default: the scenario's).
    #[arg(long, value_enum)]
    pub init: Option<InitArg>,
    /// Whether the attackers' hidden parameters are the fixed set or drawn per mission
    /// (default: the scenario's).
    #[arg(long, value_enum)]
    pub hidden: Option<HiddenArg>,
    /// Overrides one scenario key before validation, e.g. `--set model.sensing.profile=off`;
    /// may be repeated.
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    pub overrides: Vec<String>,
}

/// `herd sim`.
#[derive(Debug, Clone, Args)]
pub struct SimArgs {
    #[command(flatten)]
    pub mission: MissionArgs,
    /// Output folder (created if missing).
    #[arg(long, default_value = "out/sim", value_name = "DIR")]
    pub out: std::path::PathBuf,
}

/// `herd eval`.
#[derive(Debug, Clone, Args)]
pub struct EvalArgs {
    #[command(flatten)]
    pub mission: MissionArgs,
    /// Number of independent missions.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    pub trials: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `herd scenario ...`.
#[derive(Debug, Clone, Subcommand)]
pub enum ScenarioCommand {
    /// Lists the builtin scenario names.
    List,
    /// Prints a builtin scenario's TOML (every key commented).
    Show {
        /// A builtin scenario name.
        name: String,
    },
}

/// The defending-phase strategy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum StrategyKind {
    /// The hand-written formation script (the non-learned reference).
    Scripted,
    /// The learned policy.
    Policy,
}

impl StrategyKind {
    /// The name used on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            StrategyKind::Scripted => "scripted",
            StrategyKind::Policy => "policy",
        }
    }
}

/// `--init`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InitArg {
    /// The formation between the protected area and the swarm.
    Front,
    /// The formation on the far side of the protected area.
    Behind,
    /// Front or behind, 50/50 per mission.
    Mixed,
}

impl From<InitArg> for InitKind {
    fn from(arg: InitArg) -> Self {
        match arg {
            InitArg::Front => InitKind::Front,
            InitArg::Behind => InitKind::Behind,
            InitArg::Mixed => InitKind::Mixed,
        }
    }
}

/// `--hidden`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum HiddenArg {
    /// The scenario's fixed attacker parameters.
    Fixed,
    /// Drawn per mission from the scenario's ranges.
    Drawn,
}

impl From<HiddenArg> for HiddenSource {
    fn from(arg: HiddenArg) -> Self {
        match arg {
            HiddenArg::Fixed => HiddenSource::Fixed,
            HiddenArg::Drawn => HiddenSource::Drawn,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_line_is_well_formed() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }

    #[test]
    fn sim_defaults_are_train_seed_zero_scripted_out_sim() {
        let cli = Cli::try_parse_from(["herd", "sim"]).unwrap();
        let Command::Sim(args) = cli.command else { panic!("not sim") };
        assert_eq!(args.mission.scenario, "train");
        assert_eq!(args.mission.seed, 0);
        assert_eq!(args.mission.strategy, StrategyKind::Scripted);
        assert_eq!(args.out, std::path::PathBuf::from("out/sim"));
        assert!(args.mission.overrides.is_empty());
    }

    #[test]
    fn set_may_be_repeated() {
        let cli = Cli::try_parse_from(["herd", "eval", "--set", "a.b=1", "--set", "c=2", "--trials", "3"]).unwrap();
        let Command::Eval(args) = cli.command else { panic!("not eval") };
        assert_eq!(args.mission.overrides, vec!["a.b=1".to_string(), "c=2".to_string()]);
        assert_eq!(args.trials, 3);
    }

    #[test]
    fn zero_trials_is_rejected() {
        assert!(Cli::try_parse_from(["herd", "eval", "--trials", "0"]).is_err());
    }
}
