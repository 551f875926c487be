//! Packet loss on links, decided at the receiver: seeded, per link, per step.
//!
//! Whether the message of step k on link (from, to) is lost is a pure
//! function of (seed, from, to, k): every link has its own ChaCha8 stream
//! (stream id `from << 32 | to` of the generator seeded by `seed`), and
//! step k reads the two 64-bit words at position 2k of that stream, so no
//! decision depends on which other links, or how many, were asked before.
//! One process deciding all links and N processes each deciding their
//! incoming links therefore drop exactly the same packets: the in-process
//! simulator and the constellation share this code path.
//!
//! Models (u0, u1 uniform in [0, 1) from the two words of step k):
//! - Bernoulli(p): lost iff u1 < p.
//! - Gilbert-Elliott: a two-state chain per link, Good <-> Bad, with
//!   P(Good -> Bad) = p, P(Bad -> Good) = r drawn from u0 at every step of
//!   the window after its first; at the first step the state is drawn from
//!   the stationary law P(Bad) = p / (p + r). Lost iff u1 < loss_good (in
//!   Good) or u1 < loss_bad (in Bad). Stationary loss rate
//!   (r loss_good + p loss_bad) / (p + r); mean burst length 1 / r.
//!
//! Outside the step window [start, end) nothing is lost.

use std::collections::HashMap;

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The loss process of every link.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum LossModel {
    /// Nothing is lost.
    Lossless,
    /// Each packet is lost independently with probability `rate`.
    Bernoulli {
        /// Loss probability in [0, 1].
        rate: f64,
    },
    /// Bursty loss from a two-state Markov chain per link.
    GilbertElliott {
        /// P(Good -> Bad) per step, p in [0, 1].
        good_to_bad: f64,
        /// P(Bad -> Good) per step, r in [0, 1].
        bad_to_good: f64,
        /// Loss probability in Good (usually 0).
        loss_in_good: f64,
        /// Loss probability in Bad (usually 1).
        loss_in_bad: f64,
    },
}

impl LossModel {
    /// The long-run fraction of lost packets.
    pub fn stationary_loss_rate(&self) -> f64 {
        match *self {
            LossModel::Lossless => 0.0,
            LossModel::Bernoulli { rate } => rate,
            LossModel::GilbertElliott { good_to_bad, bad_to_good, loss_in_good, loss_in_bad } => {
                let bad = stationary_bad(good_to_bad, bad_to_good);
                (1.0 - bad) * loss_in_good + bad * loss_in_bad
            }
        }
    }
}

/// P(Bad) of the stationary law; 0 when the chain never moves (p = r = 0).
fn stationary_bad(p: f64, r: f64) -> f64 {
    if p + r > 0.0 { p / (p + r) } else { 0.0 }
}

/// The steps [start, end) in which faults apply (`end: None`: no end).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct StepWindow {
    /// First step inside.
    pub start: u64,
    /// First step outside again.
    pub end: Option<u64>,
}

impl StepWindow {
    /// Every step.
    pub const ALWAYS: StepWindow = StepWindow { start: 0, end: None };

    /// Whether `step` lies in the window.
    pub fn contains(&self, step: u64) -> bool {
        step >= self.start && self.end.is_none_or(|end| step < end)
    }
}

/// The chain state of one Gilbert-Elliott link at a known step.
#[derive(Debug, Clone, Copy)]
struct ChainState {
    step: u64,
    bad: bool,
}

/// The sender index under which the navigation broadcast's loss is decided: link
/// (`BROADCAST_SENDER`, i) is the broadcast to defender i.
pub const BROADCAST_SENDER: usize = 0xffff_ffff;

/// Seeded, deterministic packet loss for all links (see the module docs).
#[derive(Debug, Clone)]
pub struct LinkLoss {
    model: LossModel,
    seed: u64,
    window: StepWindow,
    chains: HashMap<(usize, usize), ChainState>,
    delivered: u64,
    lost: u64,
}

impl LinkLoss {
    /// Loss under `model`, seeded by `seed`, active in `window`.
    pub fn new(model: LossModel, seed: u64, window: StepWindow) -> Self {
        Self { model, seed, window, chains: HashMap::new(), delivered: 0, lost: 0 }
    }

    /// No loss at all.
    pub fn lossless() -> Self {
        Self::new(LossModel::Lossless, 0, StepWindow::ALWAYS)
    }

    /// The model.
    pub fn model(&self) -> &LossModel {
        &self.model
    }

    /// Whether the step-`step` message from `from` reaches `to`.
    pub fn delivered(&mut self, step: u64, from: usize, to: usize) -> bool {
        let lost = self.window.contains(step) && self.decide_lost(step, from, to);
        if lost {
            self.lost += 1;
        } else {
            self.delivered += 1;
        }
        !lost
    }

    /// Decisions so far: (delivered, lost).
    pub fn tally(&self) -> (u64, u64) {
        (self.delivered, self.lost)
    }

    fn decide_lost(&mut self, step: u64, from: usize, to: usize) -> bool {
        match self.model {
            LossModel::Lossless => false,
            LossModel::Bernoulli { rate } => {
                let [_, u1] = self.draws(step, from, to);
                u1 < rate
            }
            LossModel::GilbertElliott { loss_in_good, loss_in_bad, .. } => {
                let bad = self.chain_state(step, from, to);
                let [_, u1] = self.draws(step, from, to);
                u1 < if bad { loss_in_bad } else { loss_in_good }
            }
        }
    }

    /// The Gilbert-Elliott state of link (from, to) at `step` (inside the window).
    fn chain_state(&mut self, step: u64, from: usize, to: usize) -> bool {
        let LossModel::GilbertElliott { good_to_bad, bad_to_good, .. } = self.model else {
            return false;
        };
        let known = self.chains.get(&(from, to)).copied().filter(|c| c.step <= step);
        let mut state = match known {
            Some(c) => c,
            None => {
                let [u0, _] = self.draws(self.window.start, from, to);
                ChainState { step: self.window.start, bad: u0 < stationary_bad(good_to_bad, bad_to_good) }
            }
        };
        while state.step < step {
            state.step += 1;
            let [u0, _] = self.draws(state.step, from, to);
            state.bad = if state.bad { u0 >= bad_to_good } else { u0 < good_to_bad };
        }
        self.chains.insert((from, to), state);
        state.bad
    }

    /// The two uniforms of `step` on link (from, to).
    fn draws(&self, step: u64, from: usize, to: usize) -> [f64; 2] {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(((from as u64) << 32) | (to as u64 & 0xffff_ffff));
        rng.set_word_pos(u128::from(step) * 4);
        [unit(rng.next_u64()), unit(rng.next_u64())]
    }
}

/// A uniform in [0, 1) from the top 53 bits.
fn unit(x: u64) -> f64 {
    (x >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    const N: usize = 8;

    fn measured_loss(loss: &mut LinkLoss, steps: u64) -> f64 {
        let mut lost = 0_u64;
        let mut total = 0_u64;
        for k in 0..steps {
            for i in 0..N {
                for j in 0..N {
                    if i != j {
                        total += 1;
                        lost += u64::from(!loss.delivered(k, j, i));
                    }
                }
            }
        }
        lost as f64 / total as f64
    }

    #[test]
    fn bernoulli_drop_rate_is_within_four_sigma_of_p() {
        // 500 steps x 56 links = 28,000 independent decisions: σ = sqrt(p (1 − p) / n),
        // at most 0.003 (p = 0.5); a 4σ band is left by chance once in about 16,000 runs.
        let steps = 500;
        let n = (steps * (N * (N - 1)) as u64) as f64;
        for p in [0.2, 0.4, 0.6, 0.8] {
            let mut loss = LinkLoss::new(LossModel::Bernoulli { rate: p }, 11, StepWindow::ALWAYS);
            let rate = measured_loss(&mut loss, steps);
            let four_sigma = 4.0 * (p * (1.0 - p) / n).sqrt();
            assert!((rate - p).abs() < four_sigma, "p = {p}: measured {rate}, 4σ = {four_sigma}");
        }
    }

    #[test]
    fn gilbert_elliott_stationary_loss_matches_theory() {
        let model =
            LossModel::GilbertElliott { good_to_bad: 0.1, bad_to_good: 0.4, loss_in_good: 0.05, loss_in_bad: 0.9 };
        // (0.4 * 0.05 + 0.1 * 0.9) / 0.5 = 0.22
        assert!((model.stationary_loss_rate() - 0.22).abs() < 1e-12);
        let mut loss = LinkLoss::new(model, 5, StepWindow::ALWAYS);
        let rate = measured_loss(&mut loss, 2000);
        assert!((rate - 0.22).abs() < 0.02, "measured {rate}");
    }

    #[test]
    fn gilbert_elliott_losses_come_in_bursts_of_mean_length_one_over_r() {
        let r = 0.25;
        let model =
            LossModel::GilbertElliott { good_to_bad: 0.05, bad_to_good: r, loss_in_good: 0.0, loss_in_bad: 1.0 };
        let mut loss = LinkLoss::new(model, 9, StepWindow::ALWAYS);
        let (mut bursts, mut lost, mut in_burst) = (0_u64, 0_u64, false);
        for k in 0..200_000 {
            let l = !loss.delivered(k, 0, 1);
            lost += u64::from(l);
            if l && !in_burst {
                bursts += 1;
            }
            in_burst = l;
        }
        let mean_burst = lost as f64 / bursts as f64;
        assert!((mean_burst - 1.0 / r).abs() < 0.2, "mean burst {mean_burst}");
    }

    #[test]
    fn split_and_joint_use_give_identical_decisions() {
        let models = [
            LossModel::Bernoulli { rate: 0.4 },
            LossModel::GilbertElliott { good_to_bad: 0.2, bad_to_good: 0.3, loss_in_good: 0.1, loss_in_bad: 0.8 },
        ];
        for model in models {
            let window = StepWindow { start: 3, end: Some(250) };
            let mut joint = LinkLoss::new(model, 42, window);
            let mut joint_decisions = vec![];
            for k in 0..300 {
                for to in 0..N {
                    for from in 0..N {
                        joint_decisions.push(((k, from, to), joint.delivered(k, from, to)));
                    }
                }
            }
            // One LinkLoss per receiver, asked in a different order and
            // skipping some steps on some links.
            let mut split: Vec<LinkLoss> = (0..N).map(|_| LinkLoss::new(model, 42, window)).collect();
            for ((k, from, to), expected) in joint_decisions.iter().rev().copied() {
                if (k + from as u64).rem_euclid(7) == 0 {
                    continue;
                }
                assert_eq!(split[to].delivered(k, from, to), expected, "{model:?} step {k} link {from}->{to}");
            }
        }
    }

    #[test]
    fn nothing_is_lost_outside_the_window() {
        let mut loss = LinkLoss::new(LossModel::Bernoulli { rate: 1.0 }, 1, StepWindow { start: 10, end: Some(20) });
        let delivered: Vec<bool> = (0..30).map(|k| loss.delivered(k, 0, 1)).collect();
        assert!(delivered[..10].iter().all(|d| *d));
        assert!(delivered[10..20].iter().all(|d| !*d));
        assert!(delivered[20..].iter().all(|d| *d));
        assert_eq!(loss.tally(), (20, 10));
    }

    #[test]
    fn different_seeds_give_different_decisions() {
        let model = LossModel::Bernoulli { rate: 0.5 };
        let mut a = LinkLoss::new(model, 1, StepWindow::ALWAYS);
        let mut b = LinkLoss::new(model, 2, StepWindow::ALWAYS);
        let differ = (0..200).filter(|k| a.delivered(*k, 0, 1) != b.delivered(*k, 0, 1)).count();
        assert!(differ > 50, "only {differ} of 200 differ");
    }
}
