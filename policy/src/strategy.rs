//! The learned policy as a `herding::DefenderStrategy`: each defender encodes its own
//! state from the shared observation and its own estimate θ_i (SPEC.md §8, §9), runs
//! the actor, and scales the output to a formation rate. Decisions are pure
//! functions of the inputs: every defender can run its own copy.

use herding::formation::transfer::policy_swarm_radius;
use herding::formation::{Formation, FormationRate};
use herding::math::Vec2;
use herding::world::{DefenderStrategy, MissionContext, Observation};

use crate::action_map::{ACTION_COMPONENTS, ActionMap};
use crate::checkpoint::{Checkpoint, CheckpointError};
use crate::inference::ActorInference;
use crate::network::NetworkShape;
use crate::normalise::FeatureBounds;
use crate::state_encoding::{STATE_FEATURES, StateBounds, StateEncoder, StateInputs};

/// A trained actor deciding the formation rate.
#[derive(Clone, Debug)]
pub struct PolicyStrategy {
    actor: ActorInference,
    encoder: StateEncoder,
    actions: ActionMap,
    /// The action scale came from the checkpoint; the mission's box does not replace it.
    trained_scale: bool,
    context: Option<MissionContext>,
}

impl PolicyStrategy {
    /// A strategy from an actor and the state encoding it was trained with. The action
    /// box is taken from the mission at [`DefenderStrategy::reset`].
    pub fn new(actor: ActorInference, encoder: StateEncoder) -> Self {
        Self { actor, encoder, actions: ActionMap::default(), trained_scale: false, context: None }
    }

    /// The same actor with the velocity features replaced by the fixed "without velocity
    /// observation" values (an input ablation of a policy trained with them).
    pub fn without_velocity_observation(mut self) -> Self {
        self.encoder.velocity_observation = false;
        self
    }

    /// A strategy from a loaded checkpoint: the shape must be 12-·-·-5; the stored state
    /// bounds, velocity flag and action scale are used (the World still clips to its box).
    pub fn from_checkpoint(checkpoint: &Checkpoint) -> Result<Self, CheckpointError> {
        let meta = &checkpoint.metadata;
        let needed = NetworkShape { hidden: meta.network.hidden, ..NetworkShape::default() };
        meta.require_shape(&checkpoint.dir, needed)?;
        let features: [FeatureBounds; STATE_FEATURES] =
            meta.state_bounds.clone().try_into().map_err(|v: Vec<FeatureBounds>| CheckpointError::Mismatch {
                path: checkpoint.dir.clone(),
                field: "number of state bounds".into(),
                expected: STATE_FEATURES.to_string(),
                found: v.len().to_string(),
            })?;
        let encoder =
            StateEncoder { bounds: StateBounds { features }, velocity_observation: meta.velocity_observation };
        let actions = ActionMap::from_scale(&meta.action_scale).ok_or_else(|| CheckpointError::Mismatch {
            path: checkpoint.dir.clone(),
            field: "action scale".into(),
            expected: "5 positive values with vx = vy".into(),
            found: format!("{:?}", meta.action_scale),
        })?;
        let mut strategy = Self::new(ActorInference::from_actor(&checkpoint.actor), encoder);
        strategy.actions = actions;
        strategy.trained_scale = true;
        Ok(strategy)
    }

    /// The state encoding in use.
    pub fn encoder(&self) -> &StateEncoder {
        &self.encoder
    }

    /// The state inputs of one defender (policy scale), or `None` before `reset`.
    pub fn state_inputs(&self, observation: &Observation, own: &Formation) -> Option<StateInputs> {
        let ctx = self.context.as_ref()?;
        let model = &ctx.model;
        let transfer = model.transfer_context(ctx.team_size);
        let swarm = &observation.swarm;
        Some(StateInputs {
            formation: *own,
            swarm_centre: swarm.centre,
            swarm_velocity: swarm.velocity,
            swarm_radius: policy_swarm_radius(swarm.radius, &transfer, &model.transfer),
            protected_centre: ctx.protected.centre,
            defender_velocity: mean_velocity(observation),
        })
    }

    /// The normalised action u in [-1, 1]^5 for a normalised state.
    pub fn normalised_action(&mut self, state: &[f32; STATE_FEATURES]) -> [f32; ACTION_COMPONENTS] {
        let a = self.actor.act(state);
        std::array::from_fn(|k| a.get(k).copied().unwrap_or(0.0))
    }
}

/// The mean defender velocity (zero for an empty team).
fn mean_velocity(observation: &Observation) -> Vec2 {
    let n = observation.defenders.len();
    if n == 0 {
        return Vec2::zeros();
    }
    observation.defenders.iter().map(|d| d.velocity).sum::<Vec2>() / n as f64
}

impl DefenderStrategy for PolicyStrategy {
    fn reset(&mut self, context: &MissionContext) {
        if !self.trained_scale {
            self.actions = ActionMap::new(context.model.action_bounds);
        }
        self.context = Some(context.clone());
    }

    /// The actor's rate; before `reset` (no mission) it is zero.
    fn decide(&mut self, _defender: usize, observation: &Observation, own: &Formation) -> FormationRate {
        let Some(inputs) = self.state_inputs(observation, own) else {
            return FormationRate::default();
        };
        let state = self.encoder.encode_f32(&inputs);
        let u = self.normalised_action(&state);
        self.actions.to_rate(&u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::{Actor, ComputeBackend};
    use herding::dynamics::{Limits, Robot};
    use herding::geometry::Disk;
    use herding::math::vec2;
    use herding::params::ModelParams;
    use herding::sensing::SwarmEstimate;
    use herding::world::Phase;

    fn context() -> MissionContext {
        MissionContext {
            team_size: 8,
            protected: Disk { centre: vec2(0.0, 0.0), radius: 5.0 },
            safe: Disk { centre: vec2(60.0, 0.0), radius: 10.0 },
            obstacles: Vec::new(),
            model: ModelParams::default(),
            defender_limits: Limits { v_max: 2.0, u_max: 15.0 },
            attacker_limits: Limits { v_max: 2.5, u_max: 20.0 },
        }
    }

    fn observation() -> Observation {
        let attacker = |x: f64, y: f64| Robot { position: vec2(x, y), velocity: vec2(-1.0, 0.5) };
        Observation {
            step: 3,
            defenders: (0..8).map(|i| Robot { position: vec2(8.0, i as f64), velocity: vec2(0.5, -0.25) }).collect(),
            swarm: SwarmEstimate {
                attackers: vec![attacker(18.0, 1.0), attacker(20.0, -1.0)],
                centre: vec2(19.0, 0.0),
                velocity: vec2(-1.0, 0.5),
                radius: 1.4,
            },
            surrounded: false,
            phase: Phase::Defending,
        }
    }

    fn own() -> Formation {
        Formation { centroid: vec2(8.0, 3.5), heading: 0.2, chord: 2.5, opening: 3.0 }
    }

    #[test]
    fn decides_what_the_actor_says_on_the_encoded_state() {
        let actor = Actor::new(NetworkShape::default(), 5, &ComputeBackend::default().device());
        let mut strategy = PolicyStrategy::new(ActorInference::from_actor(&actor), StateEncoder::default());
        assert_eq!(strategy.decide(0, &observation(), &own()), FormationRate::default(), "no mission yet");
        strategy.reset(&context());
        let inputs = strategy.state_inputs(&observation(), &own()).unwrap();
        assert_eq!(inputs.swarm_radius, 1.4, "N = N_π: no transfer of r_att");
        assert!((inputs.defender_velocity - vec2(0.5, -0.25)).norm() < 1e-12);
        let state = StateEncoder::default().encode_f32(&inputs);
        let u = ActorInference::from_actor(&actor).act(&state).to_vec();
        let expected = ActionMap::default().to_rate(&u);
        assert_eq!(strategy.decide(2, &observation(), &own()), expected);
    }

    #[test]
    fn from_checkpoint_uses_stored_encoding_and_action_scale() {
        use crate::checkpoint::{CHECKPOINT_FORMAT_VERSION, CheckpointMetadata, load_checkpoint, save_checkpoint};
        use crate::learner::Algorithm;
        use crate::reward::RewardVariant;
        let dir = std::env::temp_dir().join(format!("herding-policy-{}-strategy", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let actor = Actor::new(NetworkShape::default(), 5, &ComputeBackend::default().device());
        let mut metadata = CheckpointMetadata {
            format_version: CHECKPOINT_FORMAT_VERSION,
            network: NetworkShape::default(),
            state_bounds: StateBounds::default().features.to_vec(),
            action_scale: vec![1.0, 1.0, 0.1, 0.2, 0.3],
            team_size: 8,
            reward_variant: RewardVariant::StateDependent,
            algorithm: Algorithm::Ddpg,
            seed: 1,
            command_line: String::new(),
            git_revision: String::new(),
            episodes: 0,
            velocity_observation: false,
            notes: String::new(),
        };
        save_checkpoint(&dir, &metadata, &actor, None).unwrap();
        let mut strategy =
            PolicyStrategy::from_checkpoint(&load_checkpoint(&dir, ComputeBackend::default()).unwrap()).unwrap();
        assert!(!strategy.encoder().velocity_observation);
        strategy.reset(&context());
        let inputs = strategy.state_inputs(&observation(), &own()).unwrap();
        let encoder = StateEncoder { velocity_observation: false, ..StateEncoder::default() };
        let u = ActorInference::from_actor(&actor).act(&encoder.encode_f32(&inputs)).to_vec();
        let expected = ActionMap::from_scale(&metadata.action_scale).unwrap().to_rate(&u);
        assert_eq!(strategy.decide(0, &observation(), &own()), expected);
        // A 9-feature checkpoint cannot drive herding.
        metadata.network.state_dim = 9;
        metadata.state_bounds.truncate(9);
        let small = Actor::new(metadata.network, 1, &ComputeBackend::default().device());
        save_checkpoint(&dir, &metadata, &small, None).unwrap();
        let loaded = load_checkpoint(&dir, ComputeBackend::default()).unwrap();
        assert!(matches!(PolicyStrategy::from_checkpoint(&loaded), Err(CheckpointError::Mismatch { .. })));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
