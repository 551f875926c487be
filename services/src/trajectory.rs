//! `trajectory.csv`, one schema for `herd sim` and `herd run`: one row per step, rendered
//! from the step's [`StepRecord`] (which the in-process World and the plant process measure
//! the same way), so that a simulation and a run can be compared column by column.
//! Numbers are written in Rust's shortest round-trip form, so parsing a row gives back the
//! exact `f64` bits: the equivalence test compares a lockstep run's file with the rows of
//! the in-process World character for character.
//!
//! Columns, for N defenders and M attackers (i < N, j < M):
//! ```text
//! step, time_s, phase                       phase 0 defending, 1 guiding
//! d{i}_x, d{i}_y, d{i}_vx, d{i}_vy          true defenders after the step
//! a{j}_x, a{j}_y, a{j}_vx, a{j}_vy          true attackers after the step
//! est{j}_x, est{j}_y                        the estimates the defenders decided from
//! theta{i}_x, _y, _phi, _zeta, _beta        θ_i(k+1)
//! slot{i}_x, slot{i}_y                      p_i*(k+1)
//! D_S, D_P, S_R                             S_R = φ_nea / 2π
//! consensus_x, _y, _phi, _zeta, _beta       D_σ per parameter
//! min_defender_distance, tracking_error, strings (how many exist),
//! surrounded_flag, surrounded, breach, barrier_crossings
//! ```

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use herding::world::{MissionContext, StepRecord};

/// The header for `defenders` defenders and `attackers` attackers.
pub fn header(defenders: usize, attackers: usize) -> String {
    let mut c: Vec<String> = ["step", "time_s", "phase"].map(String::from).to_vec();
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
    c.extend(["D_S", "D_P", "S_R"].map(String::from));
    c.extend(["x", "y", "phi", "zeta", "beta"].map(|p| format!("consensus_{p}")));
    c.extend(
        [
            "min_defender_distance",
            "tracking_error",
            "strings",
            "surrounded_flag",
            "surrounded",
            "breach",
            "barrier_crossings",
        ]
        .map(String::from),
    );
    c.join(",")
}

/// The CSV line of one step (no line end); `dt` converts steps to seconds.
pub fn row(record: &StepRecord, dt: f64) -> String {
    row_of(record, dt, record.attackers.len())
}

/// [`row`] with the columns of `attackers` attackers: a step whose record holds fewer (a
/// later swarm that has not appeared yet, SPEC.md §11 pattern-seq) leaves the cells of the
/// missing ones empty, and so do the estimates of attackers the defenders do not see yet.
fn row_of(record: &StepRecord, dt: f64, attackers: usize) -> String {
    let mut line = String::with_capacity(2048);
    let mut put = |v: &dyn std::fmt::Display| {
        if !line.is_empty() {
            line.push(',');
        }
        write!(line, "{v}").expect("writing to a String cannot fail");
    };
    put(&record.step);
    put(&(f64::from(record.step) * dt));
    put(&record.phase.code());
    let robots = |positions: &[herding::math::Vec2], velocities: &[herding::math::Vec2]| {
        positions.iter().zip(velocities).flat_map(|(p, v)| [p.x, p.y, v.x, v.y]).collect::<Vec<f64>>()
    };
    for v in robots(&record.defenders, &record.defender_velocities) {
        put(&v);
    }
    for v in robots(&record.attackers, &record.attacker_velocities) {
        put(&v);
    }
    for _ in record.attackers.len()..attackers {
        for _ in 0..4 {
            put(&"");
        }
    }
    for p in &record.estimated_attackers {
        put(&p.x);
        put(&p.y);
    }
    for _ in record.estimated_attackers.len()..attackers {
        put(&"");
        put(&"");
    }
    for theta in &record.estimates {
        for v in theta.to_array() {
            put(&v);
        }
    }
    for s in &record.slots {
        put(&s.x);
        put(&s.y);
    }
    put(&record.distance_to_safe);
    put(&record.distance_to_protected);
    put(&(record.non_escape_angle / (2.0 * PI)));
    for v in record.consensus_error {
        put(&v);
    }
    put(&record.min_defender_distance);
    put(&record.tracking_error);
    put(&record.strings.iter().filter(|&&s| s).count());
    put(&u8::from(record.surrounded_flag));
    put(&u8::from(record.surrounded));
    put(&u8::from(record.breach));
    put(&record.barrier_crossings);
    line
}

/// The whole file of `records`: header and one row per record, each with the columns of
/// `attackers` attackers (empty cells for those a step does not hold yet).
pub fn render(records: &[StepRecord], defenders: usize, attackers: usize, dt: f64) -> String {
    let mut text = header(defenders, attackers);
    text.push('\n');
    for record in records {
        text.push_str(&row_of(record, dt, attackers));
        text.push('\n');
    }
    text
}

/// Writes `trajectory.csv` row by row as a mission runs (the plant process).
pub struct TrajectoryWriter {
    path: PathBuf,
    out: BufWriter<File>,
    dt: f64,
}

impl TrajectoryWriter {
    /// Creates the file at `path` with the header of the mission `ctx` against `attackers`
    /// attackers.
    pub fn create(path: &Path, ctx: &MissionContext, attackers: usize) -> Result<Self> {
        let file = File::create(path).with_context(|| format!("cannot write {}", path.display()))?;
        let mut writer = Self { path: path.to_path_buf(), out: BufWriter::new(file), dt: ctx.model.dt };
        writeln!(writer.out, "{}", header(ctx.team_size, attackers))
            .with_context(|| format!("cannot write {}", writer.path.display()))?;
        Ok(writer)
    }

    /// Appends the row of `record`.
    pub fn write(&mut self, record: &StepRecord) -> Result<()> {
        writeln!(self.out, "{}", row(record, self.dt)).with_context(|| format!("cannot write {}", self.path.display()))
    }

    /// Flushes the file.
    pub fn finish(mut self) -> Result<()> {
        self.out.flush().with_context(|| format!("cannot write {}", self.path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use herding::formation::{Formation, FormationRate};
    use herding::math::vec2;
    use herding::sensing::SwarmEstimate;
    use herding::world::Phase;

    /// A record of 2 defenders and 1 attacker with distinct, hand-chosen values.
    fn sample_record(step: u32) -> StepRecord {
        let theta = Formation { centroid: vec2(1.5, -2.0), heading: 0.25, chord: 2.0, opening: 1.5 };
        StepRecord {
            step,
            phase: Phase::Guiding,
            defenders: vec![vec2(0.1 + 0.2, 1.0 / 3.0), vec2(3.0, 4.0)],
            defender_velocities: vec![vec2(-1e-300, 2.5), vec2(0.0, 0.0)],
            attackers: vec![vec2(10.0, 11.0)],
            attacker_velocities: vec![vec2(-1.0, 0.5)],
            estimated_attackers: vec![vec2(10.5, 11.5)],
            estimates: vec![theta, theta],
            rates: vec![FormationRate::default(); 2],
            slots: vec![vec2(1.0, 2.0), vec2(3.0, 4.5)],
            strings: vec![true, false],
            true_swarm_centre: vec2(10.0, 11.0),
            true_swarm_radius: 0.0,
            estimated_swarm: SwarmEstimate::default(),
            non_escape_angle: PI,
            distance_to_protected: 7.0,
            distance_to_safe: 8.0,
            consensus_error: [0.1, 0.2, 0.3, 0.4, 0.5],
            min_defender_distance: 2.5,
            tracking_error: 0.75,
            surrounded_flag: true,
            surrounded: false,
            breach: false,
            barrier_crossings: 3,
        }
    }

    #[test]
    fn a_row_has_one_value_per_header_column_in_order() {
        let names: Vec<String> = header(2, 1).split(',').map(String::from).collect();
        let line = row(&sample_record(12), 0.1);
        let values: Vec<&str> = line.split(',').collect();
        assert_eq!(names.len(), values.len());
        let value = |name: &str| values[names.iter().position(|n| n == name).unwrap_or_else(|| panic!("{name}"))];
        assert_eq!(value("step"), "12");
        assert_eq!(value("time_s").parse::<f64>().unwrap(), 1.2000000000000002);
        assert_eq!(value("phase"), "1");
        assert_eq!(value("d1_x"), "3");
        assert_eq!(value("d0_vy"), "2.5");
        assert_eq!(value("a0_y"), "11");
        assert_eq!(value("a0_vx"), "-1");
        assert_eq!(value("est0_x"), "10.5");
        assert_eq!(value("theta1_phi"), "0.25");
        assert_eq!(value("theta0_beta"), "1.5");
        assert_eq!(value("slot1_y"), "4.5");
        assert_eq!(value("D_S"), "8");
        assert_eq!(value("D_P"), "7");
        assert_eq!(value("S_R"), "0.5");
        assert_eq!(value("consensus_zeta"), "0.4");
        assert_eq!(value("min_defender_distance"), "2.5");
        assert_eq!(value("tracking_error"), "0.75");
        assert_eq!(value("strings"), "1");
        assert_eq!(value("surrounded_flag"), "1");
        assert_eq!(value("surrounded"), "0");
        assert_eq!(value("barrier_crossings"), "3");
    }

    #[test]
    fn every_f64_round_trips_exactly() {
        let line = row(&sample_record(3), 0.1);
        let values: Vec<&str> = line.split(',').collect();
        let bits = |k: usize| values[k].parse::<f64>().unwrap().to_bits();
        assert_eq!(bits(3), (0.1_f64 + 0.2).to_bits());
        assert_eq!(bits(4), (1.0_f64 / 3.0).to_bits());
        assert_eq!(bits(5), (-1e-300_f64).to_bits());
    }

    #[test]
    fn render_writes_the_header_and_one_line_per_record() {
        let text = render(&[sample_record(1), sample_record(2)], 2, 1, 0.1);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert!(lines[0].starts_with("step,time_s,phase,d0_x,d0_y,d0_vx,d0_vy,d1_x"));
        assert!(lines[2].starts_with("2,"));
    }

    #[test]
    fn a_step_without_a_later_swarm_leaves_its_cells_empty() {
        // The record holds 1 attacker of the mission's 3 (two have not appeared yet).
        let names: Vec<String> = header(2, 3).split(',').map(String::from).collect();
        let text = render(&[sample_record(4)], 2, 3, 0.1);
        let line = text.lines().nth(1).expect("a row");
        let values: Vec<&str> = line.split(',').collect();
        assert_eq!(names.len(), values.len());
        let value = |name: &str| values[names.iter().position(|n| n == name).unwrap_or_else(|| panic!("{name}"))];
        assert_eq!(value("a0_y"), "11");
        assert_eq!(value("est0_x"), "10.5");
        for empty in ["a1_x", "a1_vy", "a2_x", "est1_x", "est2_y"] {
            assert_eq!(value(empty), "", "{empty}");
        }
        assert_eq!(value("theta1_phi"), "0.25");
        assert_eq!(value("barrier_crossings"), "3");
        // A full record is written as `row` writes it.
        assert_eq!(render(&[sample_record(4)], 2, 1, 0.1).lines().nth(1), Some(row(&sample_record(4), 0.1).as_str()));
    }
}
