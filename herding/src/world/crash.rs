//! Defender processes that crash and restart, replayed in process: what the
//! constellation's `kill = { process = "defender-i", step = k }` faults do to a lockstep
//! run, so that the in-process [`World`](super::World) can reproduce a run with kills.
//!
//! ```text
//! step k:   defender i reads Observation(k), decides, and dies before it sends anything:
//!           its neighbours hear nothing from it, the controller holds its last decision
//! step k+1: a new defender i (a fresh process, a fresh strategy) rejoins: θ_i is the mean
//!           of the estimates its neighbours send at k+1 (θ_i(0) if none), and it goes on
//!           from there; estimates sent before k+1 never reached it
//! ```
//!
//! Incarnation r of a defender applies the (r + 1)-th of its kills by step, as the stage
//! processes do: a kill whose step its incarnation never lives to see does not fire.

/// The kills of every defender and where each one's current incarnation stands.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DefenderCrashes {
    /// Per defender, its kill steps in ascending order.
    kill_steps: Vec<Vec<u32>>,
    /// Per defender, how many times it has been restarted.
    restarts: Vec<usize>,
    /// Per defender, the first step its current incarnation ran (0 for the first).
    joined_at: Vec<u32>,
}

impl DefenderCrashes {
    /// The kills `(defender, step)` of a team of `team_size`; kills of defenders beyond
    /// the team are ignored (the constellation refuses them before it starts).
    pub fn new(team_size: usize, kills: impl IntoIterator<Item = (usize, u32)>) -> Self {
        let mut kill_steps = vec![Vec::new(); team_size];
        for (defender, step) in kills {
            if let Some(steps) = kill_steps.get_mut(defender) {
                steps.push(step);
            }
        }
        kill_steps.iter_mut().for_each(|s| s.sort_unstable());
        Self { kill_steps, restarts: vec![0; team_size], joined_at: vec![0; team_size] }
    }

    /// No kill at all.
    pub fn is_empty(&self) -> bool {
        self.kill_steps.iter().all(Vec::is_empty)
    }

    /// Whether defender `i`'s current incarnation dies at `step`.
    pub fn dies_at(&self, i: usize, step: u32) -> bool {
        self.kill_steps.get(i).and_then(|s| s.get(self.restarts[i])) == Some(&step) && step >= self.joined_at[i]
    }

    /// Whether defender `i` is a restarted incarnation running its first step at `step`.
    pub fn rejoins_at(&self, i: usize, step: u32) -> bool {
        self.restarts.get(i).is_some_and(|&r| r > 0) && self.joined_at[i] == step
    }

    /// The first step defender `i`'s current incarnation ran: it holds no message sent
    /// before.
    pub fn joined_at(&self, i: usize) -> u32 {
        self.joined_at.get(i).copied().unwrap_or(0)
    }

    /// Defender `i` died at `step`; its next incarnation runs from `step + 1`.
    pub fn restart(&mut self, i: usize, step: u32) {
        self.restarts[i] += 1;
        self.joined_at[i] = step + 1;
    }

    /// Restarts so far, per defender.
    pub fn restarts(&self) -> &[usize] {
        &self.restarts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_incarnation_applies_the_next_kill_by_step_if_it_lives_to_see_it() {
        let mut crashes = DefenderCrashes::new(3, [(1, 20), (1, 5), (2, 4), (2, 4), (7, 1)]);
        assert!(!crashes.is_empty());
        assert!(!crashes.dies_at(0, 5) && !crashes.dies_at(1, 20) && crashes.dies_at(1, 5));
        crashes.restart(1, 5);
        assert!(crashes.rejoins_at(1, 6) && !crashes.rejoins_at(1, 7) && crashes.joined_at(1) == 6);
        assert!(crashes.dies_at(1, 20));
        // Two kills at step 4: the second incarnation starts at 5 and never sees step 4.
        assert!(crashes.dies_at(2, 4));
        crashes.restart(2, 4);
        assert!((0..100).all(|k| !crashes.dies_at(2, k)));
        assert_eq!(crashes.restarts(), &[0, 1, 1]);
        assert!(DefenderCrashes::new(4, []).is_empty());
    }
}
