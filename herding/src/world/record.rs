//! What one step and one mission leave behind: the per-step record (trajectory and
//! metrics of SPEC.md §6) and the mission summary.

use serde::{Deserialize, Serialize};

use crate::formation::{Formation, FormationRate};
use crate::math::{Real, Vec2};
use crate::metrics::{
    consensus_error, distance_to_protected, distance_to_safe, mean_formation, min_pairwise_distance, tracking_error,
};
use crate::non_escape::{NonEscapeInputs, non_escape_angle};
use crate::sensing::SwarmEstimate;

use super::phase::Phase;
use super::stages::{Observation, PlantReport, TrueOutcome, deployment_of};
use super::{Outcome, World};

/// The state and metrics after one step.
#[derive(Clone, Debug, PartialEq)]
pub struct StepRecord {
    /// Steps taken (1 after the first step).
    pub step: u32,
    pub phase: Phase,
    pub defenders: Vec<Vec2>,
    pub attackers: Vec<Vec2>,
    /// The estimates the defenders decided from (this step's observation).
    pub estimated_attackers: Vec<Vec2>,
    /// θ_i(k+1) per defender.
    pub estimates: Vec<Formation>,
    /// a_i per defender (as clipped and executed).
    pub rates: Vec<FormationRate>,
    /// p_i*(k+1) per defender.
    pub slots: Vec<Vec2>,
    pub strings: Vec<bool>,
    pub true_swarm_centre: Vec2,
    pub true_swarm_radius: Real,
    pub estimated_swarm: SwarmEstimate,
    /// φ_nea of the true state and the mean θ (rad).
    pub non_escape_angle: Real,
    /// D_P, m.
    pub distance_to_protected: Real,
    /// D_S, m.
    pub distance_to_safe: Real,
    /// D_σ per parameter (x, y, φ, ζ, β).
    pub consensus_error: [Real; 5],
    pub min_defender_distance: Real,
    pub tracking_error: Real,
    pub surrounded_flag: bool,
    pub surrounded: bool,
    pub breach: bool,
    pub barrier_crossings: u32,
}

impl StepRecord {
    /// Measures the world right after its plant moved.
    pub(super) fn measure(
        world: &World,
        observation: &Observation,
        rates: &[FormationRate],
        slots: &[Vec2],
        report: &PlantReport,
        truth: &TrueOutcome,
    ) -> Self {
        let ctx = &world.context;
        let defenders = world.defender_positions();
        let attackers = world.attacker_positions();
        let true_swarm = world.true_swarm();
        let estimates = world.estimates();
        let mean = mean_formation(&estimates);
        let deployment = if ctx.team_size >= 3 {
            deployment_of(&mean, true_swarm.radius, None, ctx.team_size, &ctx.model)
        } else {
            crate::formation::Deployment::default()
        };
        // A team too small to form an arc blocks nothing.
        let nea = if ctx.team_size < 3 {
            0.0
        } else {
            non_escape_angle(&NonEscapeInputs {
                swarm_centre: true_swarm.centre,
                swarm_radius: true_swarm.radius,
                defenders: &defenders,
                deployment: &crate::formation::slots::realised(&deployment, ctx.team_size, ctx.model.slot_spacing),
                barrier_threshold: ctx.model.barrier_threshold,
            })
        };
        Self {
            step: world.step,
            phase: observation.phase,
            distance_to_protected: distance_to_protected(&attackers, &ctx.protected),
            distance_to_safe: distance_to_safe(true_swarm.centre, &ctx.safe),
            consensus_error: consensus_error(&estimates),
            min_defender_distance: min_pairwise_distance(&defenders),
            tracking_error: tracking_error(&defenders, slots),
            estimated_attackers: observation.swarm.attackers.iter().map(|a| a.position).collect(),
            estimates,
            rates: rates.to_vec(),
            slots: slots.to_vec(),
            strings: report.strings.present.clone(),
            true_swarm_centre: true_swarm.centre,
            true_swarm_radius: true_swarm.radius,
            estimated_swarm: observation.swarm.clone(),
            non_escape_angle: nea,
            surrounded_flag: observation.surrounded,
            surrounded: truth.surrounded,
            breach: truth.breach,
            barrier_crossings: report.barrier_crossings,
            defenders,
            attackers,
        }
    }
}

/// The summary of one mission (the fields of `summary.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissionSummary {
    /// "delivered", "breach", "timeout" or "surrounded"; "running" while unfinished.
    pub outcome: String,
    pub steps: u32,
    pub defending_steps: u32,
    /// First step with the true state surrounded, if any.
    pub first_surround_step: Option<u32>,
    pub reopen_count: u32,
    pub min_defender_distance: Real,
    pub barrier_crossings: u32,
    pub obstacle_penetrations: u32,
    /// Fraction of steps with a connected communication graph.
    pub connected_fraction: Real,
    pub defenders: usize,
    pub attackers: usize,
}

impl MissionSummary {
    pub(super) fn of(world: &World) -> Self {
        Self {
            outcome: world.outcome.map(Outcome::name).unwrap_or("running").to_string(),
            steps: world.step,
            defending_steps: world.tracker().defending_steps,
            first_surround_step: world.first_surround_step,
            reopen_count: world.tracker().reopen_count,
            min_defender_distance: world.totals.min_defender_distance,
            barrier_crossings: world.totals.barrier_crossings,
            obstacle_penetrations: world.totals.obstacle_penetrations,
            connected_fraction: if world.step == 0 {
                1.0
            } else {
                world.totals.connected_steps as Real / world.step as Real
            },
            defenders: world.defenders.len(),
            attackers: world.attackers.len(),
        }
    }
}
