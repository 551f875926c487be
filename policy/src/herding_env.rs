//! The herding task as an [`Environment`] (SPEC.md §6–§9): one training episode is one
//! mission of the train scenario (or of one of its variants, drawn by the episode's seed:
//! [`HerdingEnv::with_variants`]), ended on the first true "surrounded"
//! (`WorldOptions::end_on_surround`), its teacher the scripted strategy or a trained policy
//! ([`Teacher`], [`Demonstrator`]).
//!
//! ```text
//! reset(seed): start from mission_rng(seed, START) (the seeds of `herd eval`), hidden
//!              parameters fixed for the first `fixed_hidden_episodes` episodes, then drawn;
//!              s_0 = defender 0's state on the observation the next step will see
//! step(a):     every defender i acts on its own θ_i: a_i = a when s_i = s_0, else
//!              project(π(s_i) + (a − π(s_0))) (one noise vector for the team; π of all
//!              the states in one batch);
//!              r = reward_terms(true post-step state, φ_nea of the StepRecord, θ_0)
//! terminal   = breach or surround; truncated = the World's time-out or the step cap
//! ```
//!
//! A scenario whose swarms come one after the other (`herding::world::sequential`,
//! pattern-seq) trains the decision the team makes once they merge: its episode is the
//! mission of its seed run by the teacher up to its first merge ([`HerdingEnv`]'s teacher
//! decides before it; a start that ends before a merge is drawn again from a derived
//! seed), then the merged swarm's World from there, ended on its surround like any other.
//!
//! The stored transition is defender 0's. The next state is read without disturbing the
//! mission: the sensing stage is cloned and asked for the next observation, which is
//! exactly the one the next `World::step` will make (same generator state).
//!
//! The teacher ([`Demonstrator::teacher_step`]) runs the same step with
//! `herding::scripted::ScriptedStrategy` (or a trained policy, [`HerdingEnv::set_teacher`])
//! for every defender, optionally perturbed by a team noise vector, and returns the clean
//! normalised label of defender 0.

use herding::Outcome;
use herding::formation::{Formation, FormationRate};
use herding::scenario::{HiddenSource, InitKind, InitialState, Scenario, SwarmArrival};
use herding::scripted::ScriptedStrategy;
use herding::world::sequential::SequentialWorld;
use herding::world::{
    DefenderStrategy, MissionContext, Observation, PerfectLinks, START_STREAM, World, WorldOptions, derived_seed,
    mission_rng,
};
use rand::Rng;

use crate::action_map::{ACTION_COMPONENTS, ActionMap};
use crate::demonstrations::{Demonstrator, TeacherStep};
use crate::environment::{Environment, StepOutcome};
use crate::inference::ActorInference;
use crate::network::{Actor, ComputeBackend, NetworkShape};
use crate::reward::{RewardInputs, RewardTerms, RewardVariant, StepEvent, reward_terms};
use crate::state_encoding::{STATE_FEATURES, StateEncoder};
use crate::strategy::PolicyStrategy;

/// Number of episodes with the fixed attacker set before they are drawn (SPEC.md §8).
pub const FIXED_HIDDEN_EPISODES: usize = 2000;
/// The generator stream of `mission_rng` that picks an episode's scenario variant (beside
/// the World's start, sensing and perturbation streams 0-2).
pub const VARIANT_STREAM: u64 = 7;
/// The training step cap (100 s; truncated, bootstrapped): shorter episodes, more starts.
pub const TRAINING_STEP_CAP: u32 = 1000;
/// A sequential scenario's start that ends before its first merge is drawn again, from a
/// seed derived from the episode's, at most this many times (then the episode is the
/// finished mission, over at its first step).
pub const MERGE_START_ATTEMPTS: u64 = 16;

/// What the defenders other than defender 0 execute on a learner step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TeamRule {
    /// project(π(s_i) + (a − π(s_0))) with π the team actor ([`HerdingEnv::set_team_actor`]):
    /// each defender adds the learner's deviation to its own policy action (`herd train`).
    #[default]
    PolicyOffset,
    /// Every defender executes the learner's action a on its own estimate θ_i (no team actor:
    /// the centralised view a Gymnasium agent has).
    SameAction,
}

/// How the episodes of a [`HerdingEnv`] are drawn and scored.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HerdingEnvConfig {
    /// Front, behind or mixed starts (`None`: the scenario's).
    pub init: Option<InitKind>,
    /// The reward form.
    pub reward: RewardVariant,
    /// Episodes (counted by this environment) with the fixed attacker set; drawn after.
    pub fixed_hidden_episodes: usize,
    /// Steps after which an episode is truncated (the World's own time-out also truncates).
    pub step_cap: u32,
    /// World options; `end_on_surround` is forced on.
    pub options: WorldOptions,
    /// Whether the state observes the swarm's relative velocity (false: the "without
    /// velocity observation" ablation of SPEC.md §8, trained so).
    pub velocity_observation: bool,
    /// What the other defenders execute on a learner step.
    pub team: TeamRule,
}

impl Default for HerdingEnvConfig {
    fn default() -> Self {
        Self {
            init: None,
            reward: RewardVariant::StateDependent,
            fixed_hidden_episodes: FIXED_HIDDEN_EPISODES,
            step_cap: TRAINING_STEP_CAP,
            options: WorldOptions { end_on_surround: true, ..WorldOptions::default() },
            velocity_observation: true,
            team: TeamRule::PolicyOffset,
        }
    }
}

/// What one herding step reports besides the reward.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HerdingStepInfo {
    /// The mission's outcome, once it ended (surrounded, breach or timeout).
    pub outcome: Option<Outcome>,
    /// The reward terms (unscaled).
    pub terms: RewardTerms,
    /// Steps taken in this episode.
    pub step: u32,
    /// Whether the episode started in front of or behind the protected area.
    pub start: InitKind,
    /// Whether the hidden attacker parameters were drawn (false: the fixed set).
    pub hidden_drawn: bool,
}

impl HerdingStepInfo {
    /// The episode ended with every attacker surrounded (the training success).
    pub fn surrounded(&self) -> bool {
        self.outcome == Some(Outcome::Surrounded)
    }
}

/// How the team decides inside one `World::step`.
enum TeamMode {
    /// The learner's action for s_0; other states through the team actor plus the same offset.
    Learner { state0: [f32; STATE_FEATURES], action0: [f32; ACTION_COMPONENTS] },
    /// Each defender i executes its own normalised action `actions[i]`, projected (the
    /// multi-agent view: [`HerdingEnv::step_defenders`]).
    PerDefender { actions: Vec<[f32; ACTION_COMPONENTS]> },
    /// The teacher, each action perturbed by `noise`; defender 0's pair is recorded.
    Teacher {
        noise: [f32; ACTION_COMPONENTS],
        record: Option<([f32; STATE_FEATURES], [f32; ACTION_COMPONENTS], [f32; ACTION_COMPONENTS])>,
    },
}

/// Who demonstrates (the labels of behaviour cloning and of the TD3+BC term).
pub enum Teacher {
    /// The hand-written formation script (`herding::scripted`), the default.
    Scripted(Box<ScriptedStrategy>),
    /// A trained policy, e.g. the shipped one when it is fine-tuned on another plant or
    /// noise: the cloning term then keeps the learner near what it started from.
    Policy(Box<PolicyStrategy>),
}

impl Teacher {
    fn strategy(&mut self) -> &mut dyn DefenderStrategy {
        match self {
            Teacher::Scripted(script) => script.as_mut(),
            Teacher::Policy(policy) => policy.as_mut(),
        }
    }
}

/// The `DefenderStrategy` the World calls for each defender during a herding step.
struct TeamDecider {
    /// The team actor with the state encoding (its `state_inputs` gives each s_i).
    policy: PolicyStrategy,
    encoder: StateEncoder,
    actions: ActionMap,
    teacher: Teacher,
    mode: TeamMode,
    rule: TeamRule,
}

impl TeamDecider {
    fn state_of(&self, observation: &Observation, own: &Formation) -> [f32; STATE_FEATURES] {
        self.policy.encoded_state(observation, own).unwrap_or([0.0; STATE_FEATURES])
    }

    /// The learner's rates: defender i executes project(π(s_i) + (a_0 − π(s_0))), exactly a_0
    /// where s_i = s_0; π of all the states (and of s_0) in one forward pass.
    fn learner_rates(
        &self,
        states: &[[f32; STATE_FEATURES]],
        state0: &[f32; STATE_FEATURES],
        action0: &[f32; ACTION_COMPONENTS],
    ) -> Vec<FormationRate> {
        if self.rule == TeamRule::SameAction {
            return vec![self.actions.to_rate(action0.as_slice()); states.len()];
        }
        let mut batch: Vec<f32> = states.concat();
        batch.extend_from_slice(state0);
        let actions = self.policy.normalised_actions(&batch);
        let (own_actions, reference) = actions.split_at(states.len());
        states
            .iter()
            .zip(own_actions)
            .map(|(state, own)| {
                if state == state0 {
                    return self.actions.to_rate(action0.as_slice());
                }
                let mut u: [f32; ACTION_COMPONENTS] = std::array::from_fn(|k| own[k] + (action0[k] - reference[0][k]));
                self.actions.project(&mut u);
                self.actions.to_rate(&u)
            })
            .collect()
    }
}

impl DefenderStrategy for TeamDecider {
    /// The action map stays the scenario's ([`HerdingEnv`] sets it with each start).
    fn reset(&mut self, context: &MissionContext) {
        self.policy.reset(context);
        self.teacher.strategy().reset(context);
    }

    fn decide(&mut self, defender: usize, observation: &Observation, own: &Formation) -> FormationRate {
        if let TeamMode::PerDefender { actions } = &self.mode {
            let mut u = actions.get(defender).copied().unwrap_or([0.0; ACTION_COMPONENTS]);
            self.actions.project(&mut u);
            return self.actions.to_rate(&u);
        }
        let state = self.state_of(observation, own);
        match &mut self.mode {
            TeamMode::Learner { state0, action0 } => {
                let (state0, action0) = (*state0, *action0);
                self.learner_rates(&[state], &state0, &action0)[0]
            }
            TeamMode::Teacher { noise, record } => {
                let clean = self.actions.to_normalised(&self.teacher.strategy().decide(defender, observation, own));
                let mut executed: [f32; ACTION_COMPONENTS] = std::array::from_fn(|k| clean[k] + noise[k]);
                self.actions.project(&mut executed);
                if defender == 0 {
                    *record = Some((state, clean, executed));
                }
                self.actions.to_rate(&executed)
            }
            TeamMode::PerDefender { .. } => unreachable!("answered above"),
        }
    }

    fn decide_team(&mut self, observation: &Observation, own: &[Formation]) -> Vec<FormationRate> {
        match &self.mode {
            TeamMode::Learner { state0, action0 } => {
                let (state0, action0) = (*state0, *action0);
                let states: Vec<[f32; STATE_FEATURES]> =
                    own.iter().map(|theta| self.state_of(observation, theta)).collect();
                self.learner_rates(&states, &state0, &action0)
            }
            TeamMode::Teacher { .. } | TeamMode::PerDefender { .. } => {
                own.iter().enumerate().map(|(i, theta)| self.decide(i, observation, theta)).collect()
            }
        }
    }
}

/// The herding training task (see the module documentation).
pub struct HerdingEnv {
    /// The scenario of the running episode: one of `variants`.
    scenario: Scenario,
    /// The scenarios episodes are drawn from, by seed (one: always the same).
    variants: Vec<Scenario>,
    config: HerdingEnvConfig,
    team: TeamDecider,
    world: Option<World>,
    state: [f32; STATE_FEATURES],
    episodes_started: usize,
    start: InitKind,
    hidden_drawn: bool,
    initial: Option<InitialState>,
    /// The World's step when the episode began (past 0 where it began at a merge).
    first_step: u32,
}

/// What one multi-agent step ([`HerdingEnv::step_defenders`]) returns: one state and one
/// reward per defender, the episode flags shared by the team.
#[derive(Clone, Debug, PartialEq)]
pub struct TeamStepOutcome {
    /// s'_i per defender (its own estimate θ_i on the next observation).
    pub states: Vec<[f32; STATE_FEATURES]>,
    /// r_i per defender: the reward of SPEC.md §7 scored with θ_i (unscaled).
    pub rewards: Vec<f64>,
    /// Breach or surround (or delivery) ended the episode.
    pub terminal: bool,
    /// The World's time-out or the step cap cut the episode.
    pub truncated: bool,
    /// Defender 0's facts of the step.
    pub info: HerdingStepInfo,
}

impl HerdingEnv {
    /// An environment on `scenario` (normally the builtin `train`), with the default
    /// state encoding and a team actor of zeros until [`set_team_actor`](Self::set_team_actor).
    pub fn new(scenario: Scenario, config: HerdingEnvConfig) -> Self {
        let encoder = StateEncoder { velocity_observation: config.velocity_observation, ..StateEncoder::default() };
        let actor = Actor::new(NetworkShape::default(), 0, &ComputeBackend::default().device());
        let config = HerdingEnvConfig { options: WorldOptions { end_on_surround: true, ..config.options }, ..config };
        Self {
            team: TeamDecider {
                policy: PolicyStrategy::new(ActorInference::from_actor(&actor), encoder),
                encoder,
                actions: ActionMap::new(scenario.model.action_bounds),
                teacher: Teacher::Scripted(Box::default()),
                mode: TeamMode::Learner { state0: [0.0; STATE_FEATURES], action0: [0.0; ACTION_COMPONENTS] },
                rule: config.team,
            },
            variants: vec![scenario.clone()],
            scenario,
            config,
            world: None,
            state: [0.0; STATE_FEATURES],
            episodes_started: 0,
            start: InitKind::Front,
            hidden_drawn: false,
            initial: None,
            first_step: 0,
        }
    }

    /// An environment whose every episode draws its scenario from `variants` by its seed
    /// (`mission_rng(seed, VARIANT_STREAM)`): a curriculum over, e.g., sensing noise or team
    /// size. The variants must share the action box (the policy's action scale) and dt; the
    /// first is the one reported before any episode. Says which differs otherwise, and
    /// refuses a scenario that splits its team over swarms that come at once.
    pub fn with_variants(variants: Vec<Scenario>, config: HerdingEnvConfig) -> Result<Self, String> {
        let Some(first) = variants.first() else { return Err("no scenario variants given".into()) };
        for (k, variant) in variants.iter().enumerate() {
            if variant.start.arrival() == SwarmArrival::AtOnce {
                return Err(format!(
                    "variant {k} (scenario {}) splits its team over {} swarms at once, which a training episode \
                     does not run: train its sub-groups' team against one swarm instead",
                    variant.name, variant.start.swarms
                ));
            }
            if variant.model.action_bounds != first.model.action_bounds {
                return Err(format!("variant {k} has another action box than variant 0"));
            }
            if variant.model.dt != first.model.dt {
                return Err(format!("variant {k} has dt {} s, variant 0 {} s", variant.model.dt, first.model.dt));
            }
        }
        let mut env = Self::new(first.clone(), config);
        env.variants = variants;
        Ok(env)
    }

    /// The scenarios episodes are drawn from.
    pub fn variants(&self) -> &[Scenario] {
        &self.variants
    }

    /// The settings.
    pub fn config(&self) -> &HerdingEnvConfig {
        &self.config
    }

    /// The state encoding (its bounds go into the checkpoint).
    pub fn encoder(&self) -> &StateEncoder {
        &self.team.encoder
    }

    /// The action map of the scenario's action box (its scale goes into the checkpoint).
    pub fn action_map(&self) -> &ActionMap {
        &self.team.actions
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Episodes started so far (the curriculum counter).
    pub fn episodes_started(&self) -> usize {
        self.episodes_started
    }

    /// Sets the curriculum counter, e.g. when training resumes from a checkpoint.
    pub fn set_episodes_started(&mut self, episodes: usize) {
        self.episodes_started = episodes;
    }

    /// The actor that decides for defenders whose state differs from defender 0's.
    pub fn set_team_actor(&mut self, actor: ActorInference) {
        self.team.policy = PolicyStrategy::new(actor, self.team.encoder);
        if let Some(world) = &self.world {
            self.team.policy.reset(&world.context);
        }
    }

    /// Who demonstrates from now on (the scripted strategy until this is called).
    pub fn set_teacher(&mut self, teacher: Teacher) {
        self.team.teacher = teacher;
        if let Some(world) = &self.world {
            self.team.teacher.strategy().reset(&world.context);
        }
    }

    /// Starts the mission of `seed` with the fixed or drawn attacker set; returns s_0.
    fn start(&mut self, seed: u64, hidden: HiddenSource) -> Vec<f32> {
        if self.variants.len() > 1 {
            let pick = mission_rng(seed, VARIANT_STREAM).random_range(0..self.variants.len());
            self.scenario = self.variants[pick].clone();
        }
        let (start, world) = match self.scenario.start.arrival() {
            SwarmArrival::OneAfterAnother => self.first_merge(seed, hidden),
            SwarmArrival::Single | SwarmArrival::AtOnce => {
                let start = self.sample_start(seed, hidden);
                let world = World::new(&self.scenario, start.clone(), seed, self.config.options);
                (start, world)
            }
        };
        self.start = start.init;
        self.hidden_drawn = hidden == HiddenSource::Drawn;
        self.initial = Some(start);
        self.first_step = world.step;
        self.team.reset(&world.context);
        // The actions are normalised by the scenario's box, the policy's scale, also where
        // the World's own box is tighter (a merge's chord bound): the World clips, as
        // where the policy is deployed.
        self.team.actions = ActionMap::new(self.scenario.model.action_bounds);
        self.world = Some(world);
        self.state = self.peek_state();
        self.state.to_vec()
    }

    fn sample_start(&self, seed: u64, hidden: HiddenSource) -> InitialState {
        self.scenario.sample_start(&mut mission_rng(seed, START_STREAM), self.config.init, Some(hidden))
    }

    /// The start of a sequential scenario's episode `seed` and its World at the first merge:
    /// the mission run by the teacher until the swarm met joins the held one (the first
    /// surround does not end it). A start that ends before (a breach or a time-out) is
    /// drawn again from a derived seed, at most [`MERGE_START_ATTEMPTS`] times.
    fn first_merge(&mut self, seed: u64, hidden: HiddenSource) -> (InitialState, World) {
        let options = WorldOptions { end_on_surround: false, ..self.config.options };
        let mut last = None;
        for attempt in 0..MERGE_START_ATTEMPTS {
            let seed = derived_seed(seed, attempt);
            let start = self.sample_start(seed, hidden);
            let mut mission = SequentialWorld::new(&self.scenario, &start, seed, options);
            let teacher = self.team.teacher.strategy();
            teacher.reset(&mission.world.context);
            while mission.outcome.is_none() && mission.merges == 0 {
                mission.step(teacher, &mut PerfectLinks);
            }
            let mut world = mission.world;
            world.options.end_on_surround = self.config.options.end_on_surround;
            if mission.outcome.is_none() {
                return (start, world);
            }
            world.outcome = mission.outcome;
            last = Some((start, world));
        }
        last.expect("at least one attempt")
    }

    /// The running mission, if any.
    pub fn world(&self) -> Option<&World> {
        self.world.as_ref()
    }

    /// The start of the running mission (for its trajectory figure), if any.
    pub fn initial_state(&self) -> Option<&InitialState> {
        self.initial.as_ref()
    }

    /// Defender 0's state on the observation the next step will make (the sensing
    /// stage is cloned, so the mission is not disturbed).
    fn peek_state(&self) -> [f32; STATE_FEATURES] {
        self.peek_states(1).first().copied().unwrap_or([0.0; STATE_FEATURES])
    }

    /// The states of the first `count` defenders on the observation the next step will make.
    fn peek_states(&self, count: usize) -> Vec<[f32; STATE_FEATURES]> {
        let Some(world) = &self.world else { return vec![[0.0; STATE_FEATURES]; count] };
        let mut sensing = world.sensing.clone();
        let (observation, _) = sensing.observe(world.step, &world.defenders, &world.attackers, &world.context);
        world.defender_stages.iter().take(count).map(|stage| self.team.state_of(&observation, &stage.theta)).collect()
    }

    /// Every defender's state s_i (its own estimate θ_i on the observation the next step
    /// will make): the observations of the multi-agent view.
    pub fn defender_states(&self) -> Vec<[f32; STATE_FEATURES]> {
        self.peek_states(self.world.as_ref().map_or(0, |w| w.defender_stages.len()))
    }

    /// One step in which each defender i executes its own normalised action `actions[i]`
    /// (projected; a missing one is zero) on its own estimate, negotiation included; each
    /// defender's reward is scored with its own θ_i.
    pub fn step_defenders(&mut self, actions: &[[f32; ACTION_COMPONENTS]]) -> TeamStepOutcome {
        self.team.mode = TeamMode::PerDefender { actions: actions.to_vec() };
        let outcome = self.advance();
        let rewards = match &self.world {
            Some(world) => world
                .defender_stages
                .iter()
                .map(|stage| step_reward(world, &stage.theta, self.config.reward).total)
                .collect(),
            None => Vec::new(),
        };
        TeamStepOutcome {
            states: self.defender_states(),
            rewards,
            terminal: outcome.terminal,
            truncated: outcome.truncated,
            info: outcome.info,
        }
    }

    /// Steps the World with the current team mode and scores the step.
    fn advance(&mut self) -> StepOutcome<HerdingStepInfo> {
        let (start, hidden_drawn, reward, cap) =
            (self.start, self.hidden_drawn, self.config.reward, self.config.step_cap);
        let Some(world) = self.world.as_mut().filter(|w| w.outcome.is_none()) else {
            // No mission, or one that ended before its episode began (MERGE_START_ATTEMPTS).
            let outcome = self.world.as_ref().and_then(|w| w.outcome);
            let info = HerdingStepInfo { outcome, terms: RewardTerms::default(), step: 0, start, hidden_drawn };
            return StepOutcome { state: self.state.to_vec(), reward: 0.0, terminal: true, truncated: false, info };
        };
        world.step(&mut self.team, &mut PerfectLinks);
        let terms = step_reward(world, &world.defender_stages[0].theta, reward);
        let outcome = world.outcome;
        let step = world.step - self.first_step;
        let (terminal, truncated) = episode_end(outcome, step, cap);
        self.state = self.peek_state();
        let info = HerdingStepInfo { outcome, terms, step, start, hidden_drawn };
        StepOutcome { state: self.state.to_vec(), reward: terms.total, terminal, truncated, info }
    }
}

/// The reward of the World's latest step scored for a defender whose estimate is `theta`
/// (SPEC.md §7: the true post-step swarm, φ_nea of the step record, θ's centroid and heading).
pub(crate) fn step_reward(world: &World, theta: &Formation, variant: RewardVariant) -> RewardTerms {
    let Some(record) = world.last.as_ref() else { return RewardTerms::default() };
    let event = if record.breach {
        StepEvent::Breach
    } else if record.surrounded {
        StepEvent::Surrounded
    } else {
        StepEvent::Ongoing
    };
    let inputs = RewardInputs {
        swarm_centre: record.true_swarm_centre,
        protected_centre: world.context.protected.centre,
        protected_radius: world.context.protected.radius,
        formation_centroid: theta.centroid,
        formation_heading: theta.heading,
        non_escape_angle: record.non_escape_angle,
        env_scale: world.context.model.env_scale,
        event,
    };
    reward_terms(&inputs, variant)
}

/// (terminal, truncated) of a training episode after `step` steps: breach, surround and
/// delivery are terminal; the World's time-out or the step cap `cap` truncate.
pub(crate) fn episode_end(outcome: Option<Outcome>, step: u32, cap: u32) -> (bool, bool) {
    let terminal = matches!(outcome, Some(Outcome::Breach | Outcome::Surrounded | Outcome::Delivered));
    (terminal, !terminal && (outcome.is_some() || step >= cap))
}

impl Environment for HerdingEnv {
    type Info = HerdingStepInfo;

    fn state_dim(&self) -> usize {
        STATE_FEATURES
    }

    fn action_dim(&self) -> usize {
        ACTION_COMPONENTS
    }

    /// Starts an episode; the first `fixed_hidden_episodes` episodes (the curriculum
    /// counter) see the fixed attacker set, later ones drawn sets.
    fn reset(&mut self, seed: u64) -> Vec<f32> {
        let hidden = if self.episodes_started < self.config.fixed_hidden_episodes {
            HiddenSource::Fixed
        } else {
            HiddenSource::Drawn
        };
        self.episodes_started += 1;
        self.start(seed, hidden)
    }

    fn step(&mut self, action: &[f32]) -> StepOutcome<HerdingStepInfo> {
        let action0: [f32; ACTION_COMPONENTS] = std::array::from_fn(|k| action.get(k).copied().unwrap_or(0.0));
        self.team.mode = TeamMode::Learner { state0: self.state, action0 };
        self.advance()
    }

    fn project_action(&self, action: &mut [f32]) {
        self.team.actions.project(action);
    }

    fn policy_changed(&mut self, policy: &ActorInference) {
        self.set_team_actor(policy.clone());
    }
}

impl Demonstrator for HerdingEnv {
    /// Teacher episodes do not advance the curriculum; while the learner is still in its
    /// fixed-attacker phase, the first half of them (at most as many as fixed episodes
    /// remain) see the fixed attacker set and the rest drawn sets.
    fn teacher_reset(&mut self, seed: u64, index: usize, count: usize) -> Vec<f32> {
        let fixed_left = self.config.fixed_hidden_episodes.saturating_sub(self.episodes_started);
        let hidden = if index < fixed_left.min(count / 2) { HiddenSource::Fixed } else { HiddenSource::Drawn };
        self.start(seed, hidden)
    }

    /// One step with the teacher for every defender, each action perturbed by `noise`
    /// (normalised units; zeros for the clean teacher).
    fn teacher_step(&mut self, noise: &[f32]) -> TeacherStep<HerdingStepInfo> {
        let state = self.state;
        let noise: [f32; ACTION_COMPONENTS] = std::array::from_fn(|k| noise.get(k).copied().unwrap_or(0.0));
        self.team.mode = TeamMode::Teacher { noise, record: None };
        let outcome = self.advance();
        let record = match &self.team.mode {
            TeamMode::Teacher { record, .. } => *record,
            TeamMode::Learner { .. } | TeamMode::PerDefender { .. } => None,
        };
        // Guiding steps (and a finished mission) do not consult the teacher: no label.
        let (label, executed) = match record {
            Some((s, label, executed)) if s == state => (Some(label.to_vec()), executed.to_vec()),
            _ => (None, vec![0.0; ACTION_COMPONENTS]),
        };
        TeacherStep { state: state.to_vec(), label, executed, outcome }
    }

    fn succeeded(info: &HerdingStepInfo) -> bool {
        info.surrounded()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(step_cap: u32) -> HerdingEnv {
        let scenario = Scenario::builtin("train").expect("the builtin train scenario");
        HerdingEnv::new(scenario, HerdingEnvConfig { step_cap, ..HerdingEnvConfig::default() })
    }

    /// Runs the clean script until the episode ends; returns the steps.
    fn scripted_episode(env: &mut HerdingEnv, seed: u64) -> Vec<TeacherStep<HerdingStepInfo>> {
        env.reset(seed);
        let mut steps = Vec::new();
        loop {
            let step = env.teacher_step(&[0.0; ACTION_COMPONENTS]);
            let done = step.outcome.terminal || step.outcome.truncated;
            steps.push(step);
            if done || steps.len() > 5000 {
                return steps;
            }
        }
    }

    #[test]
    fn a_scripted_surround_is_terminal_with_the_terminal_reward() {
        let mut env = env(TRAINING_STEP_CAP);
        let steps = scripted_episode(&mut env, 3);
        let last = steps.last().unwrap();
        assert!(last.outcome.terminal && !last.outcome.truncated);
        assert_eq!(last.outcome.info.outcome, Some(Outcome::Surrounded));
        assert!(last.outcome.reward > 1900.0, "r_ter = +2000 plus shaping: {}", last.outcome.reward);
        assert!(steps[..steps.len() - 1].iter().all(|s| !s.outcome.terminal && !s.outcome.truncated));
        assert!(steps[..steps.len() - 1].iter().all(|s| s.outcome.reward <= 0.0), "shaping is a cost");
        assert_eq!(last.outcome.info.step as usize, steps.len());
    }

    #[test]
    fn a_sequential_scenario_starts_its_episode_at_the_first_merge() {
        let scenario = Scenario::builtin("pattern-seq").expect("the builtin pattern-seq scenario");
        let mut env = HerdingEnv::new(scenario, HerdingEnvConfig::default());
        env.reset(1);
        let world = env.world().expect("a mission");
        assert_eq!(world.attackers.len(), 6, "the World of the merged swarm: both swarms of 3");
        assert!(world.outcome.is_none() && world.options.end_on_surround);
        assert_eq!(world.tracker().phase, herding::world::Phase::Defending);
        let (first, defenders) = (world.step, world.defenders.clone());
        assert!(first > 0, "the held swarm was surrounded and guided before the merge");
        let steps = scripted_episode(&mut env, 1);
        let last = steps.last().unwrap();
        assert!(last.outcome.terminal || last.outcome.truncated);
        assert_eq!(last.outcome.info.step as usize, steps.len(), "the episode's steps count from the merge");
        assert_eq!(env.world().unwrap().step, first + steps.len() as u32);
        env.reset(1);
        let again = env.world().unwrap();
        assert_eq!((again.step, &again.defenders), (first, &defenders), "the same seed, the same merge");
    }

    #[test]
    fn a_team_split_over_swarms_at_once_is_refused() {
        let scenario = Scenario::builtin("pattern-two").expect("the builtin pattern-two scenario");
        let Err(message) = HerdingEnv::with_variants(vec![scenario], HerdingEnvConfig::default()) else {
            panic!("pattern-two trained")
        };
        assert!(message.contains("pattern-two") && message.contains("2 swarms at once"), "{message}");
    }

    #[test]
    fn the_step_cap_truncates_without_terminal() {
        let mut env = env(20);
        let steps = scripted_episode(&mut env, 3);
        assert_eq!(steps.len(), 20);
        let last = steps.last().unwrap();
        assert!(last.outcome.truncated && !last.outcome.terminal);
        assert_eq!(last.outcome.info.outcome, None, "the mission itself goes on");
    }

    #[test]
    fn demonstration_labels_are_normalised_and_states_chain() {
        let mut env = env(TRAINING_STEP_CAP);
        let steps = scripted_episode(&mut env, 5);
        let labelled = steps.iter().filter(|s| s.label.is_some()).count();
        assert!(labelled > 10);
        for s in &steps {
            if let Some(label) = &s.label {
                assert!(label.iter().all(|u| (-1.0..=1.0).contains(u)), "{label:?}");
                assert_eq!(label, &s.executed, "no noise: the executed action is the label");
            }
            assert!(s.state.iter().all(|x| (-1.0..=1.0).contains(x)));
        }
        for pair in steps.windows(2) {
            assert_eq!(pair[0].outcome.state, pair[1].state.to_vec(), "s' of a step is s of the next");
        }
    }

    #[test]
    fn the_learner_action_drives_the_team_like_the_script_does() {
        // Replaying the script's own actions through `step` reproduces its episode exactly.
        let mut teacher = env(TRAINING_STEP_CAP);
        let steps = scripted_episode(&mut teacher, 8);
        let mut learner = env(TRAINING_STEP_CAP);
        let s0 = learner.reset(8);
        assert_eq!(s0, steps[0].state.to_vec());
        for s in &steps {
            let outcome = learner.step(&s.executed);
            if s.label.is_none() {
                break; // guiding: the action has no effect either way
            }
            assert_eq!(outcome.reward, s.outcome.reward);
            assert_eq!(outcome.state, s.outcome.state);
        }
    }

    #[test]
    fn a_policy_teacher_labels_the_states_with_its_own_actions() {
        let actor = Actor::new(NetworkShape::default(), 11, &ComputeBackend::default().device());
        let inference = ActorInference::from_actor(&actor);
        let mut scripted = env(TRAINING_STEP_CAP);
        let mut taught = env(TRAINING_STEP_CAP);
        let encoder = *taught.encoder();
        taught.set_teacher(Teacher::Policy(Box::new(PolicyStrategy::new(inference.clone(), encoder))));
        let judge = PolicyStrategy::new(inference, encoder);
        assert_eq!(scripted.reset(6), taught.reset(6), "the same start");
        let (by_script, by_policy) = (scripted.teacher_step(&[0.0; 5]), taught.teacher_step(&[0.0; 5]));
        let state: [f32; STATE_FEATURES] = by_policy.state.clone().try_into().unwrap();
        // The label is the policy's action for the state, through the action box and back.
        let map = taught.action_map();
        let expected = map.to_normalised(&map.to_rate(&judge.normalised_action(&state)));
        let label = by_policy.label.expect("a defending step is labelled");
        for (got, want) in label.iter().zip(expected) {
            assert!((got - want).abs() < 1e-5, "{label:?} against {expected:?}");
        }
        assert_ne!(Some(label), by_script.label, "not the script's label");
    }

    #[test]
    fn the_multi_agent_step_gives_each_defender_its_own_state_and_reward() {
        let mut team = env(TRAINING_STEP_CAP);
        team.reset(4);
        let n = team.world().unwrap().defenders.len();
        let states = team.defender_states();
        assert_eq!(states.len(), n);
        assert_eq!(states[0].to_vec(), team.state.to_vec(), "defender 0's state is the single-agent one");
        // Everyone executing the same action is the single-agent step with TeamRule::SameAction.
        let mut same = HerdingEnv::new(
            Scenario::builtin("train").unwrap(),
            HerdingEnvConfig { team: TeamRule::SameAction, ..HerdingEnvConfig::default() },
        );
        same.reset(4);
        let action = [0.4, -0.2, 0.1, 0.0, -0.3];
        for _ in 0..40 {
            let joint = team.step_defenders(&vec![action; n]);
            let single = same.step(&action);
            assert_eq!(joint.states[0].to_vec(), single.state);
            assert_eq!(joint.rewards[0], single.reward);
            assert_eq!((joint.terminal, joint.truncated), (single.terminal, single.truncated));
        }
        // Different actions per defender change the estimates, hence states and rewards.
        let mut actions = vec![[0.0; ACTION_COMPONENTS]; n];
        actions[1] = [1.0, 1.0, 1.0, 1.0, 1.0];
        let mut last = team.step_defenders(&actions);
        for _ in 0..5 {
            last = team.step_defenders(&actions);
        }
        assert_eq!(last.rewards.len(), n);
        assert_ne!(last.states[0], last.states[1], "defender 1 moved its own estimate");
        assert!(last.rewards.iter().all(|r| r.is_finite()));
    }

    #[test]
    fn episodes_draw_their_scenario_variant_by_seed() {
        let base = Scenario::builtin("train").unwrap();
        let slope = Scenario::builtin_with("train", &["model.sensing.profile=\"slope\"".into()]).unwrap();
        let variants = vec![base.clone(), slope.clone()];
        let config = HerdingEnvConfig { step_cap: 5, ..HerdingEnvConfig::default() };
        let mut env = HerdingEnv::with_variants(variants.clone(), config).unwrap();
        let picks: Vec<bool> = (0..40)
            .map(|seed| {
                env.reset(seed);
                env.scenario() == &slope
            })
            .collect();
        assert!(picks.iter().filter(|&&p| p).count() > 10 && picks.iter().filter(|&&p| !p).count() > 10, "{picks:?}");
        // The same seed, the same variant and the same start, in a second environment.
        let mut again = HerdingEnv::with_variants(variants, config).unwrap();
        for seed in [3, 17, 29] {
            assert_eq!(again.reset(seed), env.reset(seed));
            assert_eq!(again.scenario(), env.scenario());
        }
        // One variant is the plain environment.
        let mut plain = HerdingEnv::new(base.clone(), config);
        let mut single = HerdingEnv::with_variants(vec![base.clone()], config).unwrap();
        assert_eq!(plain.reset(9), single.reset(9));
        let mut other_box = base;
        other_box.model.dt = 0.05;
        let refused = HerdingEnv::with_variants(vec![slope, other_box], config).err().expect("another dt is refused");
        assert!(refused.contains("dt"), "{refused}");
    }

    #[test]
    fn hidden_parameters_are_fixed_then_drawn() {
        use herding::attackers::AttackerParams;
        let mut env = HerdingEnv::new(
            Scenario::builtin("train").unwrap(),
            HerdingEnvConfig { fixed_hidden_episodes: 2, step_cap: 1, ..HerdingEnvConfig::default() },
        );
        let params: Vec<AttackerParams> = (0..4)
            .map(|k| {
                env.reset(k);
                env.world().unwrap().attacker_params
            })
            .collect();
        assert_eq!(params[..2], [AttackerParams::fixed(); 2], "the curriculum's first episodes");
        let ranges = env.scenario().hidden_ranges;
        for (k, p) in params[2..].iter().enumerate() {
            assert_ne!(*p, AttackerParams::fixed(), "episode {} is drawn", k + 2);
            assert!((ranges.k_ad[0]..=ranges.k_ad[1]).contains(&p.k_ad), "{p:?} within Table II");
        }
        assert_ne!(params[2], params[3], "each episode draws its own");
    }
}
