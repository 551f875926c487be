//! The learned policy as a `herding::DefenderStrategy`: each defender encodes its own
//! state from the shared observation and its own estimate θ_i (SPEC.md §8, §9), runs
//! the actor, and scales the output to a formation rate. Decisions are pure
//! functions of the inputs: every defender can run its own copy (a defender process
//! infers its one state), and the in-process World infers the whole team's N states in
//! one batch ([`DefenderStrategy::decide_team`]), with the same result to the last bit.

use herding::formation::transfer::policy_swarm_radius;
use herding::formation::{Formation, FormationRate, distinct_estimates};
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
    /// N_π of the checkpoint's metadata (None for an actor built in code).
    trained_team_size: Option<usize>,
    context: Option<MissionContext>,
    /// Another policy that decides instead for teams from a size on (the shipped pair).
    larger_teams: Option<Box<LargerTeams>>,
}

/// The policy a [`PolicyStrategy`] hands larger teams to: from `from_team_size` defenders
/// on, `policy` decides.
#[derive(Clone, Debug)]
struct LargerTeams {
    from_team_size: usize,
    policy: PolicyStrategy,
}

impl PolicyStrategy {
    /// A strategy from an actor and the state encoding it was trained with. The action
    /// box is taken from the mission at [`DefenderStrategy::reset`].
    pub fn new(actor: ActorInference, encoder: StateEncoder) -> Self {
        Self {
            actor,
            encoder,
            actions: ActionMap::default(),
            trained_scale: false,
            trained_team_size: None,
            context: None,
            larger_teams: None,
        }
    }

    /// This policy for teams of fewer than `from_team_size` defenders, and `larger` for
    /// teams of that size or more: each mission's [`DefenderStrategy::reset`] picks one by
    /// the mission's team size (the shipped pair: `models/policy` below
    /// [`crate::checkpoint::LARGE_TEAM_SIZE`], `models/policy-scale` from it on).
    pub fn with_larger_teams(mut self, from_team_size: usize, larger: PolicyStrategy) -> Self {
        let larger = PolicyStrategy { larger_teams: None, ..larger };
        self.larger_teams = Some(Box::new(LargerTeams { from_team_size, policy: larger }));
        self
    }

    /// The policy that decides for a team of `team_size`: this one, or the one for larger
    /// teams ([`Self::with_larger_teams`]).
    pub fn for_team_size(&self, team_size: usize) -> &PolicyStrategy {
        match &self.larger_teams {
            Some(larger) if team_size >= larger.from_team_size => &larger.policy,
            _ => self,
        }
    }

    /// The team size from which a policy for larger teams decides, if there is one.
    pub fn larger_teams_from(&self) -> Option<usize> {
        self.larger_teams.as_ref().map(|l| l.from_team_size)
    }

    /// The policy that decides for the mission of the last reset ([`Self::for_team_size`]);
    /// this one before any reset.
    fn deciding(&self) -> &PolicyStrategy {
        match &self.context {
            Some(context) => self.for_team_size(context.team_size),
            None => self,
        }
    }

    /// This actor's rate for one estimate θ_i, zero before `reset`.
    fn rate(&self, observation: &Observation, own: &Formation) -> FormationRate {
        match self.encoded_state(observation, own) {
            Some(state) => self.actions.to_rate(&self.normalised_action(&state)),
            None => FormationRate::default(),
        }
    }

    /// This actor's rates for every defender's estimate, in one forward pass (see
    /// [`DefenderStrategy::decide_team`]); zero before `reset`.
    fn team_rates(&self, observation: &Observation, own: &[Formation]) -> Vec<FormationRate> {
        let (distinct, index) = distinct_estimates(own);
        let states: Option<Vec<[f32; STATE_FEATURES]>> =
            distinct.iter().map(|theta| self.encoded_state(observation, theta)).collect();
        let Some(states) = states else { return vec![FormationRate::default(); own.len()] };
        let flat: Vec<f32> = states.concat();
        let rates: Vec<FormationRate> =
            self.normalised_actions(&flat).iter().map(|u| self.actions.to_rate(u)).collect();
        index.into_iter().map(|k| rates[k]).collect()
    }

    /// The same actor with the velocity features replaced by the fixed "without velocity
    /// observation" values (an input ablation of a policy trained with them).
    pub fn without_velocity_observation(mut self) -> Self {
        self.encoder.velocity_observation = false;
        if let Some(larger) = self.larger_teams.as_mut() {
            larger.policy.encoder.velocity_observation = false;
        }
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
        strategy.trained_team_size = Some(meta.team_size);
        Ok(strategy)
    }

    /// The team size the checkpoint says it was trained on (N_π), if it came from one.
    pub fn trained_team_size(&self) -> Option<usize> {
        self.trained_team_size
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

    /// The normalised state of one defender, or `None` before `reset`.
    pub fn encoded_state(&self, observation: &Observation, own: &Formation) -> Option<[f32; STATE_FEATURES]> {
        self.state_inputs(observation, own).map(|inputs| self.encoder.encode_f32(&inputs))
    }

    /// The normalised action u in [-1, 1]^5 for a normalised state.
    pub fn normalised_action(&self, state: &[f32; STATE_FEATURES]) -> [f32; ACTION_COMPONENTS] {
        first_action(&self.actor.act(state))
    }

    /// The normalised actions of many normalised states (row-major), in one forward pass.
    pub fn normalised_actions(&self, states: &[f32]) -> Vec<[f32; ACTION_COMPONENTS]> {
        self.actor.act_batch(states).chunks_exact(ACTION_COMPONENTS).map(first_action).collect()
    }

    /// The actor.
    pub fn actor(&self) -> &ActorInference {
        &self.actor
    }

    /// The same strategy with another actor (the same encoding and action scale), for
    /// every team size: a policy for larger teams is dropped.
    pub fn with_actor(mut self, actor: ActorInference) -> Self {
        self.actor = actor;
        self.larger_teams = None;
        self
    }
}

/// The first [`ACTION_COMPONENTS`] values of an actor output.
fn first_action(values: &[f32]) -> [f32; ACTION_COMPONENTS] {
    std::array::from_fn(|k| values.get(k).copied().unwrap_or(0.0))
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
        if let Some(larger) = self.larger_teams.as_mut() {
            larger.policy.reset(context);
        }
    }

    /// The actor's rate (of the policy for larger teams, when this mission is one); before
    /// `reset` (no mission) it is zero. It does not depend on which defender asks.
    fn decide(&mut self, _defender: usize, observation: &Observation, own: &Formation) -> FormationRate {
        self.deciding().rate(observation, own)
    }

    /// Every defender's rate from one forward pass over the team's states. The state is a
    /// pure function of the shared observation and θ_i, so defenders that hold the same θ
    /// (to the last bit) share one row of the pass; a row's action does not depend on the
    /// other rows ([`crate::inference`]), so the rates are those of the full batch.
    fn decide_team(&mut self, observation: &Observation, own: &[Formation]) -> Vec<FormationRate> {
        self.deciding().team_rates(observation, own)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::{Actor, ComputeBackend};
    use burn::module::Param;
    use burn::nn::Linear;
    use burn::prelude::TensorData;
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
            plant: herding::plant::PlantModel::DoubleIntegrator,
            chain_start: 0,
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

    fn own(chord: f64) -> Formation {
        Formation { centroid: vec2(8.0, 3.5), heading: 0.2, chord, opening: 3.0 }
    }

    fn layer(weight: Vec<f32>, bias: Vec<f32>, d_in: usize, d_out: usize) -> Linear {
        let device = ComputeBackend::default().device();
        Linear {
            weight: Param::from_data(TensorData::new(weight, [d_in, d_out]), &device),
            bias: Some(Param::from_data(TensorData::new(bias, [d_out]), &device)),
        }
    }

    /// An actor 12-2-2-5 whose first output is tanh(max(s_0, 0)) (s_0: the normalised ζ),
    /// whose fourth is tanh(0.5) whatever the state, and whose others are 0.
    fn chord_reading_actor() -> Actor {
        let mut w1 = vec![0.0; 12 * 2];
        w1[0] = 1.0; // s_0 -> hidden unit 0
        let w2 = vec![1.0, 0.0, 0.0, 0.0]; // unit 0 -> unit 0
        let mut w3 = vec![0.0; 2 * 5];
        w3[0] = 1.0; // unit 0 -> output 0
        let b3 = vec![0.0, 0.0, 0.0, 0.5, 0.0];
        Actor::from_layers(layer(w1, vec![0.0; 2], 12, 2), layer(w2, vec![0.0; 2], 2, 2), layer(w3, b3, 2, 5))
    }

    #[test]
    fn the_rate_is_the_scaled_actor_output_on_the_defenders_own_estimate() {
        let actor = ActorInference::from_actor(&chord_reading_actor());
        let mut strategy = PolicyStrategy::new(actor, StateEncoder::default());
        assert_eq!(strategy.decide(0, &observation(), &own(2.5)), FormationRate::default(), "no mission yet");
        strategy.reset(&context());
        // ζ = 2.5 m normalises to 2 (2.5 − 0.8)/(3.0 − 0.8) − 1 = 6/11 on [0.8, 3.0].
        let rate = strategy.decide(2, &observation(), &own(2.5));
        let expected_vx = 1.5 * (6.0_f64 / 11.0).tanh();
        assert!((rate.centroid_velocity.x - expected_vx).abs() < 1e-6, "{rate:?}");
        assert_eq!(rate.centroid_velocity.y, 0.0);
        assert!((rate.chord_rate - 0.4 * 0.5_f64.tanh()).abs() < 1e-6, "{rate:?}");
        assert_eq!((rate.heading_rate, rate.opening_rate), (0.0, 0.0));
        // Below the middle of the ζ range the ReLU cuts the first output to 0.
        assert_eq!(strategy.decide(2, &observation(), &own(1.0)).centroid_velocity.x, 0.0);
    }

    #[test]
    fn the_team_batch_decides_what_each_defender_decides_alone() {
        let actor =
            ActorInference::from_actor(&Actor::new(NetworkShape::default(), 5, &ComputeBackend::default().device()));
        let mut strategy = PolicyStrategy::new(actor, StateEncoder::default());
        strategy.reset(&context());
        // Distinct estimates, then some held by several defenders (one row each in the pass),
        // one of them as -0 where another holds +0.
        let mut thetas: Vec<Formation> =
            (0..8).map(|i| Formation { heading: 0.1 * i as f64, ..own(1.0 + 0.2 * i as f64) }).collect();
        thetas.extend([thetas[3], thetas[0], thetas[3], Formation { heading: -0.0, ..thetas[0] }]);
        let team = strategy.decide_team(&observation(), &thetas);
        for (i, theta) in thetas.iter().enumerate() {
            assert_eq!(team[i], strategy.decide(i, &observation(), theta), "defender {i}");
        }
        assert_ne!(team[0], team[7], "different estimates, different rates");
        assert_eq!(team[8], team[3], "the same estimate, the same rate");
    }

    #[test]
    fn a_policy_for_larger_teams_decides_for_the_missions_of_that_size_only() {
        let device = ComputeBackend::default().device();
        let small = PolicyStrategy::new(
            ActorInference::from_actor(&Actor::new(NetworkShape::default(), 5, &device)),
            StateEncoder::default(),
        );
        let large = PolicyStrategy::new(
            ActorInference::from_actor(&Actor::new(NetworkShape::default(), 6, &device)),
            StateEncoder::default(),
        );
        let mut pair = small.clone().with_larger_teams(10, large.clone());
        let thetas: Vec<Formation> = (0..8).map(|i| own(1.0 + 0.2 * i as f64)).collect();
        let alone = |mut strategy: PolicyStrategy, team_size: usize| {
            strategy.reset(&MissionContext { team_size, ..context() });
            (strategy.decide(3, &observation(), &thetas[3]), strategy.decide_team(&observation(), &thetas))
        };
        for (team_size, expected) in
            [(9, alone(small.clone(), 9)), (10, alone(large.clone(), 10)), (8, alone(small, 8))]
        {
            pair.reset(&MissionContext { team_size, ..context() });
            let decided = (pair.decide(3, &observation(), &thetas[3]), pair.decide_team(&observation(), &thetas));
            assert_eq!(decided, expected, "a team of {team_size}");
        }
        assert_ne!(alone(large, 12).0, alone(pair.clone(), 8).0, "the two actors differ");
        assert!(std::ptr::eq(pair.for_team_size(8), &pair));
        assert!(
            pair.with_actor(ActorInference::from_actor(&Actor::new(NetworkShape::default(), 7, &device)))
                .larger_teams_from()
                .is_none()
        );
    }

    #[test]
    fn from_checkpoint_uses_stored_encoding_and_action_scale() {
        use crate::checkpoint::{CHECKPOINT_FORMAT_VERSION, CheckpointMetadata, load_checkpoint, save_checkpoint};
        use crate::learner::Algorithm;
        use crate::reward::RewardVariant;
        let dir = std::env::temp_dir().join(format!("herding-policy-{}-strategy", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut metadata = CheckpointMetadata {
            format_version: CHECKPOINT_FORMAT_VERSION,
            network: NetworkShape { state_dim: 12, action_dim: 5, hidden: 2 },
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
        save_checkpoint(&dir, &metadata, &chord_reading_actor(), None).unwrap();
        let mut strategy =
            PolicyStrategy::from_checkpoint(&load_checkpoint(&dir, ComputeBackend::default()).unwrap()).unwrap();
        assert!(!strategy.encoder().velocity_observation);
        strategy.reset(&context());
        let rate = strategy.decide(0, &observation(), &own(2.5));
        assert!((rate.centroid_velocity.x - (6.0_f64 / 11.0).tanh()).abs() < 1e-6, "vx scale 1.0: {rate:?}");
        assert!((rate.chord_rate - 0.2 * 0.5_f64.tanh()).abs() < 1e-6, "ζ̇ scale 0.2: {rate:?}");
        // A 9-feature checkpoint cannot drive herding.
        metadata.network = NetworkShape { state_dim: 9, action_dim: 1, hidden: 4 };
        metadata.state_bounds.truncate(9);
        metadata.action_scale.truncate(1);
        let small = Actor::new(metadata.network, 1, &ComputeBackend::default().device());
        save_checkpoint(&dir, &metadata, &small, None).unwrap();
        let loaded = load_checkpoint(&dir, ComputeBackend::default()).unwrap();
        assert!(matches!(PolicyStrategy::from_checkpoint(&loaded), Err(CheckpointError::Mismatch { .. })));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
