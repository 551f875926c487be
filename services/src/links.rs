//! The lossy peer-to-peer links of the in-process World, decided by the runtime's
//! [`LinkLoss`]: the defender processes ask the same seeded, per-link decisions at the
//! receiver, so an in-process mission with [`LossyLinks`] drops exactly the packets a
//! lockstep constellation with the same packet-loss fault drops.

use herding::world::LinkDelivery;
use herding_runtime::{LinkLoss, LossModel, StepWindow};

/// [`LinkDelivery`] over the runtime's seeded link loss.
#[derive(Debug, Clone)]
pub struct LossyLinks(pub LinkLoss);

impl LossyLinks {
    /// Bernoulli loss with probability `rate` on every link at every step, seeded by `seed`
    /// (what `herd run --loss rate` injects); lossless for a rate of 0.
    pub fn bernoulli(rate: f64, seed: u64) -> Self {
        let model = if rate > 0.0 { LossModel::Bernoulli { rate } } else { LossModel::Lossless };
        Self(LinkLoss::new(model, seed, StepWindow::ALWAYS))
    }
}

impl LinkDelivery for LossyLinks {
    fn delivered(&mut self, step: u32, from: usize, to: usize) -> bool {
        self.0.delivered(u64::from(step), from, to)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn in_process_links_drop_what_a_receiver_side_link_loss_drops() {
        let loss = LinkLoss::new(LossModel::Bernoulli { rate: 0.4 }, 3, StepWindow::ALWAYS);
        let mut links = LossyLinks(loss.clone());
        let mut receiver = loss;
        let mut dropped = 0;
        for k in 0..200_u32 {
            let a = links.delivered(k, 2, 5);
            assert_eq!(a, receiver.delivered(u64::from(k), 2, 5), "step {k}");
            dropped += u32::from(!a);
        }
        assert!((40..120).contains(&dropped), "{dropped} of 200 dropped at p = 0.4");
    }
}
