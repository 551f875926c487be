//! What the defenders of one in-process team compute alike in a step, computed once.
//!
//! A defender's deployment, its guiding-phase rate and its slot frames are pure functions
//! of its estimate θ_i, its guiding shape and the step's observation. A team that
//! negotiates without faults from equal start estimates holds one θ for every defender
//! (each consensus difference is exactly zero), so at N = 50 the World used to evaluate the
//! same transfer, the same 360-candidate velocity obstacle and the same slot sines and
//! cosines 50 times a step. [`SharedWork`] keeps the last defender's inputs and results and
//! gives them to the next defender whose inputs are the same to the last bit; any other
//! defender computes its own. The results are therefore exactly those each defender
//! computes alone, as it does in its process of the constellation.

use crate::formation::slots::SlotFrame;
use crate::formation::{Deployment, Formation, FormationRate};
use crate::math::Real;

use super::phase::Phase;
use super::stages::{self, GuidingShape, MissionContext, Observation};

/// θ (5), the swarm radius, the guiding shape's flag and radius, the re-opening's flag,
/// gap, toward and meet (6).
const INPUT_WORDS: usize = 14;

/// The inputs of one defender's deployment ([`stages::deployment_of`]).
#[derive(Clone, Copy, Debug)]
struct DeploymentInputs {
    theta: Formation,
    swarm_radius: Real,
    guiding: Option<GuidingShape>,
}

impl DeploymentInputs {
    /// The numbers that decide the deployment, as bits (a `None` guiding shape and a
    /// `None` re-opening are told apart by a flag).
    fn bits(&self) -> [u64; INPUT_WORDS] {
        let mut bits = [0u64; INPUT_WORDS];
        for (b, v) in bits.iter_mut().zip(self.theta.to_array()) {
            *b = v.to_bits();
        }
        bits[5] = self.swarm_radius.to_bits();
        if let Some(shape) = self.guiding {
            bits[6] = 1;
            bits[7] = shape.swarm_radius.to_bits();
            if let Some(r) = shape.reopened {
                bits[8] = 1;
                bits[9] = r.gap.to_bits();
                bits[10] = r.toward.x.to_bits();
                bits[11] = r.toward.y.to_bits();
                bits[12] = r.meet.x.to_bits();
                bits[13] = r.meet.y.to_bits();
            }
        }
        bits
    }

    fn deployment(&self, ctx: &MissionContext) -> Deployment {
        stages::deployment_of(&self.theta, self.swarm_radius, self.guiding.as_ref(), ctx.team_size, &ctx.model)
    }
}

/// One remembered result and the bits of the inputs it was computed from.
#[derive(Clone, Copy, Debug)]
struct Remembered<T> {
    inputs: [u64; INPUT_WORDS],
    value: T,
}

/// The work a team's defenders share within one step (one observation): make one per
/// step, pass it to every defender's [`decide_in_team`](super::DefenderStage::decide_in_team)
/// and then to every [`negotiate_in_team`](super::DefenderStage::negotiate_in_team).
#[derive(Clone, Debug, Default)]
pub struct SharedWork {
    /// The deployment of θ_i(k), and its guiding rate in the guiding phase.
    before: Option<Remembered<(Deployment, Option<FormationRate>)>>,
    /// The deployment of θ_i(k+1).
    after: Option<Remembered<Deployment>>,
    /// The slot frames of the latest two deployments asked for (θ_i(k)'s and θ_i(k+1)'s).
    frames: [Option<SlotFrame>; 2],
    /// Which of `frames` a new frame replaces: the one asked for first.
    oldest_frame: usize,
}

impl SharedWork {
    /// The deployment of θ_i(k) ([`stages::deployment_of`] with the observed swarm
    /// radius) and, in the guiding phase, the guiding rate for it ([`stages::guiding_rate`]
    /// toward [`stages::guiding_target`]).
    pub fn before(
        &mut self,
        theta: &Formation,
        guiding: Option<&GuidingShape>,
        observation: &Observation,
        ctx: &MissionContext,
    ) -> (Deployment, Option<FormationRate>) {
        let inputs =
            DeploymentInputs { theta: *theta, swarm_radius: observation.swarm.radius, guiding: guiding.copied() };
        let bits = inputs.bits();
        let guiding_phase = observation.phase == Phase::Guiding;
        if let Some(r) = self.before.filter(|r| same_bits(&r.inputs, &bits) && r.value.1.is_some() == guiding_phase) {
            return r.value;
        }
        let deployment = inputs.deployment(ctx);
        let rate = guiding_phase.then(|| {
            stages::guiding_rate(theta, &deployment, &observation.swarm, stages::guiding_target(guiding, ctx), ctx)
        });
        self.before = Some(Remembered { inputs: bits, value: (deployment, rate) });
        (deployment, rate)
    }

    /// The deployment of θ_i(k+1) ([`stages::deployment_of`]).
    pub fn deployment_after(
        &mut self,
        theta: &Formation,
        swarm_radius: Real,
        guiding: Option<&GuidingShape>,
        ctx: &MissionContext,
    ) -> Deployment {
        let inputs = DeploymentInputs { theta: *theta, swarm_radius, guiding: guiding.copied() };
        let bits = inputs.bits();
        match self.after {
            Some(r) if same_bits(&r.inputs, &bits) => r.value,
            _ => {
                let deployment = inputs.deployment(ctx);
                self.after = Some(Remembered { inputs: bits, value: deployment });
                deployment
            }
        }
    }

    /// Defender i's slot and slot velocity ([`stages::slot_target`]).
    pub fn slot_target(
        &mut self,
        i: usize,
        before: &Deployment,
        after: &Deployment,
        ctx: &MissionContext,
    ) -> (crate::math::Vec2, crate::math::Vec2) {
        let before = self.frame(before, ctx);
        let after = self.frame(after, ctx);
        stages::slot_target_in(i, &before, &after, ctx)
    }

    /// The slot frame of `deployment`, made once for the latest two deployments asked.
    fn frame(&mut self, deployment: &Deployment, ctx: &MissionContext) -> SlotFrame {
        let same = |f: &SlotFrame| {
            f.chain_start() == ctx.chain_start
                && same_bits(&deployment_bits(f.deployment()), &deployment_bits(deployment))
        };
        if let Some(frame) = self.frames.iter().flatten().find(|f| same(f)) {
            return *frame;
        }
        let frame = stages::slot_frame(deployment, ctx);
        self.frames[self.oldest_frame] = Some(frame);
        self.oldest_frame = 1 - self.oldest_frame;
        frame
    }
}

fn deployment_bits(d: &Deployment) -> [u64; 5] {
    [d.centroid.x, d.centroid.y, d.heading, d.chord, d.opening].map(Real::to_bits)
}

/// Whether two bit patterns are equal, by one pass of exclusive ors (which the compiler
/// vectorises; `==` on the arrays calls the C library's memcmp, a tenth of a team's
/// shared work at N = 50).
#[inline]
fn same_bits<const N: usize>(a: &[u64; N], b: &[u64; N]) -> bool {
    a.iter().zip(b).fold(0, |differ, (x, y)| differ | (x ^ y)) == 0
}
