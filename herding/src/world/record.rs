//! What one step and one mission leave behind: the per-step record (trajectory and
//! metrics of SPEC.md §6), the mission's running totals and its summary.
//!
//! The in-process [`World`](super::World) and the constellation's plant process measure
//! both the same way, from the same inputs, so that `trajectory.csv` and `summary.json`
//! of a simulation and of a run have one schema and, in lockstep, the same values.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use crate::attackers::AttackerParams;
use crate::connectivity::communication_graph_connected;
use crate::dynamics::Robot;
use crate::formation::{Deployment, Formation, FormationRate};
use crate::math::{Real, Vec2};
use crate::metrics::{
    consensus_error_about, distance_to_protected, distance_to_safe, mean_formation, min_pairwise_distance,
    tracking_error,
};
use crate::non_escape::{NonEscapeInputs, non_escape_angle};
use crate::sensing::SwarmEstimate;

use super::phase::Phase;
use super::stages::{MissionContext, Observation, PlantReport, TrueOutcome, deployment_of};

/// The state and metrics after one step.
#[derive(Clone, Debug, PartialEq)]
pub struct StepRecord {
    /// Steps taken (1 after the first step).
    pub step: u32,
    /// The team phase of this step's observation.
    pub phase: Phase,
    /// True defender positions after the step.
    pub defenders: Vec<Vec2>,
    /// True defender velocities after the step.
    pub defender_velocities: Vec<Vec2>,
    /// True attacker positions after the step.
    pub attackers: Vec<Vec2>,
    /// True attacker velocities after the step.
    pub attacker_velocities: Vec<Vec2>,
    /// The estimates the defenders decided from (this step's observation).
    pub estimated_attackers: Vec<Vec2>,
    /// θ_i(k+1) per defender.
    pub estimates: Vec<Formation>,
    /// a_i per defender (as clipped and executed).
    pub rates: Vec<FormationRate>,
    /// p_i*(k+1) per defender.
    pub slots: Vec<Vec2>,
    /// Which strings (i, i+1) and the closing (N, 1) exist after the defenders moved.
    pub strings: Vec<bool>,
    /// The true swarm centre (mean attacker position).
    pub true_swarm_centre: Vec2,
    /// The true swarm radius (largest distance of an attacker from the centre).
    pub true_swarm_radius: Real,
    /// The swarm as the navigation system estimated it.
    pub estimated_swarm: SwarmEstimate,
    /// φ_nea of the true state and the mean θ (rad).
    pub non_escape_angle: Real,
    /// D_P, m.
    pub distance_to_protected: Real,
    /// D_S, m.
    pub distance_to_safe: Real,
    /// D_σ per parameter (x, y, φ, ζ, β).
    pub consensus_error: [Real; 5],
    /// Smallest distance between two defenders, m.
    pub min_defender_distance: Real,
    /// Mean |p_i − p_i*| over the defenders, m.
    pub tracking_error: Real,
    /// The navigation system's "surrounded" flag (from the estimates).
    pub surrounded_flag: bool,
    /// Surrounded by the true state.
    pub surrounded: bool,
    /// An attacker inside the protected area.
    pub breach: bool,
    /// Attacker step segments that crossed a string this step.
    pub barrier_crossings: u32,
}

/// What a [`StepRecord`] is measured from: the state right after the plant moved and what
/// the defenders decided at that step.
#[derive(Clone, Copy, Debug)]
pub struct StepInputs<'a> {
    /// Steps taken (1 after the first step).
    pub step: u32,
    /// The observation the defenders decided from.
    pub observation: &'a Observation,
    /// True defenders after the step.
    pub defenders: &'a [Robot],
    /// True attackers after the step.
    pub attackers: &'a [Robot],
    /// θ_i(k+1).
    pub estimates: &'a [Formation],
    /// a_i as executed.
    pub rates: &'a [FormationRate],
    /// p_i*(k+1).
    pub slots: &'a [Vec2],
    /// The plant's report of the step.
    pub report: &'a PlantReport,
    /// The outcome check on the true state.
    pub truth: &'a TrueOutcome,
}

impl StepRecord {
    /// Measures the state right after a plant step (SPEC.md §6). φ_nea is taken for the
    /// true swarm and the deployment of the mean θ_i(k+1); a team too small to form an arc
    /// (N < 3) blocks nothing.
    pub fn measure(inputs: &StepInputs<'_>, ctx: &MissionContext) -> Self {
        let positions = |robots: &[Robot]| robots.iter().map(|r| r.position).collect::<Vec<Vec2>>();
        let velocities = |robots: &[Robot]| robots.iter().map(|r| r.velocity).collect::<Vec<Vec2>>();
        let defenders = positions(inputs.defenders);
        let attackers = positions(inputs.attackers);
        let true_swarm = SwarmEstimate::exact(inputs.attackers);
        let n = ctx.team_size;
        let mean = mean_formation(inputs.estimates);
        let nea = if n < 3 {
            0.0
        } else {
            let deployment: Deployment = deployment_of(&mean, true_swarm.radius, None, n, &ctx.model);
            // In chain order: its ends are the chain's first and last defenders.
            let chain: Cow<'_, [Vec2]> = match ctx.chain_start % n {
                0 => Cow::Borrowed(&defenders),
                first => Cow::Owned([&defenders[first..], &defenders[..first]].concat()),
            };
            non_escape_angle(&NonEscapeInputs {
                swarm_centre: true_swarm.centre,
                swarm_radius: true_swarm.radius,
                defenders: &chain,
                deployment: &crate::formation::slots::realised(&deployment, n, ctx.model.slot_spacing),
                barrier_threshold: ctx.model.barrier_threshold,
            })
        };
        let observation = inputs.observation;
        Self {
            step: inputs.step,
            phase: observation.phase,
            distance_to_protected: distance_to_protected(&attackers, &ctx.protected),
            distance_to_safe: distance_to_safe(true_swarm.centre, &ctx.safe),
            consensus_error: consensus_error_about(inputs.estimates, &mean),
            min_defender_distance: min_pairwise_distance(&defenders),
            tracking_error: tracking_error(&defenders, inputs.slots),
            estimated_attackers: observation.swarm.attackers.iter().map(|a| a.position).collect(),
            estimates: inputs.estimates.to_vec(),
            rates: inputs.rates.to_vec(),
            slots: inputs.slots.to_vec(),
            strings: inputs.report.strings.present.clone(),
            true_swarm_centre: true_swarm.centre,
            true_swarm_radius: true_swarm.radius,
            estimated_swarm: observation.swarm.clone(),
            non_escape_angle: nea,
            surrounded_flag: observation.surrounded,
            surrounded: inputs.truth.surrounded,
            breach: inputs.truth.breach,
            barrier_crossings: inputs.report.barrier_crossings,
            defender_velocities: velocities(inputs.defenders),
            attacker_velocities: velocities(inputs.attackers),
            defenders,
            attackers,
        }
    }
}

/// A mission's running totals (the safety metrics of SPEC.md §6 and the first surround),
/// kept step by step by the World and by the plant process alike.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionTally {
    /// Steps taken.
    pub steps: u32,
    /// First step at which the true state was surrounded.
    pub first_surround_step: Option<u32>,
    /// Attacker step segments that crossed a string, summed.
    pub barrier_crossings: u32,
    /// Robots found inside an obstacle after a step, summed over the steps.
    pub obstacle_penetrations: u32,
    /// Minimum inter-defender distance over the mission, m (∞ before the first step).
    pub min_defender_distance: Real,
    /// Steps on which the communication graph was connected.
    pub connected_steps: u32,
}

impl Default for MissionTally {
    fn default() -> Self {
        Self {
            steps: 0,
            first_surround_step: None,
            barrier_crossings: 0,
            obstacle_penetrations: 0,
            min_defender_distance: Real::INFINITY,
            connected_steps: 0,
        }
    }
}

impl MissionTally {
    /// Adds the step that `record` measured and `report` reported.
    pub fn add(&mut self, record: &StepRecord, report: &PlantReport, comm_radius: Real) {
        self.steps = record.step;
        if record.surrounded && self.first_surround_step.is_none() {
            self.first_surround_step = Some(record.step);
        }
        self.barrier_crossings += report.barrier_crossings;
        self.obstacle_penetrations += report.obstacle_penetrations;
        self.min_defender_distance = self.min_defender_distance.min(record.min_defender_distance);
        if communication_graph_connected(&record.defenders, comm_radius) {
            self.connected_steps += 1;
        }
    }

    /// The fraction of steps with a connected communication graph (1 before the first step).
    pub fn connected_fraction(&self) -> Real {
        if self.steps == 0 { 1.0 } else { Real::from(self.connected_steps) / Real::from(self.steps) }
    }
}

/// The summary of one mission: the mission part of `summary.json`, the same for a
/// simulation (`herd sim`) and a constellation run (`herd run`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissionSummary {
    /// "delivered", "breach", "timeout" or "surrounded"; a constellation run may also end
    /// "step-limit" or "stopped"; "running" while unfinished.
    pub outcome: String,
    /// Steps taken.
    pub steps: u32,
    /// Steps the team spent defending.
    pub defending_steps: u32,
    /// First step with the true state surrounded, if any.
    pub first_surround_step: Option<u32>,
    /// How often the team returned from guiding to defending.
    pub reopen_count: u32,
    /// Smallest inter-defender distance over the mission, m.
    pub min_defender_distance: Real,
    /// Barrier crossings over the mission.
    pub barrier_crossings: u32,
    /// Obstacle penetrations over the mission.
    pub obstacle_penetrations: u32,
    /// Fraction of steps with a connected communication graph.
    pub connected_fraction: Real,
    /// N.
    pub defenders: usize,
    /// M.
    pub attackers: usize,
    /// The attackers' hidden parameters of this mission (fixed or drawn), so that a failing
    /// mission can be studied: its seed reproduces it, these say what the swarm was.
    pub attacker_params: AttackerParams,
}

impl MissionSummary {
    /// The summary of a mission with `tally` so far, ended as `outcome`, whose team spent
    /// `defending_steps` defending and re-opened `reopen_count` times (the phase tracker's
    /// counts), with N `defenders` against M `attackers` of the hidden `attacker_params`.
    pub fn new(
        outcome: &str,
        tally: &MissionTally,
        defending_steps: u32,
        reopen_count: u32,
        defenders: usize,
        attackers: usize,
        attacker_params: AttackerParams,
    ) -> Self {
        Self {
            outcome: outcome.to_string(),
            steps: tally.steps,
            defending_steps,
            first_surround_step: tally.first_surround_step,
            reopen_count,
            min_defender_distance: tally.min_defender_distance,
            barrier_crossings: tally.barrier_crossings,
            obstacle_penetrations: tally.obstacle_penetrations,
            connected_fraction: tally.connected_fraction(),
            defenders,
            attackers,
            attacker_params,
        }
    }
}
