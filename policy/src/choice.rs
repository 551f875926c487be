//! Which strategy the defenders run, chosen by name on a command line or in a
//! constellation file, and built the same way by `herd` and by the defender processes:
//! a formation strategy (the learned policy, the script), or one of the comparison's
//! baselines (`herding-baselines`, which command the defenders directly and run in
//! process only).
//!
//! A [`Strategy`] is loaded once (the policy's checkpoint is read and checked there) and
//! then gives each mission, trial or process its own [`Strategy::instance`] (strategies
//! keep per-mission state).

use std::path::Path;

use herding::params::ModelParams;
use herding::scripted::ScriptedStrategy;
use herding::world::DefenderStrategy;
use herding_baselines::{BaselineConfig, BaselineKind};
use serde::{Deserialize, Serialize};

use crate::checkpoint::{
    CheckpointError, LARGE_TEAM_SIZE, SHIPPED_LARGE_TEAM_MODEL_NAME, load_model, load_shipped_for_large_teams,
};
use crate::network::ComputeBackend;
use crate::strategy::PolicyStrategy;

/// `policy` (a trained actor), `scripted` (the hand-written reference), or a baseline of
/// the comparison: `voronoi`, `satellite`, `mpc`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum StrategyKind {
    /// The learned policy.
    #[default]
    Policy,
    /// The hand-written formation script (the non-learned reference).
    Scripted,
    /// Baseline: Voronoi pursuit with a guard per attacker (Deng & Kong 2020).
    Voronoi,
    /// Baseline: satellite-style orbits around each attacker (Chen et al. 2024, T-ASE).
    Satellite,
    /// Baseline: a polygon per attacker by model-predictive control (Chen et al. 2024, RA-L).
    Mpc,
}

impl StrategyKind {
    /// The name used on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            StrategyKind::Policy => "policy",
            StrategyKind::Scripted => "scripted",
            StrategyKind::Voronoi => "voronoi",
            StrategyKind::Satellite => "satellite",
            StrategyKind::Mpc => "mpc",
        }
    }

    /// The baseline of this kind (None for the formation strategies).
    pub fn baseline(self) -> Option<BaselineKind> {
        match self {
            StrategyKind::Policy | StrategyKind::Scripted => None,
            StrategyKind::Voronoi => Some(BaselineKind::Voronoi),
            StrategyKind::Satellite => Some(BaselineKind::Satellite),
            StrategyKind::Mpc => Some(BaselineKind::Mpc),
        }
    }

    /// The strategy kind of a baseline.
    pub fn of_baseline(kind: BaselineKind) -> Self {
        match kind {
            BaselineKind::Voronoi => StrategyKind::Voronoi,
            BaselineKind::Satellite => StrategyKind::Satellite,
            BaselineKind::Mpc => StrategyKind::Mpc,
        }
    }
}

/// A strategy ready to hand out instances.
#[derive(Clone, Debug)]
pub enum Strategy {
    /// The hand-written script.
    Scripted,
    /// A trained actor with its encoding.
    Policy(Box<PolicyStrategy>),
    /// A baseline of the comparison with its parameters: it commands the defenders on
    /// the true state and decides no formation.
    Baseline(BaselineKind, Box<BaselineConfig>),
}

impl Strategy {
    /// The strategy of `kind`; `model` is the checkpoint folder of a policy, which then
    /// decides for every team. `None` is the shipped pair embedded in the binary:
    /// `models/policy`, and `models/policy-scale` for teams of
    /// [`LARGE_TEAM_SIZE`] defenders or more.
    pub fn load(kind: StrategyKind, model: Option<&Path>) -> Result<Self, CheckpointError> {
        Ok(match kind {
            StrategyKind::Scripted => Strategy::Scripted,
            StrategyKind::Policy => {
                let checkpoint = load_model(model, ComputeBackend::default())?;
                let policy = PolicyStrategy::from_checkpoint(&checkpoint)?;
                let policy = match model {
                    Some(_) => policy,
                    None => {
                        let large = load_shipped_for_large_teams(ComputeBackend::default())?;
                        policy.with_larger_teams(LARGE_TEAM_SIZE, PolicyStrategy::from_checkpoint(&large)?)
                    }
                };
                Strategy::Policy(Box::new(policy))
            }
            StrategyKind::Voronoi | StrategyKind::Satellite | StrategyKind::Mpc => {
                let baseline = kind.baseline().expect("a baseline kind");
                Strategy::Baseline(baseline, Box::default())
            }
        })
    }

    /// Which kind it is.
    pub fn kind(&self) -> StrategyKind {
        match self {
            Strategy::Scripted => StrategyKind::Scripted,
            Strategy::Policy(_) => StrategyKind::Policy,
            Strategy::Baseline(kind, _) => StrategyKind::of_baseline(*kind),
        }
    }

    /// What a user should know when the policy meets a team it was not trained on, or
    /// `None` (the script, or the trained team): a mission of `defenders` whose scenario
    /// maps teams onto `model.trained_team_size` (N_π of the formation transfer,
    /// SPEC.md §9). A checkpoint trained on another N_π than the scenario's gets the
    /// transfer of a team it never saw; one used on a larger or smaller team relies on
    /// the transfer.
    pub fn team_note(&self, defenders: usize, model: &ModelParams) -> Option<String> {
        let Strategy::Policy(policy) = self else {
            return None;
        };
        let trained = policy.trained_team_size()?;
        let transfer_to = model.trained_team_size;
        if trained != transfer_to {
            return Some(format!(
                "the policy was trained on {trained} defenders (its metadata's team_size), but the scenario's \
                 model.trained_team_size is {transfer_to}: the formation transfer (SPEC.md §9) maps this team of \
                 {defenders} onto {transfer_to} defenders, a team the policy never saw; set \
                 model.trained_team_size = {trained} (e.g. --set model.trained_team_size={trained})"
            ));
        }
        if let Some(from) = policy.larger_teams_from().filter(|from| defenders >= *from) {
            return Some(format!(
                "this mission has {defenders} defenders: from {from} on, the shipped policy is \
                 {SHIPPED_LARGE_TEAM_MODEL_NAME}, trained over teams of 8 to 50, whose formation the transfer \
                 (SPEC.md §9) maps onto a team of {trained}"
            ));
        }
        (defenders != trained).then(|| {
            format!(
                "the policy was trained on {trained} defenders; this mission has {defenders}, which the formation \
                 transfer (SPEC.md §9) maps onto a team of {trained}"
            )
        })
    }

    /// A fresh formation strategy for one mission (reset it with the mission's context);
    /// `None` for a baseline, which decides no formation (it runs through
    /// `herding_baselines::BaselineDriver`).
    pub fn instance(&self) -> Option<Box<dyn DefenderStrategy + Send>> {
        match self {
            Strategy::Scripted => Some(Box::new(ScriptedStrategy::default())),
            Strategy::Policy(policy) => Some(Box::new(policy.as_ref().clone())),
            Strategy::Baseline(..) => None,
        }
    }

    /// Whether this strategy can run a mission of N `defenders` against M `attackers`:
    /// the baselines need enough defenders per attacker; the error says why not.
    pub fn check_team(&self, defenders: usize, attackers: usize) -> Result<(), herding_baselines::BaselineError> {
        match self {
            Strategy::Baseline(kind, _) => kind.check_team(defenders, attackers),
            Strategy::Scripted | Strategy::Policy(_) => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_team_note_says_when_the_policy_meets_another_team_or_another_transfer_size() {
        let shipped = Strategy::load(StrategyKind::Policy, None).unwrap();
        let model = ModelParams::default();
        assert_eq!(shipped.team_note(8, &model), None, "the shipped policy was trained on 8");
        let nine = shipped.team_note(9, &model).unwrap();
        assert!(nine.contains("trained on 8") && nine.contains("has 9"), "{nine}");
        let larger = shipped.team_note(50, &model).unwrap();
        assert!(larger.contains("models/policy-scale") && larger.contains("has 50 defenders"), "{larger}");
        let Strategy::Policy(policy) = &shipped else { unreachable!("the policy") };
        assert_eq!(policy.larger_teams_from(), Some(LARGE_TEAM_SIZE));
        let Strategy::Policy(one) = Strategy::load(
            StrategyKind::Policy,
            Some(&std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/policy")),
        )
        .unwrap() else {
            unreachable!("the policy")
        };
        assert!(one.larger_teams_from().is_none(), "a model folder decides for every team");
        let other = ModelParams { trained_team_size: 5, ..ModelParams::default() };
        let mismatch = shipped.team_note(8, &other).unwrap();
        assert!(mismatch.contains("model.trained_team_size is 5") && mismatch.contains("never saw"), "{mismatch}");
        assert_eq!(Strategy::Scripted.team_note(50, &model), None);
    }
}
