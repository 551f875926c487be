//! The lab's units (SPEC.md §10): a lab scene is a simulation scene seen through a length
//! and a speed scale, so that the policy, which was trained at simulation scale, sees
//! simulation-scale quantities and the robots move at TurtleBot3 speeds.
//!
//! ```text
//! lab length = s_L · simulation length          (s_L = 0.1)
//! lab speed  = s_v · simulation speed           (s_v = v_d,lab / v_d,sim = 0.15 / 2.0)
//! lab time   = (s_L / s_v) · simulation time    (1/15 s of the lab = 0.05 s simulated)
//! lab rate   = (s_v / s_L) · simulation rate    (angles are unchanged)
//! ```
//!
//! The world runs in simulation units throughout (the scenario file holds simulation
//! lengths, the unicycle bounds of its `[plant]` are given in lab units and converted
//! here); outputs meant for the lab (Fig. 11) are converted back with [`LabScale::length`]
//! and friends. Because every length and every speed is scaled together, a lab mission is
//! exactly the simulated one, read in other units.

use crate::dynamics::Robot;
use crate::geometry::Disk;
use crate::math::{Real, Vec2};
use crate::plant::UnicycleLimits;
use crate::scenario::InitialState;
use crate::world::StepRecord;

/// The mapping between the lab's units and the simulation's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabScale {
    /// s_L: lab metres per simulation metre (0.1).
    pub length: Real,
    /// s_v: lab speed per simulation speed (v_d,lab / v_d,sim = 0.075).
    pub speed: Real,
}

impl LabScale {
    /// Lab seconds per simulated second, s_L / s_v.
    pub fn time(&self) -> Real {
        self.length / self.speed
    }

    /// A simulation length in lab metres.
    pub fn length_in_lab(&self, simulation: Real) -> Real {
        simulation * self.length
    }

    /// A simulation speed in lab m/s.
    pub fn speed_in_lab(&self, simulation: Real) -> Real {
        simulation * self.speed
    }

    /// A simulated duration in lab seconds.
    pub fn seconds_in_lab(&self, simulation: Real) -> Real {
        simulation * self.time()
    }

    /// A lab duration (the control period, 1/15 s) in simulated seconds.
    pub fn seconds_simulated(&self, lab: Real) -> Real {
        lab / self.time()
    }

    /// Unicycle bounds given in lab units (TurtleBot3: 0.15 m/s, 0.8 rad/s) in simulation
    /// units: speeds divided by s_v, turning rates multiplied by s_L / s_v.
    pub fn unicycle_simulated(&self, lab: &UnicycleLimits) -> UnicycleLimits {
        UnicycleLimits { v_max: lab.v_max / self.speed, omega_max: lab.omega_max * self.time() }
    }
}

/// What a lab reading of the simulated mission shows: positions, distances and speeds in
/// the lab's units, for figures and tables (Fig. 11). Angles, counts and flags are kept.
impl LabScale {
    /// A simulation position (about the simulation origin) in lab metres.
    pub fn point_in_lab(&self, p: Vec2) -> Vec2 {
        p * self.length
    }

    /// A disk in lab metres.
    pub fn disk_in_lab(&self, d: &Disk) -> Disk {
        Disk { centre: self.point_in_lab(d.centre), radius: self.length_in_lab(d.radius) }
    }

    fn robot_in_lab(&self, r: &Robot) -> Robot {
        Robot { position: self.point_in_lab(r.position), velocity: r.velocity * self.speed }
    }

    /// A start in lab units (robots, safe area and obstacles; θ keeps policy scale).
    pub fn start_in_lab(&self, start: &InitialState) -> InitialState {
        InitialState {
            defenders: start.defenders.iter().map(|r| self.robot_in_lab(r)).collect(),
            attackers: start.attackers.iter().map(|r| self.robot_in_lab(r)).collect(),
            safe: self.disk_in_lab(&start.safe),
            obstacles: start.obstacles.iter().map(|o| self.disk_in_lab(o)).collect(),
            groups: start
                .groups
                .iter()
                .map(|g| crate::scenario::GroupStart { safe: self.disk_in_lab(&g.safe), ..g.clone() })
                .collect(),
            ..start.clone()
        }
    }

    /// A step's record in lab units: positions, slots, velocities and the distances
    /// D_P, D_S, the swarm radius, the closest defender pair and the tracking error.
    /// The estimates θ_i and rates stay at policy scale (what the policy saw).
    pub fn record_in_lab(&self, record: &StepRecord) -> StepRecord {
        let points = |v: &[Vec2]| v.iter().map(|&p| self.point_in_lab(p)).collect::<Vec<_>>();
        let speeds = |v: &[Vec2]| v.iter().map(|&u| u * self.speed).collect::<Vec<_>>();
        let mut lab = record.clone();
        lab.defenders = points(&record.defenders);
        lab.defender_velocities = speeds(&record.defender_velocities);
        lab.attackers = points(&record.attackers);
        lab.attacker_velocities = speeds(&record.attacker_velocities);
        lab.estimated_attackers = points(&record.estimated_attackers);
        lab.slots = points(&record.slots);
        lab.true_swarm_centre = self.point_in_lab(record.true_swarm_centre);
        lab.true_swarm_radius = self.length_in_lab(record.true_swarm_radius);
        lab.distance_to_protected = self.length_in_lab(record.distance_to_protected);
        lab.distance_to_safe = self.length_in_lab(record.distance_to_safe);
        lab.min_defender_distance = self.length_in_lab(record.min_defender_distance);
        lab.tracking_error = self.length_in_lab(record.tracking_error);
        lab
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_turtlebot_lab_is_the_simulation_at_a_tenth_of_the_length_and_three_quarters_the_time_rate() {
        let lab = LabScale { length: 0.1, speed: 0.15 / 2.0 };
        let defenders = lab.unicycle_simulated(&UnicycleLimits { v_max: 0.15, omega_max: 0.8 });
        assert!((defenders.v_max - 2.0).abs() < 1e-12, "the defenders' simulation speed v_d");
        assert!((defenders.omega_max - 0.8 * 4.0 / 3.0).abs() < 1e-12);
        assert!((lab.seconds_simulated(1.0 / 15.0) - 0.05).abs() < 1e-12, "15 Hz in the lab is dt = 0.05 s");
        assert!((lab.length_in_lab(30.0) - 3.0).abs() < 1e-12);
        assert!((lab.speed_in_lab(2.5) - 0.1875).abs() < 1e-12);
        // A displacement at a speed over a time is the same in both units.
        let (sim_speed, sim_time) = (1.7, 3.0);
        let lab_distance = lab.speed_in_lab(sim_speed) * lab.seconds_in_lab(sim_time);
        assert!((lab_distance - lab.length_in_lab(sim_speed * sim_time)).abs() < 1e-12);
    }

    #[test]
    fn a_lab_scene_runs_in_simulation_units_and_reads_in_lab_metres() {
        use crate::scenario::Scenario;
        use crate::world::{PerfectLinks, START_STREAM, World, WorldOptions, mission_rng};
        let scenario = Scenario::builtin("lab-6v2").unwrap();
        let lab = scenario.lab.expect("a lab scene");
        assert!((lab.length - 0.1).abs() < 1e-12 && (lab.speed - 0.075).abs() < 1e-12);
        assert!((scenario.model.dt - 0.05).abs() < 1e-9, "15 Hz in the lab");
        let start = scenario.sample_start(&mut mission_rng(3, START_STREAM), None, None);
        let mut world = World::new(&scenario, start.clone(), 3, WorldOptions::default());
        let mut strategy = crate::scripted::ScriptedStrategy::default();
        crate::world::DefenderStrategy::reset(&mut strategy, &world.context);
        let mut fastest: Real = 0.0;
        for _ in 0..200 {
            let record = world.step(&mut strategy, &mut PerfectLinks).clone();
            let in_lab = lab.record_in_lab(&record);
            for v in &in_lab.defender_velocities {
                fastest = fastest.max(v.norm());
            }
            assert!((in_lab.defenders[0] - record.defenders[0] * 0.1).norm() < 1e-12);
        }
        assert!(fastest <= 0.15 + 1e-9, "a TurtleBot's 0.15 m/s: {fastest}");
        assert!(fastest > 0.1, "the defenders drove: {fastest}");
        let lab_start = lab.start_in_lab(&start);
        assert!((lab_start.safe.radius - 0.2).abs() < 1e-12, "the safe area is 0.2 m across in the lab");
    }
}
