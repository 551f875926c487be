//! The command line of `herd`, as clap derive types. The doc comments are `--help`.

use clap::{Args, Parser, Subcommand};
use herding::scenario::{HiddenSource, InitKind};
use herding_policy::choice::StrategyKind;
use herding_policy::learner::Algorithm;
use herding_policy::reward::RewardVariant;
use herding_policy::training::Pipeline;

/// Exit codes, written once here for `--help` and once in `main.rs` for the process.
pub const EXIT_CODES: &str = "\
Exit codes:
  0  success (sim: the swarm was delivered; eval, scenario: the command completed)
  1  the mission failed (sim: breach or timeout); stability: a run did not converge and stay;
     replay: a replayed decision differs from the recorded one
  2  bad input or runtime error (unknown scenario, invalid file or --set, I/O failure)
  3  run: the mission succeeded but missed the latency budget it was required to meet
     (--require-budget)
  130  run: interrupted (Ctrl-C or SIGTERM); the processes were stopped and cleaned up";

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
    /// Trains a formation policy (scripted demonstrations, behaviour cloning, DDPG/TD3
    /// fine-tuning) and writes checkpoints, train.csv, the learning curve and eval.json.
    #[command(after_help = EXIT_CODES)]
    Train(TrainArgs),
    /// Runs the mission as a constellation of processes (plant, sensing, one per defender,
    /// controller, monitor) over shared memory under a supervisor, and writes
    /// summary.json, trajectory.csv, the latency summary, histogram log and figure.
    #[command(after_help = EXIT_CODES)]
    Run(crate::command::run::RunArgs),
    /// Runs one of the paper's experiments on many missions in parallel and writes a
    /// results folder (Markdown table with the paper's numbers, CSV, figures).
    #[command(subcommand, after_help = EXIT_CODES)]
    Experiment(ExperimentCommand),
    /// Checks training runs against the learner's stability criterion: once a run's success
    /// over the last 100 episodes reaches 0.9, it never falls more than 10 points below its
    /// running best (a run that never reaches 0.9 fails). Exit 1 if any run fails.
    #[command(after_help = EXIT_CODES)]
    Stability(StabilityArgs),
    /// Re-runs the defenders' decisions of a recording (`herd run --record`) from its
    /// recorded inputs and reports the first step where a decision differs; with
    /// `--from-step K --strategy S`, S decides from step K and the mission is continued in
    /// process (trajectory, summary and figures). Exit 1 if a decision differs.
    #[command(after_help = EXIT_CODES)]
    Replay(crate::command::replay::ReplayArgs),
}

/// `herd stability`.
#[derive(Debug, Clone, Args)]
pub struct StabilityArgs {
    /// `train.csv` files, or training folders that hold one.
    #[arg(required = true, value_name = "TRAIN_CSV|DIR")]
    pub runs: Vec<std::path::PathBuf>,
    /// Print one JSON object per run instead of a table.
    #[arg(long)]
    pub json: bool,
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
    /// Who decides the formation in the defending phase (default: the shipped policy).
    #[arg(long, value_enum, default_value_t = StrategyKind::Policy)]
    pub strategy: StrategyKind,
    /// Where the formation starts relative to the swarm (default: the scenario's).
    #[arg(long, value_enum)]
    pub init: Option<InitKind>,
    /// Whether the attackers' hidden parameters are the fixed set or drawn per mission
    /// (default: the scenario's).
    #[arg(long, value_enum)]
    pub hidden: Option<HiddenSource>,
    /// Overrides one scenario key before validation, e.g. `--set model.sensing.profile=off`;
    /// may be repeated.
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    pub overrides: Vec<String>,
    /// The checkpoint folder of `--strategy policy`, for every team size (default: the
    /// shipped pair embedded in the binary, models/policy-scale for teams of 10 or more).
    #[arg(long, value_name = "DIR")]
    pub model: Option<std::path::PathBuf>,
    /// "Without negotiation" (SPEC.md §9): c_theta = 0 and the start estimates perturbed
    /// by +-10 % of each parameter's range.
    #[arg(long)]
    pub no_negotiation: bool,
    /// How a baseline (`--strategy voronoi|satellite|mpc`) guides after its capture:
    /// `escort` (each group keeps around its attacker, pushing it to the safe area) or
    /// `rigid` (the notes' hand-over: the captured configuration translated rigidly).
    #[arg(long, value_enum, default_value_t = herding_baselines::GuidingMode::Escort)]
    pub baseline_guiding: herding_baselines::GuidingMode,
}

/// `herd sim`.
#[derive(Debug, Clone, Args)]
pub struct SimArgs {
    #[command(flatten)]
    pub mission: MissionArgs,
    /// Replays a constellation file in process instead: its scenario, seed, strategy,
    /// start estimates and faults (defender kills, packet loss, broadcast loss, link delay,
    /// sensor dropout), so that the trajectory is the one a lockstep `herd run FILE` writes.
    #[arg(
        long,
        value_name = "FILE",
        conflicts_with_all = ["scenario", "seed", "strategy", "init", "hidden", "overrides", "model", "no_negotiation", "baseline_guiding"]
    )]
    pub constellation: Option<std::path::PathBuf>,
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
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub threads: Option<u64>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write one CSV row per trial to FILE: seed, start, outcome, steps and the
    /// attackers' hidden parameters, so that a failing trial can be rerun (`herd sim --seed`)
    /// and studied.
    #[arg(long, value_name = "FILE")]
    pub trials_csv: Option<std::path::PathBuf>,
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

/// `herd train`.
#[derive(Debug, Clone, Args)]
pub struct TrainArgs {
    /// A builtin scenario name or a scenario TOML file.
    #[arg(long, default_value = "train", value_name = "NAME|FILE")]
    pub scenario: String,
    /// Where the training episodes start.
    #[arg(long, value_enum, default_value_t = InitKind::Mixed)]
    pub init: InitKind,
    /// The reward form (SPEC.md §7).
    #[arg(long, value_enum, default_value_t = RewardVariant::StateDependent)]
    pub reward: RewardVariant,
    /// The learner.
    #[arg(long = "algo", value_enum, default_value_t = Algorithm::Td3)]
    pub algorithm: Algorithm,
    /// pure: RL from scratch; bc: behaviour cloning then plain RL; td3bc: behaviour
    /// cloning then RL with the BC term kept.
    #[arg(long, value_enum, default_value_t = Pipeline::Td3bc)]
    pub pipeline: Pipeline,
    /// Train without the velocity observation (SPEC.md §8: the state's relative velocity
    /// fixed), for the ablation of Fig. 7 (`herd experiment ablation --no-velocity-model`).
    #[arg(long)]
    pub no_velocity_observation: bool,
    /// Training episodes (after the demonstrations).
    #[arg(long, default_value_t = 3000)]
    pub episodes: usize,
    /// Seed of networks, demonstrations, exploration and episodes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (created if missing).
    #[arg(long, default_value = "out/train", value_name = "DIR")]
    pub out: std::path::PathBuf,
    /// Continue from this checkpoint folder (no cloning, no warm-up). A folder with an actor
    /// only, such as `models/policy`, starts fresh critics and keeps the actor frozen for
    /// `--frozen-steps` while they warm up.
    #[arg(long, value_name = "CKPT")]
    pub resume: Option<std::path::PathBuf>,
    /// Who demonstrates for behaviour cloning and the TD3+BC term (bc, td3bc): `scripted`,
    /// `shipped` (the shipped policy) or a model folder. A policy teacher keeps a
    /// fine-tuning near the policy it started from, e.g. on another plant or noise.
    #[arg(long, default_value = "scripted", value_name = "scripted|shipped|DIR")]
    pub teacher: String,
    /// Stop cleanly after this many minutes of wall time (checkpoint, log, figure, eval).
    #[arg(long, value_name = "M")]
    pub minutes: Option<f64>,
    /// Demonstration episodes of the teacher (bc, td3bc).
    #[arg(long, default_value_t = 400)]
    pub demo_episodes: usize,
    /// Behaviour-cloning Adam steps of batch 256.
    #[arg(long, default_value_t = 4000)]
    pub bc_steps: usize,
    /// Adam step of the actor during RL (default: SPEC.md §8's 1e-3 for pure and bc, 1e-4
    /// for td3bc, whose fine-tuning collapses with larger steps).
    #[arg(long)]
    pub actor_lr: Option<f64>,
    /// Adam step of the critics (SPEC.md §8: 1e-3).
    #[arg(long, default_value_t = 1e-3)]
    pub critic_lr: f64,
    /// α of TD3+BC, the weight of the critic's term against the cloning term (td3bc only;
    /// default 0.5: the 2.5 of Fujimoto & Gu let the fine-tuning collapse, and 1.0 let one
    /// run of twenty fall 12 points; RESULTS.md §3).
    #[arg(long)]
    pub bc_alpha: Option<f64>,
    /// Exploration σ as a fraction of each action bound (SPEC.md §8: 0.1).
    #[arg(long, default_value_t = 0.1)]
    pub exploration_sigma: f64,
    /// Environment steps with the actor frozen while the critic warms up (bc, td3bc).
    #[arg(long, default_value_t = 30_000)]
    pub frozen_steps: u64,
    /// Training episodes are truncated (bootstrapped) after this many steps.
    #[arg(long, default_value_t = 1000)]
    pub step_cap: u32,
    /// Episodes with the fixed attacker set before they are drawn (the curriculum).
    #[arg(long, default_value_t = 2000)]
    pub fixed_hidden_episodes: usize,
    /// A checkpoint every this many episodes.
    #[arg(long, default_value_t = 200)]
    pub checkpoint_every: usize,
    /// Deterministic evaluation episodes at the end, per start (front and behind).
    #[arg(long, default_value_t = 200)]
    pub eval_episodes: usize,
    /// Validation episodes per start (front and behind, seeds apart from training and
    /// evaluation) at every checkpoint; the best checkpoint is kept as `best/` (0: off).
    #[arg(long, default_value_t = 0)]
    pub validation_episodes: usize,
    /// Overrides one scenario key, e.g. `--set model.sensing.profile=off`; may be repeated.
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    pub overrides: Vec<String>,
    /// One more scenario variant the training episodes are drawn from, each episode by its
    /// seed: overrides on top of the scenario and `--set`, `;`-separated, e.g.
    /// `--variant 'model.sensing.profile="slope"'` (a curriculum over noise or team size);
    /// may be repeated. Validation and the final evaluation stay on the scenario itself.
    #[arg(long = "variant", value_name = "KEY.PATH=VALUE[;...]")]
    pub variants: Vec<String>,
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
    fn sim_defaults_are_train_seed_zero_policy_out_sim() {
        let cli = Cli::try_parse_from(["herd", "sim"]).unwrap();
        let Command::Sim(args) = cli.command else { panic!("not sim") };
        assert_eq!(args.mission.scenario, "train");
        assert_eq!(args.mission.seed, 0);
        assert_eq!(args.mission.strategy, StrategyKind::Policy);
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

/// `herd experiment`.
#[derive(Debug, Clone, Subcommand)]
pub enum ExperimentCommand {
    /// Table III: success rate over communication radius x packet loss (in process, the
    /// runtime's per-link loss model).
    Comm(CommArgs),
    /// Fig. 7: the full method, without negotiation and without velocity observation,
    /// from identical starts: figures of one shown run and success rates over the trials.
    Ablation(AblationArgs),
    /// Fig. 6: state-dependent against static-weight reward, front and behind starts,
    /// four `herd train` runs with the same learner, seed and episodes; the learning
    /// curves in one figure and the final success rates beside the paper's.
    Rewards(RewardsArgs),
    /// Table V: the four scale scenarios, the policy with both transfers and the scripted
    /// strategy: steps, runtime per episode and per step (and its decision part), success
    /// rate beside the paper's, and one trajectory and metrics figure per scale.
    Scale(ScaleArgs),
    /// Figs. 10 and 11: the attack patterns (pattern-v, pattern-two, pattern-seq) and the
    /// lab scenes of unicycle robots (lab-6v2, lab-7v3), 50 trials each: success rates against their targets and
    /// a trajectory and metrics figure per scene (the lab's in lab metres).
    Patterns(PatternsArgs),
    /// Table IV: success rate over the barrier threshold coefficient λ_str × {no
    /// correction, correction, correction + 2, + 4, + 6 defenders}, with a heat map.
    Barrier(BarrierArgs),
    /// Fig. 8: the formation method (`--strategy`, on noisy estimates) against the
    /// Voronoi, satellite and MPC baselines (on the true state) under condition 1
    /// (compare-c1) and condition 2 (compare-c2): success rates with intervals, D_S and
    /// D_P over time, decision time per step, one shown run per method.
    Compare(CompareArgs),
}

/// `herd experiment compare`.
#[derive(Debug, Clone, Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub common: ExperimentCommon,
    /// The conditions' scenarios (columns); `--scenario` is not used here.
    #[arg(long, value_delimiter = ',', default_values_t = crate::experiment::compare::CONDITIONS.map(|(_, s)| s.to_string()).to_vec())]
    pub scenarios: Vec<String>,
    /// The baselines (rows after ours).
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = herding_baselines::BaselineKind::ALL.to_vec())]
    pub baselines: Vec<herding_baselines::BaselineKind>,
    /// The seed of the run drawn per method and condition (default: --seed).
    #[arg(long)]
    pub shown_seed: Option<u64>,
}

/// `herd experiment scale`.
#[derive(Debug, Clone, Args)]
pub struct ScaleArgs {
    #[command(flatten)]
    pub common: ExperimentCommon,
    /// The scenarios (rows); `--scenario` is not used here.
    #[arg(long, value_delimiter = ',', default_values_t = crate::experiment::scale::SCALE_SCENARIOS.map(String::from).to_vec())]
    pub scenarios: Vec<String>,
    /// Leave out the scripted strategy's rows.
    #[arg(long)]
    pub no_scripted: bool,
    /// The seed of the run drawn per scale (default: --seed).
    #[arg(long)]
    pub shown_seed: Option<u64>,
}

/// `herd experiment patterns`.
#[derive(Debug, Clone, Args)]
pub struct PatternsArgs {
    #[command(flatten)]
    pub common: ExperimentCommon,
    /// The scenes (rows); `--scenario` is not used here.
    #[arg(long, value_delimiter = ',', default_values_t = crate::experiment::patterns::PATTERN_SCENES.map(String::from).to_vec())]
    pub scenes: Vec<String>,
    /// The seed of the run drawn per scene (default: --seed).
    #[arg(long)]
    pub shown_seed: Option<u64>,
}

/// `herd experiment barrier`.
#[derive(Debug, Clone, Args)]
pub struct BarrierArgs {
    #[command(flatten)]
    pub common: ExperimentCommon,
    /// Threshold coefficients λ_str (columns).
    #[arg(long, value_delimiter = ',', default_values_t = crate::experiment::barrier::PAPER_LAMBDAS.to_vec())]
    pub lambdas: Vec<f64>,
}

/// `herd experiment rewards`.
#[derive(Debug, Clone, Args)]
pub struct RewardsArgs {
    /// The learner of all four runs (`herd train --pipeline`).
    #[arg(long, value_enum, default_value_t = Pipeline::Pure)]
    pub pipeline: Pipeline,
    /// The RL algorithm of all four runs.
    #[arg(long = "algo", value_enum, default_value_t = Algorithm::Ddpg)]
    pub algorithm: Algorithm,
    /// Training episodes of each run (the shared budget).
    #[arg(long, default_value_t = 600)]
    pub episodes: usize,
    /// The first seed: every cell trains with seeds S, S + 1, ... (the same in every cell).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// How many seeds per cell (the figure shows their mean and range, the table their spread).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub seeds: u64,
    /// Results folder (default out/experiment/rewards); reward R from start S with seed N
    /// trains into R-S/seed-N/.
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Keep runs whose folder already holds a finished training (train.csv and eval.json)
    /// and only train the missing ones.
    #[arg(long)]
    pub reuse: bool,
    /// A tiny budget that only checks the harness (3 episodes, 3 evaluation missions).
    #[arg(long)]
    pub quick: bool,
}

/// What every experiment takes.
#[derive(Debug, Clone, Args)]
pub struct ExperimentCommon {
    /// A builtin scenario name or a scenario TOML file.
    #[arg(long, default_value = "train", value_name = "NAME|FILE")]
    pub scenario: String,
    /// Who decides the formation in the defending phase.
    #[arg(long, value_enum, default_value_t = StrategyKind::Policy)]
    pub strategy: StrategyKind,
    /// The checkpoint folder of `--strategy policy`, for every team size (default: the
    /// shipped pair embedded in the binary, models/policy-scale for teams of 10 or more).
    #[arg(long, value_name = "DIR")]
    pub model: Option<std::path::PathBuf>,
    /// Seed of trial 0; trial t uses seed + t (the same seeds in every cell or variant).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Trials per cell or variant (default 100; 3 with --quick).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub trials: Option<u64>,
    /// A small run that only checks the harness (a few trials per cell).
    #[arg(long)]
    pub quick: bool,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub threads: Option<u64>,
    /// Results folder (default out/experiment/NAME, NAME the experiment).
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Overrides one scenario key before validation; may be repeated.
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    pub overrides: Vec<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// `herd experiment comm`.
#[derive(Debug, Clone, Args)]
pub struct CommArgs {
    #[command(flatten)]
    pub common: ExperimentCommon,
    /// Communication radii, m.
    #[arg(long, value_delimiter = ',', default_values_t = vec![4.0, 5.0, 6.0])]
    pub radii: Vec<f64>,
    /// Packet loss rates on every defender-to-defender link.
    #[arg(long, value_delimiter = ',', default_values_t = vec![0.2, 0.4, 0.6, 0.8])]
    pub losses: Vec<f64>,
    /// The defenders' start estimates θ_i(0) perturbed by ± this fraction of each
    /// parameter's range (p_c equal), so that they must negotiate to agree; 0 starts
    /// them all equal (then every defender decides the same from the shared observation
    /// and packet loss cannot matter).
    #[arg(long, default_value_t = 0.1)]
    pub perturb: f64,
    /// Run the cells through the real constellation (lockstep processes over shared
    /// memory, one trial at a time) beside the in-process trials of the same seeds, and
    /// compare them trial by trial; e.g. `--radii 5 --losses 0.4 --trials 20`.
    #[arg(long)]
    pub constellation: bool,
    /// Which rows: `paper` (only the estimates between defenders are lost), `broadcast`
    /// (the navigation broadcast is lost too, per defender, at the same rate), or `both`.
    #[arg(long, value_enum, default_value_t = BroadcastRows::Both)]
    pub broadcast: BroadcastRows,
}

/// The row sets of `herd experiment comm`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BroadcastRows {
    /// The paper's rows: the estimates between defenders are lost.
    Paper,
    /// The navigation broadcast is lost too, per defender, at the same rate.
    Broadcast,
    /// Both sets of rows.
    Both,
}

impl BroadcastRows {
    /// The row sets, as "is the broadcast lost too".
    pub fn rows(self) -> Vec<bool> {
        match self {
            BroadcastRows::Paper => vec![false],
            BroadcastRows::Broadcast => vec![true],
            BroadcastRows::Both => vec![false, true],
        }
    }
}

/// `herd experiment ablation`.
#[derive(Debug, Clone, Args)]
pub struct AblationArgs {
    #[command(flatten)]
    pub common: ExperimentCommon,
    /// The seed of the run whose figures are drawn (default: --seed).
    #[arg(long)]
    pub shown_seed: Option<u64>,
    /// Where the formation starts (default: the scenario's).
    #[arg(long, value_enum)]
    pub init: Option<InitKind>,
    /// A policy trained without velocity observation (`herd train
    /// --no-velocity-observation`; its metadata must say so) for that variant (default:
    /// the full policy with its velocity features fixed, an input ablation).
    #[arg(long, value_name = "DIR")]
    pub no_velocity_model: Option<std::path::PathBuf>,
}
