//! The team's phase: defending until the navigation system's "surrounded" flag is
//! raised, then guiding; back to defending when the estimated loop stays open for
//! `reopen_after` consecutive guiding steps (SPEC.md §6, a team event).
//!
//! Every defender runs the same tracker on the same broadcast flags, so all agree.

use serde::{Deserialize, Serialize};

/// Defending (deciding θ with the strategy) or guiding (steering the closed loop).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// Until the "surrounded" flag is raised (and again after a reopen): θ comes from the strategy.
    Defending,
    /// After the "surrounded" flag: the closed loop steers the swarm toward the safe area.
    Guiding,
}

impl Phase {
    /// 0 for defending, 1 for guiding (for tables and figures).
    pub fn code(self) -> u8 {
        match self {
            Phase::Defending => 0,
            Phase::Guiding => 1,
        }
    }
}

/// What one update of the tracker did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhaseEvent {
    /// No change.
    Stay,
    /// Switched from defending to guiding on this step.
    StartGuiding,
    /// The loop stayed open too long: back to defending on this step.
    Reopen,
}

/// The phase state machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PhaseTracker {
    /// The current team phase (starts defending).
    pub phase: Phase,
    /// Consecutive guiding steps with the estimated loop open.
    pub open_steps: u32,
    /// How often the team returned from guiding to defending.
    pub reopen_count: u32,
    /// Steps the team spent defending.
    pub defending_steps: u32,
    /// Held in guiding: the loop is open on purpose (re-opened toward a later swarm,
    /// pattern-seq), so an open loop does not send the team back to defending.
    pub held: bool,
    reopen_after: u32,
}

impl PhaseTracker {
    /// A tracker in the defending phase.
    pub fn new(reopen_after: u32) -> Self {
        Self { phase: Phase::Defending, open_steps: 0, reopen_count: 0, defending_steps: 0, held: false, reopen_after }
    }

    /// Feeds this step's "surrounded" flag (from the estimates); returns what changed.
    pub fn update(&mut self, surrounded_flag: bool) -> PhaseEvent {
        if self.held && self.phase == Phase::Guiding {
            self.open_steps = 0;
            return PhaseEvent::Stay;
        }
        match self.phase {
            Phase::Defending if surrounded_flag => {
                self.phase = Phase::Guiding;
                self.open_steps = 0;
                PhaseEvent::StartGuiding
            }
            Phase::Defending => {
                self.defending_steps += 1;
                PhaseEvent::Stay
            }
            Phase::Guiding if surrounded_flag => {
                self.open_steps = 0;
                PhaseEvent::Stay
            }
            Phase::Guiding => {
                self.open_steps += 1;
                if self.open_steps >= self.reopen_after {
                    self.phase = Phase::Defending;
                    self.open_steps = 0;
                    self.reopen_count += 1;
                    self.defending_steps += 1;
                    PhaseEvent::Reopen
                } else {
                    PhaseEvent::Stay
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn switches_on_flag_and_reopens_after_five_open_steps() {
        let mut t = PhaseTracker::new(5);
        assert_eq!(t.update(false), PhaseEvent::Stay);
        assert_eq!(t.update(true), PhaseEvent::StartGuiding);
        assert_eq!(t.phase, Phase::Guiding);
        for _ in 0..4 {
            assert_eq!(t.update(false), PhaseEvent::Stay);
        }
        assert_eq!(t.update(true), PhaseEvent::Stay, "a closed step resets the count");
        for _ in 0..4 {
            t.update(false);
        }
        assert_eq!(t.update(false), PhaseEvent::Reopen);
        assert_eq!(t.phase, Phase::Defending);
        assert_eq!(t.reopen_count, 1);
        assert_eq!(t.defending_steps, 2);
    }
}
