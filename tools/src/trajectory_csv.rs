//! `trajectory.csv`: one row per step with every robot, the estimates, θ_i and the
//! metrics of SPEC.md §6.
//!
//! Columns, for N defenders and M attackers:
//! `step, time_s, phase` (0 defending, 1 guiding), `d{i}_x, d{i}_y` (i < N),
//! `a{j}_x, a{j}_y` and `est{j}_x, est{j}_y` (j < M; true and estimated attackers),
//! `theta{i}_x, theta{i}_y, theta{i}_phi, theta{i}_zeta, theta{i}_beta` (θ_i(k+1)),
//! `D_S, D_P, S_R` (S_R = φ_nea / 2π), `consensus_x, consensus_y, consensus_phi,
//! consensus_zeta, consensus_beta` (D_σ), `min_defender_distance, tracking_error,
//! strings, surrounded_flag, surrounded, breach, barrier_crossings`.

use std::f64::consts::PI;
use std::fmt::Write;

use herding::world::StepRecord;

/// The CSV header for `defenders` defenders and `attackers` attackers.
pub fn header(defenders: usize, attackers: usize) -> String {
    let mut columns: Vec<String> = vec!["step".into(), "time_s".into(), "phase".into()];
    for i in 0..defenders {
        columns.extend([format!("d{i}_x"), format!("d{i}_y")]);
    }
    for j in 0..attackers {
        columns.extend([format!("a{j}_x"), format!("a{j}_y")]);
    }
    for j in 0..attackers {
        columns.extend([format!("est{j}_x"), format!("est{j}_y")]);
    }
    for i in 0..defenders {
        for p in ["x", "y", "phi", "zeta", "beta"] {
            columns.push(format!("theta{i}_{p}"));
        }
    }
    columns.extend(["D_S", "D_P", "S_R"].map(String::from));
    for p in ["x", "y", "phi", "zeta", "beta"] {
        columns.push(format!("consensus_{p}"));
    }
    columns.extend(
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
    columns.join(",")
}

/// One CSV row (no line end); `dt` converts steps to seconds.
pub fn row(record: &StepRecord, dt: f64) -> String {
    let mut line = String::with_capacity(1024);
    let mut put = |value: &dyn std::fmt::Display| {
        if !line.is_empty() {
            line.push(',');
        }
        write!(line, "{value}").expect("writing to a String cannot fail");
    };
    put(&record.step);
    put(&(record.step as f64 * dt));
    put(&record.phase.code());
    for p in record.defenders.iter().chain(&record.attackers).chain(&record.estimated_attackers) {
        put(&p.x);
        put(&p.y);
    }
    for theta in &record.estimates {
        for value in theta.to_array() {
            put(&value);
        }
    }
    put(&record.distance_to_safe);
    put(&record.distance_to_protected);
    put(&(record.non_escape_angle / (2.0 * PI)));
    for value in record.consensus_error {
        put(&value);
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

/// The whole file: header and one row per record.
pub fn render(records: &[StepRecord], defenders: usize, attackers: usize, dt: f64) -> String {
    let mut text = header(defenders, attackers);
    text.push('\n');
    for record in records {
        text.push_str(&row(record, dt));
        text.push('\n');
    }
    text
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use herding::Vec2;
    use herding::formation::{Formation, FormationRate};
    use herding::sensing::SwarmEstimate;
    use herding::world::Phase;

    /// A record of 2 defenders and 1 attacker with distinct, hand-chosen values.
    pub(crate) fn sample_record(step: u32) -> StepRecord {
        let theta = Formation { centroid: Vec2::new(1.5, -2.0), heading: 0.25, chord: 2.0, opening: 1.5 };
        StepRecord {
            step,
            phase: Phase::Guiding,
            defenders: vec![Vec2::new(1.0, 2.0), Vec2::new(3.0, 4.0)],
            attackers: vec![Vec2::new(10.0, 11.0)],
            estimated_attackers: vec![Vec2::new(10.5, 11.5)],
            estimates: vec![theta, theta],
            rates: vec![FormationRate::default(); 2],
            slots: vec![Vec2::new(1.0, 2.0), Vec2::new(3.0, 4.0)],
            strings: vec![true, false],
            true_swarm_centre: Vec2::new(10.0, 11.0),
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
    fn row_has_one_value_per_header_column_in_order() {
        let header = header(2, 1);
        let row = row(&sample_record(12), 0.1);
        let names: Vec<&str> = header.split(',').collect();
        let values: Vec<&str> = row.split(',').collect();
        assert_eq!(names.len(), values.len());
        let value = |name: &str| values[names.iter().position(|n| *n == name).unwrap()];
        assert_eq!(value("step"), "12");
        assert_eq!(value("time_s").parse::<f64>().unwrap(), 1.2000000000000002);
        assert_eq!(value("phase"), "1");
        assert_eq!(value("d1_x"), "3");
        assert_eq!(value("d1_y"), "4");
        assert_eq!(value("a0_y"), "11");
        assert_eq!(value("est0_x"), "10.5");
        assert_eq!(value("theta1_phi"), "0.25");
        assert_eq!(value("theta0_beta"), "1.5");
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
    fn render_writes_header_and_one_line_per_record() {
        let text = render(&[sample_record(1), sample_record(2)], 2, 1, 0.1);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert!(lines[0].starts_with("step,time_s,phase,d0_x,d0_y,d1_x"));
        assert!(lines[2].starts_with("2,"));
    }
}
