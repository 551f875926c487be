//! The interface the training loop drives: an episodic, continuous-control task with
//! normalised states and actions in [-1, 1]^A (the Gym/Gymnasium convention of
//! separate `terminal` and `truncated` flags).

/// What one step returns.
#[derive(Clone, Debug, PartialEq)]
pub struct StepOutcome<I> {
    /// s', normalised.
    pub state: Vec<f32>,
    /// r (unscaled; the loop applies its reward scale).
    pub reward: f64,
    /// The episode ended by an event that ends the bootstrap (herding: breach or surround).
    pub terminal: bool,
    /// The episode was cut by a limit (a time-out): it ends but the value of s' is bootstrapped.
    pub truncated: bool,
    /// Task-specific facts of the step (herding: the reward terms, the outcome).
    pub info: I,
}

/// An episodic task for the training loop of [`crate::training`].
pub trait Environment {
    /// Task-specific facts returned with each step.
    type Info;

    /// Length of the normalised state.
    fn state_dim(&self) -> usize;

    /// Length of the action; actions live in [-1, 1]^action_dim.
    fn action_dim(&self) -> usize;

    /// Starts an episode from `seed` and returns s_0.
    fn reset(&mut self, seed: u64) -> Vec<f32>;

    /// Applies `action` (in [-1, 1]^A, already [`project_action`](Self::project_action)ed).
    fn step(&mut self, action: &[f32]) -> StepOutcome<Self::Info>;

    /// The action the task will actually execute for a proposed one, in place. The
    /// default clips each component to [-1, 1]; herding also norm-clips (vx, vy).
    /// The loop stores the projected action, so the replay holds what ran.
    fn project_action(&self, action: &mut [f32]) {
        for a in action.iter_mut() {
            *a = a.clamp(-1.0, 1.0);
        }
    }

    /// The learner's actor changed: a task whose other agents act with the current policy
    /// (herding: the defenders other than defender 0) takes it here. The default ignores it.
    fn policy_changed(&mut self, policy: &crate::inference::ActorInference) {
        let _ = policy;
    }
}
