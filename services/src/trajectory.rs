//! `trajectory.csv` of a constellation run: one row per step with the true robots
//! (positions and velocities), the estimates the defenders decided from, θ_i(k+1), the
//! slots and the outcome flags. Numbers are written in Rust's shortest round-trip form,
//! so parsing a row gives back the exact `f64` bits: the equivalence test compares the
//! constellation's file with the rows of the in-process [`World`] character for character.
//!
//! Columns for N defenders and M attackers: `step, phase, d{i}_x, d{i}_y, d{i}_vx, d{i}_vy`,
//! `a{j}_x, a{j}_y, a{j}_vx, a{j}_vy`, `est{j}_x, est{j}_y`, `theta{i}_x, theta{i}_y,
//! theta{i}_phi, theta{i}_zeta, theta{i}_beta`, `slot{i}_x, slot{i}_y`, `D_S, D_P,
//! min_defender_distance, tracking_error, surrounded_flag, surrounded, breach`.

use std::fmt::Write;

use herding::dynamics::Robot;
use herding::formation::Formation;
use herding::geometry::Disk;
use herding::math::Vec2;
use herding::metrics::{distance_to_protected, distance_to_safe, min_pairwise_distance, tracking_error};
use herding::sensing::SwarmEstimate;
use herding::world::{Phase, StepRecord, World};

/// The state after one step, as the plant knows it.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectoryRow<'a> {
    /// Steps taken (1 after the first step).
    pub step: u32,
    pub phase: Phase,
    pub defenders: &'a [Robot],
    pub attackers: &'a [Robot],
    /// The estimated attacker positions the defenders decided from.
    pub estimated: &'a [Vec2],
    /// θ_i(k+1).
    pub estimates: &'a [Formation],
    /// p_i*(k+1).
    pub slots: &'a [Vec2],
    pub surrounded_flag: bool,
    pub surrounded: bool,
    pub breach: bool,
}

/// The header for `defenders` defenders and `attackers` attackers.
pub fn header(defenders: usize, attackers: usize) -> String {
    let mut c: Vec<String> = vec!["step".into(), "phase".into()];
    for i in 0..defenders {
        c.extend(["x", "y", "vx", "vy"].map(|p| format!("d{i}_{p}")));
    }
    for j in 0..attackers {
        c.extend(["x", "y", "vx", "vy"].map(|p| format!("a{j}_{p}")));
    }
    for j in 0..attackers {
        c.extend(["x", "y"].map(|p| format!("est{j}_{p}")));
    }
    for i in 0..defenders {
        c.extend(["x", "y", "phi", "zeta", "beta"].map(|p| format!("theta{i}_{p}")));
    }
    for i in 0..defenders {
        c.extend(["x", "y"].map(|p| format!("slot{i}_{p}")));
    }
    c.extend(
        ["D_S", "D_P", "min_defender_distance", "tracking_error", "surrounded_flag", "surrounded", "breach"]
            .map(String::from),
    );
    c.join(",")
}

impl TrajectoryRow<'_> {
    /// The CSV line (no line end); `protected` and `safe` give D_P and D_S.
    pub fn render(&self, protected: &Disk, safe: &Disk) -> String {
        let mut line = String::with_capacity(2048);
        let mut put = |v: &dyn std::fmt::Display| {
            if !line.is_empty() {
                line.push(',');
            }
            write!(line, "{v}").expect("writing to a String cannot fail");
        };
        put(&self.step);
        put(&self.phase.code());
        for r in self.defenders.iter().chain(self.attackers) {
            for v in [r.position.x, r.position.y, r.velocity.x, r.velocity.y] {
                put(&v);
            }
        }
        for p in self.estimated {
            put(&p.x);
            put(&p.y);
        }
        for t in self.estimates {
            for v in t.to_array() {
                put(&v);
            }
        }
        for s in self.slots {
            put(&s.x);
            put(&s.y);
        }
        let defenders: Vec<Vec2> = self.defenders.iter().map(|d| d.position).collect();
        let attackers: Vec<Vec2> = self.attackers.iter().map(|a| a.position).collect();
        put(&distance_to_safe(SwarmEstimate::exact(self.attackers).centre, safe));
        put(&distance_to_protected(&attackers, protected));
        put(&min_pairwise_distance(&defenders));
        put(&tracking_error(&defenders, self.slots));
        put(&u8::from(self.surrounded_flag));
        put(&u8::from(self.surrounded));
        put(&u8::from(self.breach));
        line
    }
}

/// The row of the in-process `world` right after the step that produced `record`
/// (the reference of the equivalence test).
pub fn world_row(world: &World, record: &StepRecord) -> String {
    let estimates = world.estimates();
    TrajectoryRow {
        step: record.step,
        phase: record.phase,
        defenders: &world.defenders,
        attackers: &world.attackers,
        estimated: &record.estimated_attackers,
        estimates: &estimates,
        slots: &record.slots,
        surrounded_flag: record.surrounded_flag,
        surrounded: record.surrounded,
        breach: record.breach,
    }
    .render(&world.context.protected, &world.context.safe)
}

#[cfg(test)]
mod tests {
    use super::*;
    use herding::math::vec2;

    #[test]
    fn row_round_trips_every_f64_exactly_and_matches_the_header() {
        let d = [Robot { position: vec2(0.1 + 0.2, 1.0 / 3.0), velocity: vec2(-1e-300, 2.5) }; 2];
        let a = [Robot { position: vec2(7.0, 8.0), velocity: vec2(0.0, 0.0) }];
        let theta = Formation { centroid: vec2(1.0, 2.0), heading: std::f64::consts::PI, chord: 3.0, opening: 1.25 };
        let row = TrajectoryRow {
            step: 3,
            phase: Phase::Guiding,
            defenders: &d,
            attackers: &a,
            estimated: &[vec2(7.5, 8.5)],
            estimates: &[theta, theta],
            slots: &[vec2(0.0, 0.0), vec2(1.0, 0.0)],
            surrounded_flag: true,
            surrounded: false,
            breach: false,
        };
        let disk = Disk { centre: vec2(0.0, 0.0), radius: 1.0 };
        let line = row.render(&disk, &disk);
        let values: Vec<&str> = line.split(',').collect();
        assert_eq!(values.len(), header(2, 1).split(',').count());
        assert_eq!(values[0], "3");
        assert_eq!(values[1], "1");
        assert_eq!(values[2].parse::<f64>().unwrap().to_bits(), (0.1_f64 + 0.2).to_bits());
        assert_eq!(values[3].parse::<f64>().unwrap().to_bits(), (1.0_f64 / 3.0).to_bits());
        assert_eq!(values[4].parse::<f64>().unwrap().to_bits(), (-1e-300_f64).to_bits());
    }
}
