//! A mission as its figures show it: in simulation units, or, for a lab scene, in the
//! lab's metres and seconds (SPEC.md §10; paper Fig. 11).

use herding::geometry::Disk;
use herding::world::StepRecord;
use herding::{InitialState, Scenario};

/// The pieces of one mission a trajectory and a metrics figure take, in the units shown.
pub struct SceneView {
    /// The protected area.
    pub protected: Disk,
    /// The start (robots, safe area, obstacles).
    pub start: InitialState,
    /// One record per step.
    pub records: Vec<StepRecord>,
    /// Seconds per step in the units shown.
    pub dt: f64,
    /// The effective barrier length in the units shown.
    pub barrier: f64,
    /// "" for simulation units, ", lab metres" for a lab scene (for titles).
    pub units: &'static str,
}

impl SceneView {
    /// The mission of `scenario` from `start` with `records`, converted to the lab's units
    /// when the scenario is a lab scene.
    pub fn of(scenario: &Scenario, start: &InitialState, records: Vec<StepRecord>) -> Self {
        let (dt, barrier) = (scenario.model.dt, scenario.model.effective_barrier());
        match &scenario.lab {
            None => Self { protected: scenario.protected, start: start.clone(), records, dt, barrier, units: "" },
            Some(lab) => Self {
                protected: lab.disk_in_lab(&scenario.protected),
                start: lab.start_in_lab(start),
                records: records.iter().map(|r| lab.record_in_lab(r)).collect(),
                dt: lab.seconds_in_lab(dt),
                barrier: lab.length_in_lab(barrier),
                units: ", lab metres",
            },
        }
    }

    /// The mission's length, `steps` steps, in the units shown.
    pub fn seconds(&self, steps: u32) -> f64 {
        f64::from(steps) * self.dt
    }
}
