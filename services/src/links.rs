//! The radios of the in-process World, decided by the runtime's fault models: the
//! seeded per-link [`LinkLoss`] of the estimates, the per-defender loss of the navigation
//! broadcast and the per-link [`LinkDelay`]. The defender processes ask the same seeded
//! decisions at the receiver, so an in-process mission with [`LossyLinks`] drops and
//! delays exactly the messages a lockstep constellation with the same faults drops and
//! delays.

use herding::world::LinkDelivery;
use herding_runtime::{BROADCAST_SENDER, FaultPlan, LinkDelay, LinkLoss, LossModel, StepWindow};

/// [`LinkDelivery`] over the runtime's seeded fault models.
#[derive(Debug, Clone)]
pub struct LossyLinks {
    /// The loss of the estimates between defenders.
    pub peers: LinkLoss,
    /// The loss of the navigation broadcast, per defender.
    pub broadcast: LinkLoss,
    /// Each link's delay.
    pub delay: LinkDelay,
}

impl LossyLinks {
    /// Bernoulli loss with probability `rate` on every link at every step, seeded by `seed`
    /// (what `herd run --loss rate` injects); lossless for a rate of 0. The broadcast
    /// arrives and nothing is late.
    pub fn bernoulli(rate: f64, seed: u64) -> Self {
        Self { peers: bernoulli(rate, seed), broadcast: LinkLoss::lossless(), delay: LinkDelay::NONE }
    }

    /// The navigation broadcast lost too, with probability `rate` per defender and step
    /// (what `herd run --broadcast-loss rate` injects).
    pub fn with_broadcast_loss(self, rate: f64, seed: u64) -> Self {
        Self { broadcast: bernoulli(rate, seed), ..self }
    }

    /// The links of a run's faults: its packet loss, broadcast loss and link delay.
    pub fn of(faults: &FaultPlan) -> Self {
        Self {
            peers: faults.link_loss().clone(),
            broadcast: faults.broadcast_loss().clone(),
            delay: faults.link_delay(),
        }
    }
}

fn bernoulli(rate: f64, seed: u64) -> LinkLoss {
    let model = if rate > 0.0 { LossModel::Bernoulli { rate } } else { LossModel::Lossless };
    LinkLoss::new(model, seed, StepWindow::ALWAYS)
}

impl LinkDelivery for LossyLinks {
    fn delivered(&mut self, step: u32, from: usize, to: usize) -> bool {
        self.peers.delivered(u64::from(step), from, to)
    }

    fn broadcast_delivered(&mut self, step: u32, to: usize) -> bool {
        self.broadcast.delivered(u64::from(step), BROADCAST_SENDER, to)
    }

    fn delay_steps(&self, from: usize, to: usize) -> u32 {
        self.delay.steps(from, to)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn in_process_links_drop_what_a_receiver_side_link_loss_drops() {
        let loss = LinkLoss::new(LossModel::Bernoulli { rate: 0.4 }, 3, StepWindow::ALWAYS);
        let mut links = LossyLinks { peers: loss.clone(), ..LossyLinks::bernoulli(0.0, 0) };
        let mut receiver = loss;
        let mut dropped = 0;
        for k in 0..200_u32 {
            let a = links.delivered(k, 2, 5);
            assert_eq!(a, receiver.delivered(u64::from(k), 2, 5), "step {k}");
            dropped += u32::from(!a);
        }
        assert!((40..120).contains(&dropped), "{dropped} of 200 dropped at p = 0.4");
    }

    #[test]
    fn the_broadcast_is_lost_per_defender_apart_from_the_peer_links() {
        let mut links = LossyLinks::bernoulli(0.5, 7).with_broadcast_loss(0.5, 7);
        let broadcast: Vec<bool> = (0..200).map(|k| links.broadcast_delivered(k, 3)).collect();
        let peer: Vec<bool> = (0..200).map(|k| links.delivered(k, 0, 3)).collect();
        assert_ne!(broadcast, peer, "the broadcast has its own stream");
        let lost = broadcast.iter().filter(|d| !**d).count();
        assert!((60..140).contains(&lost), "{lost} of 200 broadcasts lost at p = 0.5");
        let other: Vec<bool> = (0..200).map(|k| links.broadcast_delivered(k, 4)).collect();
        assert_ne!(broadcast, other, "each defender misses its own broadcasts");
    }
}
