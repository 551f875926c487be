//! Deterministic evaluation of a herding actor on the training task (no exploration
//! noise, hidden parameters drawn, full mission length), summarised as rates and the
//! median time to surround.

use herding::Outcome;
use herding::scenario::{InitKind, Scenario};
use serde::{Deserialize, Serialize};

use crate::herding_env::{HerdingEnv, HerdingEnvConfig};
use crate::inference::ActorInference;
use crate::reward::RewardVariant;
use crate::training::evaluate;

/// What an evaluation found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvaluationSummary {
    /// Episodes run.
    pub episodes: usize,
    /// First seed; episode k uses `first_seed + k` (the seeds of `herd eval`).
    pub first_seed: u64,
    /// Share of episodes ended surrounded (the training success).
    pub success_rate: f64,
    /// Share ended by a breach.
    pub breach_rate: f64,
    /// Share that timed out.
    pub timeout_rate: f64,
    /// Median time to surround over the surrounded episodes, s (`None` if none).
    pub median_surround_time_s: Option<f64>,
    /// Mean undiscounted return (unscaled).
    pub mean_return: f64,
}

/// The median of `values` (mean of the middle two for an even count).
fn median(mut values: Vec<f64>) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    Some(if n % 2 == 1 { values[n / 2] } else { 0.5 * (values[n / 2 - 1] + values[n / 2]) })
}

/// Runs `actor` deterministically on `episodes` missions of `scenario` from `init`
/// (hidden parameters drawn, no step cap below the World's own time-out).
pub fn evaluate_herding(
    scenario: &Scenario,
    init: Option<InitKind>,
    reward: RewardVariant,
    actor: &ActorInference,
    episodes: usize,
    first_seed: u64,
) -> EvaluationSummary {
    let config =
        HerdingEnvConfig { init, reward, fixed_hidden_episodes: 0, step_cap: u32::MAX, ..HerdingEnvConfig::default() };
    let mut env = HerdingEnv::new(scenario.clone(), config);
    env.set_team_actor(actor.clone());
    let mut policy = actor.clone();
    let seeds: Vec<u64> = (0..episodes as u64).map(|k| first_seed + k).collect();
    let reports = evaluate(&mut env, &mut policy, &seeds, u32::MAX);
    let dt = scenario.model.dt;
    let count = |o: Outcome| reports.iter().filter(|r| r.last_info.and_then(|i| i.outcome) == Some(o)).count();
    let n = reports.len().max(1) as f64;
    let times =
        reports.iter().filter(|r| r.last_info.is_some_and(|i| i.surrounded())).map(|r| r.steps as f64 * dt).collect();
    EvaluationSummary {
        episodes: reports.len(),
        first_seed,
        success_rate: count(Outcome::Surrounded) as f64 / n,
        breach_rate: count(Outcome::Breach) as f64 / n,
        timeout_rate: count(Outcome::Timeout) as f64 / n,
        median_surround_time_s: median(times),
        mean_return: reports.iter().map(|r| r.episode_return).sum::<f64>() / n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(vec![]), None);
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), Some(2.5));
    }
}
