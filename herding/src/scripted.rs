//! A hand-written formation strategy on the same five parameters as the learned policy:
//! the non-learned reference for every comparison. It is the "floor" variant of the
//! project's feasibility study: the closing ring never comes nearer p_p than L + R_c.
//!
//! ```text
//! HOLD   a deep concave arc (ζ 2.8, β π) whose bottom stands L = 4 m from p_p on the
//!        protected-to-swarm line; the field funnels the swarm into the pocket.
//! CLOSE  once every attacker is in the pocket and the swarm has settled: ζ -> 2.7,
//!        β -> β_max (past the closed polygon), the ring's far side 1 m beyond the
//!        rearmost attacker, and never closer to p_p than L + R_c (the floor).
//! RETRY  the loop closed with an attacker outside for 10 steps: back to HOLD.
//! ```
//!
//! Every rate is a proportional law clipped to the action box by the World:
//! φ̇ = 2 wrap(θ_u − φ), ζ̇ = 2 (ζ_t − ζ), β̇ = 3 (β_t − β), ṗ_c = (p_c,t − p_c) clipped to 1.5 m/s.
//! Each defender runs its own copy on its own θ_i, so the strategy is distributed.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::formation::arc::ArcGeometry;
use crate::formation::{Formation, FormationRate};
use crate::geometry::inside_polygon;
use crate::math::{Real, Vec2, bearing, clip_norm, heading_vector, rotate, unit, wrap_angle};
use crate::strings::Strings;
use crate::world::stages::deployment_of;
use crate::world::{DefenderStrategy, MissionContext, Observation};

/// The script's constants (the defaults are the feasibility study's tuned values).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScriptedConfig {
    /// ζ while holding, m (2.8).
    pub hold_chord: Real,
    /// β while holding, rad (π).
    pub hold_opening: Real,
    /// Standoff of the arc bottom from p_p while holding, m (4); also the floor of the closing ring.
    pub standoff: Real,
    /// ζ while closing, m (2.7, a 14 % margin to the 3.15 m string threshold).
    pub close_chord: Real,
    /// The ring's far side passes this far beyond the rearmost attacker, m (1.0).
    pub cover_margin: Real,
    /// Pocket test: how far inside the arc's radius every attacker must be, m (0.5).
    pub pocket_radial_margin: Real,
    /// Pocket test: how far inside the opening's half-angle every attacker must be, rad (0.15).
    pub pocket_angular_margin: Real,
    /// The swarm counts as settled when its mean velocity |v_att| is below this, m/s (0.6).
    /// (Individual attackers keep circulating inside the pocket: Eq. 1 has no damping, so
    /// the mean of their speeds stays near 2 m/s for minutes; their mean velocity settles.)
    pub settled_speed: Real,
    /// Steps with the loop closed and an attacker outside before re-opening (10).
    pub retry_after_steps: u32,
    /// Gain of the heading law φ̇ = k wrap(θ_u − φ), 1/s (2).
    pub heading_gain: Real,
    /// Gain of the chord law ζ̇ = k (ζ_t − ζ), 1/s (2).
    pub chord_gain: Real,
    /// Gain of the opening law β̇ = k (β_t − β), 1/s (3).
    pub opening_gain: Real,
    /// Gain of the centroid law ṗ_c = k (p_c,t − p_c), 1/s (1).
    pub centroid_gain: Real,
}

impl Default for ScriptedConfig {
    fn default() -> Self {
        Self {
            hold_chord: 2.8,
            hold_opening: PI,
            standoff: 4.0,
            close_chord: 2.7,
            cover_margin: 1.0,
            pocket_radial_margin: 0.5,
            pocket_angular_margin: 0.15,
            settled_speed: 0.6,
            retry_after_steps: 10,
            heading_gain: 2.0,
            chord_gain: 2.0,
            opening_gain: 3.0,
            centroid_gain: 1.0,
        }
    }
}

/// The script's mode for one defender.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScriptMode {
    /// Hold the deep concave arc in front of p_p and let the swarm settle into its pocket.
    Hold,
    /// Close the ring around the settled swarm.
    Close,
}

/// The scripted strategy (one mode and retry counter per defender).
#[derive(Clone, Debug)]
pub struct ScriptedStrategy {
    /// The script's constants.
    pub config: ScriptedConfig,
    context: Option<MissionContext>,
    modes: Vec<ScriptMode>,
    missed_closures: Vec<u32>,
    /// Closures that missed and were re-opened (counted by defender 0's copy).
    pub retries: u32,
    /// The team-wide "closed with an attacker outside" test of the latest step, computed
    /// once per observation rather than once per defender.
    closure_check: Option<(u32, bool)>,
}

impl ScriptedStrategy {
    /// A script with the constants `config`; every defender starts in [`ScriptMode::Hold`]
    /// at [`DefenderStrategy::reset`].
    pub fn new(config: ScriptedConfig) -> Self {
        Self { config, context: None, modes: Vec::new(), missed_closures: Vec::new(), retries: 0, closure_check: None }
    }

    /// The mode of defender `i`'s copy.
    pub fn mode(&self, i: usize) -> Option<ScriptMode> {
        self.modes.get(i).copied()
    }
}

impl Default for ScriptedStrategy {
    fn default() -> Self {
        Self::new(ScriptedConfig::default())
    }
}

impl DefenderStrategy for ScriptedStrategy {
    fn reset(&mut self, context: &MissionContext) {
        self.modes = vec![ScriptMode::Hold; context.team_size];
        self.missed_closures = vec![0; context.team_size];
        self.retries = 0;
        self.closure_check = None;
        self.context = Some(context.clone());
    }

    fn decide(&mut self, defender: usize, observation: &Observation, own: &Formation) -> FormationRate {
        let ctx = self.context.as_ref().expect("ScriptedStrategy::decide before reset");
        let cfg = &self.config;
        let n = ctx.team_size;
        let model = &ctx.model;
        let swarm = &observation.swarm;
        let protected = ctx.protected.centre;
        let toward_swarm = unit(swarm.centre - protected);

        let deployment = deployment_of(own, swarm.radius, None, n, model);
        let arc = ArcGeometry::of(&crate::formation::slots::realised(&deployment, n, model.slot_spacing), n);
        let facing = heading_vector(own.heading);
        let estimated: Vec<Vec2> = swarm.attackers.iter().map(|a| a.position).collect();

        // Mode switches.
        match self.modes[defender] {
            ScriptMode::Hold => {
                if swarm_in_pocket(&estimated, &arc, facing, deployment.opening, cfg)
                    && swarm.velocity.norm() < cfg.settled_speed
                {
                    self.modes[defender] = ScriptMode::Close;
                    self.missed_closures[defender] = 0;
                }
            }
            ScriptMode::Close => {
                let missed = match self.closure_check {
                    Some((step, missed)) if step == observation.step => missed,
                    _ => {
                        let missed = closed_with_attacker_outside(observation, &estimated, model.effective_barrier());
                        self.closure_check = Some((observation.step, missed));
                        missed
                    }
                };
                if missed {
                    self.missed_closures[defender] += 1;
                    if self.missed_closures[defender] >= cfg.retry_after_steps {
                        self.modes[defender] = ScriptMode::Hold;
                        self.missed_closures[defender] = 0;
                        if defender == 0 {
                            self.retries += 1;
                        }
                    }
                } else {
                    self.missed_closures[defender] = 0;
                }
            }
        }

        // Targets of the mode.
        let (chord_target, opening_target, centroid_target) = match self.modes[defender] {
            ScriptMode::Hold => {
                let bottom = protected + toward_swarm * cfg.standoff;
                let target = bottom + facing * (arc.radius * (1.0 - arc.shape_factor));
                (cfg.hold_chord, cfg.hold_opening, target)
            }
            ScriptMode::Close => {
                let closed_radius = cfg.close_chord / (2.0 * (PI / n as Real).sin());
                // Formation frame: origin p_p, x along φ.
                let local: Vec<Vec2> = estimated.iter().map(|&a| rotate(a - protected, -own.heading)).collect();
                let (x_min, x_max) = min_max(local.iter().map(|p| p.x));
                let (y_min, y_max) = min_max(local.iter().map(|p| p.y));
                let x_mid = 0.5 * (x_min + x_max);
                let cover = x_max - (closed_radius - cfg.cover_margin);
                let floor = cfg.standoff + closed_radius;
                let x_c = x_mid.max(cover).max(floor);
                let y_c = 0.5 * (y_min + y_max);
                let ring_centre = protected + rotate(Vec2::new(x_c, y_c), own.heading);
                let target = ring_centre - facing * (arc.radius * arc.shape_factor);
                (cfg.close_chord, model.formation_bounds.opening_max, target)
            }
        };

        let centroid_velocity =
            clip_norm((centroid_target - own.centroid) * cfg.centroid_gain, model.action_bounds.centroid_speed);
        FormationRate {
            centroid_velocity: rotate(centroid_velocity, -own.heading),
            heading_rate: cfg.heading_gain * wrap_angle(bearing(toward_swarm) - own.heading),
            chord_rate: cfg.chord_gain * (chord_target - own.chord),
            opening_rate: cfg.opening_gain * (opening_target - own.opening),
        }
    }
}

/// All strings of the observed defenders exist, but some estimated attacker is outside their polygon.
fn closed_with_attacker_outside(observation: &Observation, estimated: &[Vec2], barrier: Real) -> bool {
    let positions: Vec<Vec2> = observation.defenders.iter().map(|d| d.position).collect();
    Strings::of(&positions, barrier).closed_loop() && !estimated.iter().all(|&a| inside_polygon(a, &positions))
}

/// Every attacker is in the pocket: within R − margin of the arc centre, and at an
/// angle about the centre, measured from −e(φ), below β/2 − margin.
fn swarm_in_pocket(attackers: &[Vec2], arc: &ArcGeometry, facing: Vec2, opening: Real, cfg: &ScriptedConfig) -> bool {
    let back = -facing;
    attackers.iter().all(|&a| {
        let rel = a - arc.centre;
        let r = rel.norm();
        let angle = if r < 1e-9 { 0.0 } else { (rel.dot(&back) / r).clamp(-1.0, 1.0).acos() };
        r < arc.radius - cfg.pocket_radial_margin && angle < opening / 2.0 - cfg.pocket_angular_margin
    })
}

fn min_max(values: impl Iterator<Item = Real>) -> (Real, Real) {
    values.fold((Real::INFINITY, Real::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Robot;
    use crate::math::vec2;
    use crate::scenario::{HiddenSource, InitKind, Scenario};
    use crate::sensing::SwarmEstimate;
    use crate::world::{PerfectLinks, Phase, START_STREAM, World, WorldOptions, mission_rng};

    fn context() -> MissionContext {
        let scenario = Scenario::builtin("train").unwrap();
        let start = scenario.sample_start(&mut mission_rng(1, START_STREAM), None, None);
        MissionContext::of(&scenario, &start)
    }

    /// N defenders on a circle of `radius` about `centre`, and one attacker at `attacker`.
    fn ring(n: usize, centre: Vec2, radius: Real, attacker: Vec2, step: u32) -> Observation {
        let defenders = (0..n)
            .map(|i| {
                let a = 2.0 * PI * i as Real / n as Real;
                Robot { position: centre + radius * vec2(a.cos(), a.sin()), velocity: Vec2::zeros() }
            })
            .collect();
        let estimate = Robot { position: attacker, velocity: Vec2::zeros() };
        Observation {
            step,
            defenders,
            swarm: SwarmEstimate { attackers: vec![estimate], centre: attacker, velocity: Vec2::zeros(), radius: 0.0 },
            surrounded: false,
            phase: Phase::Defending,
        }
    }

    #[test]
    fn holding_steers_each_parameter_by_its_proportional_law() {
        let ctx = context();
        let mut script = ScriptedStrategy::default();
        script.reset(&ctx);
        assert_eq!(
            (script.mode(0), script.mode(7), script.mode(8)),
            (Some(ScriptMode::Hold), Some(ScriptMode::Hold), None)
        );
        // The swarm due east of p_p, far outside any pocket.
        let observed = ring(8, vec2(30.0, 0.0), 2.0, vec2(30.0, 0.0), 0);
        let own = Formation { centroid: vec2(5.0, 1.0), heading: 0.3, chord: 2.0, opening: 2.0 };
        let rate = script.decide(0, &observed, &own);
        let cfg = ScriptedConfig::default();
        assert!((rate.heading_rate - cfg.heading_gain * -0.3).abs() < 1e-12, "{rate:?}");
        assert!((rate.chord_rate - cfg.chord_gain * (cfg.hold_chord - 2.0)).abs() < 1e-12, "{rate:?}");
        assert!((rate.opening_rate - cfg.opening_gain * (cfg.hold_opening - 2.0)).abs() < 1e-12, "{rate:?}");
        assert!(rate.centroid_velocity.norm() <= ctx.model.action_bounds.centroid_speed + 1e-12);
        assert_eq!(script.mode(0), Some(ScriptMode::Hold));
    }

    #[test]
    fn a_closed_loop_with_an_attacker_outside_reopens_after_ten_steps() {
        let ctx = context();
        let mut script = ScriptedStrategy::default();
        script.reset(&ctx);
        script.modes = vec![ScriptMode::Close; 8];
        let own = Formation { centroid: vec2(10.0, 0.0), heading: 0.0, chord: 2.7, opening: 5.0 };
        // A ring of 8 with 2.3 m sides (strings exist) and the attacker 10 m outside it.
        for step in 0..9 {
            script.decide(0, &ring(8, vec2(10.0, 0.0), 3.0, vec2(25.0, 0.0), step), &own);
            assert_eq!(script.mode(0), Some(ScriptMode::Close), "step {step}");
        }
        script.decide(0, &ring(8, vec2(10.0, 0.0), 3.0, vec2(25.0, 0.0), 9), &own);
        assert_eq!((script.mode(0), script.retries), (Some(ScriptMode::Hold), 1));
        // With the attacker inside, a closed loop is what closing is for: no reopening.
        let mut script = ScriptedStrategy::default();
        script.reset(&ctx);
        script.modes = vec![ScriptMode::Close; 8];
        for step in 0..20 {
            script.decide(0, &ring(8, vec2(10.0, 0.0), 3.0, vec2(10.5, 0.0), step), &own);
        }
        assert_eq!((script.mode(0), script.retries), (Some(ScriptMode::Close), 0));
    }

    #[test]
    fn in_a_mission_the_script_holds_then_closes_before_the_loop_is_surrounded() {
        let scenario = Scenario::builtin_with("train", &["model.sensing.profile=\"off\"".to_string()]).unwrap();
        let start =
            scenario.sample_start(&mut mission_rng(2, START_STREAM), Some(InitKind::Front), Some(HiddenSource::Fixed));
        let mut world =
            World::new(&scenario, start, 2, WorldOptions { end_on_surround: true, ..WorldOptions::default() });
        let mut script = ScriptedStrategy::default();
        script.reset(&world.context);
        let mut modes = Vec::new();
        while world.outcome.is_none() {
            world.step(&mut script, &mut PerfectLinks);
            modes.push(script.mode(0).unwrap());
        }
        assert_eq!(world.outcome, Some(crate::world::Outcome::Surrounded));
        let first_close = modes.iter().position(|&m| m == ScriptMode::Close).expect("the script closed");
        assert!(first_close > 0 && modes[..first_close].iter().all(|&m| m == ScriptMode::Hold), "held first");
        assert!(first_close < modes.len(), "closed before the surround at step {}", modes.len());
    }
}
