//! Robot-level control law u_i = u_f + u_a + u_c (SPEC.md §9, paper Appendix A). OWNER: helper H2.

use serde::{Deserialize, Serialize};

use crate::connectivity::ProtectedGraph;
use crate::dynamics::Robot;
use crate::geometry::Disk;
use crate::math::{Real, Vec2};

/// Gains and thresholds of the control law (defaults from SPEC.md §9).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlGains {
    /// k_p (2)
    pub k_p: Real,
    /// k_v (2)
    pub k_v: Real,
    /// k_a (1)
    pub k_a: Real,
    /// k_c (1); 0 switches the connectivity term off.
    pub k_c: Real,
    /// r_lo, m (0.4): collision-avoidance kernel inner radius.
    pub avoid_inner: Real,
    /// r_hi, m (0.8): collision-avoidance kernel outer radius.
    pub avoid_outer: Real,
    /// δ1 (0.02)
    pub connectivity_floor: Real,
    /// δ2 (0.08)
    pub connectivity_ceiling: Real,
    /// protected edges enter at this fraction of r_com (0.8).
    pub protected_enter_fraction: Real,
}

impl Default for ControlGains {
    fn default() -> Self {
        Self {
            k_p: 2.0,
            k_v: 2.0,
            k_a: 1.0,
            k_c: 1.0,
            avoid_inner: 0.4,
            avoid_outer: 0.8,
            connectivity_floor: 0.02,
            connectivity_ceiling: 0.08,
            protected_enter_fraction: 0.8,
        }
    }
}

/// The three terms of one defender's command, for logging.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ControlTerms {
    pub formation: Vec2,
    pub avoidance: Vec2,
    pub connectivity: Vec2,
}

impl ControlTerms {
    pub fn total(&self) -> Vec2 {
        self.formation + self.avoidance + self.connectivity
    }
}

/// Per-step inputs shared by every defender's control law.
#[derive(Clone, Copy, Debug)]
pub struct ControlInputs<'a> {
    pub defenders: &'a [Robot],
    /// p_i*(k+1) per defender (each from its own θ_i).
    pub slots: &'a [Vec2],
    /// v_i* per defender, already norm-clipped to v_d.
    pub slot_velocities: &'a [Vec2],
    pub obstacles: &'a [Disk],
    pub graph: &'a ProtectedGraph,
    pub comm_radius: Real,
    /// u_d: |u_a| and |u_c| are each saturated at this.
    pub max_command: Real,
}

/// u_f, u_a and u_c for defender `i`.
pub fn control_terms(i: usize, inputs: &ControlInputs<'_>, gains: &ControlGains) -> ControlTerms {
    let _ = (i, inputs, gains);
    todo!("H2")
}
