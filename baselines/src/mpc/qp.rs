//! The quadratic programme one defender solves at each step of the MPC baseline
//! (Chen et al., RA-L 9(3) 2024, as reconstructed in notes/baselines.md §4.2 step 4),
//! solved with the interior-point solver [`clarabel`] (strictly a second-order cone
//! programme now: the bounds are discs).
//!
//! # Formulation
//!
//! The dynamics are the discrete double integrator with constant acceleration over a step,
//!
//! ```text
//! p_{t+1} = p_t + v_t dt + ½ u_t dt²,   v_{t+1} = v_t + u_t dt,
//! ```
//!
//! (the same as the world's trapezoidal update `p += (v + v') dt / 2` while nothing is
//! clipped), from the given current state `(p_0, v_0)`. The programme is posed in the
//! sparse form that suits an interior-point solver, with the states as decision variables
//! and the accelerations eliminated instead: `u_t = (v_{t+1} − v_t)/dt`, so the position
//! update reads `p_{t+1} = p_t + (v_t + v_{t+1}) dt/2`. The variables, `4H + n_c` numbers,
//! are the velocities `v_1 … v_H`, the displacements `e_t = p_t − p_0` (t = 1..H) — each
//! 2-vector stored `x, y` — and one non-negative slack `s_c` per soft half-plane.
//! Positions enter as displacements so that the programme's numbers do not grow with the
//! distance from the origin. The cost is
//!
//! ```text
//! J = Σ_{t=1..H} q_p |p_t − p*_t|² + q_v |v_t − v*_t|²  +  Σ_{t=0..H−1} r |u_t|²
//!   + q_f |p_H − p*_H|²  +  Σ_c (ρ s_c + SLACK_QUADRATIC s_c²)
//! ```
//!
//! whose Hessian in these variables is diagonal but for the effort term, which couples
//! consecutive velocities; every constraint row touches at most three variables, so
//! clarabel's KKT system (about 230 rows for H = 15 and 16 half-planes) is very sparse.
//!
//! Constraints:
//! - **equality**: the `2H` position updates `e_t = e_{t−1} + (v_{t−1} + v_t) dt/2`
//!   (`e_0 = 0`);
//! - **hard** `|u_t| ≤ u_max`, as `|v_{t+1} − v_t| ≤ u_max dt` (t = 0..H−1), and
//!   `|v_t| ≤ v_max` (t = 1..H): each an *exact disc*, a three-dimensional second-order
//!   cone `(radius, x, y)`. (An earlier version used the regular octagon inscribed in each
//!   disc, which cut up to `1 − cos(π/8) ≈ 7.6 %` off the bound between its vertices; plans
//!   may now run at the full `v_max` and accelerate at the full `u_max` in any direction.)
//! - **soft** half-planes `normal · p_t ≥ offset − s_c`, `s_c ≥ 0` (collision avoidance
//!   with the neighbours' previous plans and with obstacles).
//!
//! The velocity disc starts at t = 1 because `v_0` is given and may lie outside it.
//! Rather than soften it (a linear penalty would let a far reference buy speed above
//! `v_max`), its radius is relaxed only where the hard one is unreachable: at step t it is
//! `max(v_max, |v_0| − t · 0.9 · u_max dt)`. Braking radially at any fraction between 0.9
//! and 1 of `u_max` (and holding the speed once it is below `v_max`) meets every bound
//! strictly, so the programme always has a strictly feasible point; whenever
//! `|v_0| ≤ v_max + 0.9 u_max dt` (in the world, where `|v_0| ≤ v_max`, always) the
//! relaxation is inactive and the bound is the hard disc from t = 1 on. With the
//! half-planes soft, the programme is therefore never infeasible.
//!
//! # Solving, and the plan returned
//!
//! clarabel runs first without iterative refinement of its KKT solves: on this programme
//! that changes neither the iteration count (about 9) nor the accuracy, and saves a
//! quarter of the time. Should that run not end `Solved`, it is repeated with refinement.
//!
//! The solver meets its constraints only to its tolerance, so the plan takes only the
//! velocity differences from it: each acceleration is clipped in norm to `u_max`, and where
//! round-off (about 1e-8) leaves the velocity it produces outside its disc, that velocity is
//! pulled back radially onto the disc and the acceleration adjusted to match (while the
//! previous velocity lies in the disc — always, if `|v_0| ≤ v_max` — this only shortens the
//! acceleration). The positions and the half-plane violation are then computed from these
//! accelerations by the dynamics above, so the world, applying them from `(p_0, v_0)`,
//! clips nothing (to rounding) and follows the predicted positions.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use herding::math::{Real, Vec2, vec2};
use serde::{Deserialize, Serialize};

/// Fraction of `u_max` the relaxed velocity bound assumes for braking (below 1 so that
/// the relaxed programme keeps a strictly feasible point).
const BRAKING_FRACTION: Real = 0.9;
/// Quadratic weight on each half-plane slack, added to the linear `slack` weight so the
/// programme is strictly convex in the slacks.
const SLACK_QUADRATIC: Real = 1.0;
/// Interior-point iteration cap (a well-posed instance takes 8–15).
const MAX_ITERATIONS: u32 = 100;
/// Duality-gap and feasibility tolerances handed to clarabel.
const TOLERANCE: Real = 1e-7;

/// Weights and horizon of the MPC; `Default` gives the notes' suggestions
/// (horizon 15, position 10, velocity 1, effort 0.1, terminal 50, slack 1000).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QpWeights {
    /// Horizon H, steps (≥ 1).
    pub horizon: usize,
    /// q_p, weight of `|p_t − p*_t|²`, t = 1..H.
    pub position: Real,
    /// q_v, weight of `|v_t − v*_t|²`, t = 1..H.
    pub velocity: Real,
    /// r, weight of `|u_t|²`, t = 0..H−1.
    pub effort: Real,
    /// q_f, extra weight of `|p_H − p*_H|²`.
    pub terminal: Real,
    /// ρ, linear penalty per unit of half-plane violation.
    pub slack: Real,
}

impl Default for QpWeights {
    fn default() -> Self {
        Self { horizon: 15, position: 10.0, velocity: 1.0, effort: 0.1, terminal: 50.0, slack: 1000.0 }
    }
}

/// A soft constraint `normal · p_step ≥ offset` on one predicted position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfPlane {
    /// The step t of the constrained position `p_t`, in 1..=H.
    pub step: usize,
    /// Unit normal pointing into the allowed side (only finiteness and non-zero length are checked).
    pub normal: Vec2,
    /// Offset, m.
    pub offset: Real,
}

/// One defender's programme at one step.
#[derive(Clone, Copy, Debug)]
pub struct MpcProblem<'a> {
    /// p_0, m.
    pub position: Vec2,
    /// v_0, m/s.
    pub velocity: Vec2,
    /// p*_1 … p*_H (length H).
    pub reference_positions: &'a [Vec2],
    /// v*_1 … v*_H (length H).
    pub reference_velocities: &'a [Vec2],
    /// The soft half-planes, in any order.
    pub half_planes: &'a [HalfPlane],
    /// Step, s (> 0).
    pub dt: Real,
    /// Acceleration bound, m/s² (> 0).
    pub u_max: Real,
    /// Speed bound, m/s (> 0).
    pub v_max: Real,
    /// Horizon and weights.
    pub weights: &'a QpWeights,
}

/// The optimal plan.
#[derive(Clone, Debug, PartialEq)]
pub struct MpcPlan {
    /// u_0 … u_{H−1}, m/s² (each clipped in norm to `u_max` against solver round-off).
    pub accelerations: Vec<Vec2>,
    /// p_1 … p_H predicted from these accelerations by the dynamics above, m.
    pub positions: Vec<Vec2>,
    /// The largest violation `offset − normal · p_t` of a half-plane by `positions`
    /// (0 when all hold), m.
    pub half_plane_violation: Real,
}

/// Why [`solve`] returned no plan.
#[derive(Debug, thiserror::Error)]
pub enum QpError {
    /// An input was out of its domain.
    #[error("bad MPC input `{field}`: {reason}")]
    BadInput {
        /// The offending field.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// Clarabel rejected the data or ended without a solution.
    #[error("MPC QP not solved: {status}")]
    Solver {
        /// Clarabel's status or setup error, in words.
        status: String,
    },
}

fn bad(field: &'static str, reason: impl Into<String>) -> QpError {
    QpError::BadInput { field, reason: reason.into() }
}

fn finite_vec(v: Vec2) -> bool {
    v.x.is_finite() && v.y.is_finite()
}

impl MpcProblem<'_> {
    /// Checks every input; [`solve`] calls it first.
    pub fn validate(&self) -> Result<(), QpError> {
        let w = self.weights;
        let h = w.horizon;
        if h == 0 {
            return Err(bad("weights.horizon", "must be at least 1"));
        }
        for (field, value) in [
            ("weights.position", w.position),
            ("weights.velocity", w.velocity),
            ("weights.effort", w.effort),
            ("weights.terminal", w.terminal),
            ("weights.slack", w.slack),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(bad(field, format!("must be finite and non-negative, got {value}")));
            }
        }
        for (field, value) in [("dt", self.dt), ("u_max", self.u_max), ("v_max", self.v_max)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(bad(field, format!("must be finite and positive, got {value}")));
            }
        }
        if !finite_vec(self.position) {
            return Err(bad("position", "not finite"));
        }
        if !finite_vec(self.velocity) {
            return Err(bad("velocity", "not finite"));
        }
        for (field, refs) in
            [("reference_positions", self.reference_positions), ("reference_velocities", self.reference_velocities)]
        {
            if refs.len() != h {
                return Err(bad(field, format!("length {} differs from the horizon {h}", refs.len())));
            }
            if let Some(t) = refs.iter().position(|&v| !finite_vec(v)) {
                return Err(bad(field, format!("entry {t} not finite")));
            }
        }
        for (i, plane) in self.half_planes.iter().enumerate() {
            if !(1..=h).contains(&plane.step) {
                return Err(bad("half_planes", format!("entry {i}: step {} outside 1..={h}", plane.step)));
            }
            if !finite_vec(plane.normal) || plane.normal.norm() < 1e-12 || !plane.offset.is_finite() {
                return Err(bad(
                    "half_planes",
                    format!("entry {i}: normal must be finite and non-zero, offset finite"),
                ));
            }
        }
        Ok(())
    }
}

/// A sparse matrix assembled column by column (rows ascending within each column).
struct ColumnBuilder {
    rows: usize,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    nzval: Vec<Real>,
}

impl ColumnBuilder {
    fn new(rows: usize, columns: usize, nnz: usize) -> Self {
        let mut colptr = Vec::with_capacity(columns + 1);
        colptr.push(0);
        Self { rows, colptr, rowval: Vec::with_capacity(nnz), nzval: Vec::with_capacity(nnz) }
    }

    fn entry(&mut self, row: usize, value: Real) {
        debug_assert!(row < self.rows);
        let column_start = self.colptr[self.colptr.len() - 1];
        debug_assert!(self.rowval.len() == column_start || self.rowval.last().is_some_and(|&last| last < row));
        self.rowval.push(row);
        self.nzval.push(value);
    }

    fn end_column(&mut self) {
        self.colptr.push(self.rowval.len());
    }

    fn build(self) -> CscMatrix<Real> {
        let columns = self.colptr.len() - 1;
        CscMatrix::new(self.rows, columns, self.colptr, self.rowval, self.nzval)
    }
}

/// Solves the programme of the module documentation (notes/baselines.md §4.2 step 4).
///
/// Accepts clarabel's `Solved` and `AlmostSolved` (reduced accuracy) statuses; any other
/// is [`QpError::Solver`]. Invalid input is [`QpError::BadInput`], never a panic.
pub fn solve(problem: &MpcProblem<'_>) -> Result<MpcPlan, QpError> {
    problem.validate()?;
    let w = problem.weights;
    let h = w.horizon;
    let dt = problem.dt;
    let planes = problem.half_planes;
    let nh = planes.len();
    let (p0, v0) = (problem.position, problem.velocity);

    // Variables: v_1 … v_H at 2(t − 1), e_1 … e_H (e_t = p_t − p_0) at 2H + 2(t − 1), slacks.
    let v_var = |t: usize| 2 * (t - 1);
    let n = 4 * h + nh;
    // Rows: position dynamics (2H, the zero cone), acceleration cones (3H), velocity cones
    // (3H), half-planes (nh) and slack signs (nh).
    let e_dyn = |t: usize| 2 * (t - 1);
    let u_cone = |j: usize| 2 * h + 3 * j;
    let v_cone = |t: usize| 5 * h + 3 * (t - 1);
    let plane_rows = 8 * h;
    let sign_rows = plane_rows + nh;
    let m = sign_rows + nh;

    // ---- cost ½ zᵀ P z + qᵀ z (J's constant dropped). With u_t = (v_{t+1} − v_t)/dt the
    // effort term couples consecutive velocities, so P (upper triangle) is block
    // bidiagonal in v and diagonal elsewhere.
    let effort = w.effort / (dt * dt);
    let position_weight = |t: usize| if t == h { w.position + w.terminal } else { w.position };
    // The radius of the velocity disc at step t (the relaxation of the module docs).
    let speed0 = v0.norm();
    let speed_bound = |t: usize| problem.v_max.max(speed0 - t as Real * BRAKING_FRACTION * problem.u_max * dt);
    let mut hessian = ColumnBuilder::new(n, n, 6 * h + nh);
    let mut q = Vec::with_capacity(n);
    for (t, reference) in (1..=h).zip(problem.reference_velocities) {
        // v_t is in the effort terms of u_{t−1} and, but for the last step, of u_t.
        let effort_terms = if t < h { 2.0 } else { 1.0 };
        for d in 0..2 {
            if t > 1 {
                hessian.entry(v_var(t - 1) + d, -2.0 * effort);
            }
            hessian.entry(v_var(t) + d, 2.0 * (effort_terms * effort + w.velocity));
            hessian.end_column();
        }
        let linear = -2.0 * w.velocity * reference - if t == 1 { v0 * (2.0 * effort) } else { Vec2::zeros() };
        q.extend([linear.x, linear.y]);
    }
    for (t, &reference) in (1..=h).zip(problem.reference_positions) {
        let weight = position_weight(t);
        let target = reference - p0;
        for d in 0..2 {
            hessian.entry(2 * h + v_var(t) + d, 2.0 * weight);
            hessian.end_column();
        }
        q.extend([-2.0 * weight * target.x, -2.0 * weight * target.y]);
    }
    for c in 0..nh {
        hessian.entry(4 * h + c, 2.0 * SLACK_QUADRATIC);
        hessian.end_column();
    }
    q.resize(n, w.slack);
    let p_matrix = hessian.build();

    // ---- constraints A z + s = b, s in the cones.
    let mut b = vec![0.0; m];
    let half_dt = 0.5 * dt;
    b[e_dyn(1)] = v0.x * half_dt;
    b[e_dyn(1) + 1] = v0.y * half_dt;
    b[u_cone(0) + 1] = -v0.x;
    b[u_cone(0) + 2] = -v0.y;
    for t in 1..=h {
        b[u_cone(t - 1)] = problem.u_max * dt;
        b[v_cone(t)] = speed_bound(t);
    }
    for (c, plane) in planes.iter().enumerate() {
        b[plane_rows + c] = plane.normal.dot(&p0) - plane.offset;
    }

    let mut a = ColumnBuilder::new(m, n, 14 * h + 3 * nh);
    // v_t enters e_t = e_{t−1} + (v_{t−1} + v_t) dt/2 and the next step's row, the cones
    // of u_{t−1} dt = v_t − v_{t−1} and u_t dt = v_{t+1} − v_t, and its own cone.
    for t in 1..=h {
        for d in 0..2 {
            a.entry(e_dyn(t) + d, -half_dt);
            if t < h {
                a.entry(e_dyn(t + 1) + d, -half_dt);
            }
            a.entry(u_cone(t - 1) + 1 + d, -1.0);
            if t < h {
                a.entry(u_cone(t) + 1 + d, 1.0);
            }
            a.entry(v_cone(t) + 1 + d, -1.0);
            a.end_column();
        }
    }
    // e_t enters its own dynamics row, the next step's and the half-planes on p_t:
    // −normal · e_t − s_c ≤ normal · p_0 − offset.
    for t in 1..=h {
        for d in 0..2 {
            a.entry(e_dyn(t) + d, 1.0);
            if t < h {
                a.entry(e_dyn(t + 1) + d, -1.0);
            }
            for (c, plane) in planes.iter().enumerate() {
                if plane.step == t {
                    a.entry(plane_rows + c, -plane.normal[d]);
                }
            }
            a.end_column();
        }
    }
    for c in 0..nh {
        a.entry(plane_rows + c, -1.0);
        a.entry(sign_rows + c, -1.0);
        a.end_column();
    }
    let a_matrix = a.build();

    let mut cones = Vec::with_capacity(2 * h + 2);
    cones.push(SupportedConeT::ZeroConeT(2 * h));
    cones.resize(2 * h + 1, SupportedConeT::SecondOrderConeT(3));
    cones.push(SupportedConeT::NonnegativeConeT(2 * nh));

    let x = run_clarabel(&p_matrix, &q, &a_matrix, &b, &cones)?;

    // The plan: the solver's accelerations u_t = (v_{t+1} − v_t)/dt, each clipped in norm to
    // u_max; then, where the solver's feasibility round-off (~1e-8) left the velocity this
    // produces outside its disc, the velocity is pulled back radially onto it and the
    // acceleration adjusted to match, so that the world's clipping has nothing to clip.
    // When the previous velocity is inside the disc (always, if |v_0| ≤ v_max), the pull-back
    // only shortens the acceleration, so it keeps |u_t| ≤ u_max.
    let clip = |x: Vec2, bound: Real| {
        let norm = x.norm();
        if norm > bound { x * (bound / norm) } else { x }
    };
    let mut accelerations = Vec::with_capacity(h);
    let mut positions = Vec::with_capacity(h);
    let (mut p, mut v) = (p0, v0);
    let mut solver_previous = v0;
    for (t, solver_v) in (1..=h).zip(x[..2 * h].chunks_exact(2)) {
        let solver_v = vec2(solver_v[0], solver_v[1]);
        let mut u = clip((solver_v - solver_previous) / dt, problem.u_max);
        solver_previous = solver_v;
        let next = v + u * dt;
        let bounded = clip(next, speed_bound(t));
        if bounded != next {
            u = clip((bounded - v) / dt, problem.u_max);
        }
        if !finite_vec(u) {
            return Err(QpError::Solver { status: "non-finite solution".into() });
        }
        p += v * dt + u * (0.5 * dt * dt);
        v += u * dt;
        accelerations.push(u);
        positions.push(p);
    }
    let half_plane_violation =
        planes.iter().map(|plane| plane.offset - plane.normal.dot(&positions[plane.step - 1])).fold(0.0, Real::max);
    Ok(MpcPlan { accelerations, positions, half_plane_violation })
}

/// clarabel's settings; `refine` turns its iterative refinement of each KKT solve on.
fn solver_settings(refine: bool) -> DefaultSettings<Real> {
    DefaultSettings {
        verbose: false,
        max_iter: MAX_ITERATIONS,
        tol_gap_abs: TOLERANCE,
        tol_gap_rel: TOLERANCE,
        tol_feas: TOLERANCE,
        iterative_refinement_enable: refine,
        ..DefaultSettings::default()
    }
}

/// Solves `min ½ zᵀ P z + qᵀ z  s.t.  A z + s = b, s ∈ cones` and returns `z`: first without
/// iterative refinement (faster, and on this programme as accurate); when that does not end
/// `Solved`, again with it, taking the better of the two outcomes.
fn run_clarabel(
    p_matrix: &CscMatrix<Real>,
    q: &[Real],
    a_matrix: &CscMatrix<Real>,
    b: &[Real],
    cones: &[SupportedConeT<Real>],
) -> Result<Vec<Real>, QpError> {
    let attempt = |refine: bool| -> Result<(SolverStatus, Vec<Real>), QpError> {
        let mut solver = DefaultSolver::new(p_matrix, q, a_matrix, b, cones, solver_settings(refine))
            .map_err(|e| QpError::Solver { status: format!("setup failed: {e}") })?;
        solver.solve();
        let solution = &mut solver.solution;
        Ok((solution.status, std::mem::take(&mut solution.x)))
    };
    let (fast_status, fast_x) = attempt(false)?;
    if fast_status == SolverStatus::Solved {
        return Ok(fast_x);
    }
    let (status, x) = attempt(true)?;
    if matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
        Ok(x)
    } else if fast_status == SolverStatus::AlmostSolved {
        Ok(fast_x)
    } else {
        Err(QpError::Solver { status: format!("{status:?}") })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use herding::dynamics::{Limits, Robot, integrate};

    const DT: Real = 0.1;
    const U_MAX: Real = 15.0;
    const V_MAX: Real = 2.0;

    /// Solves with constant references and the default weights.
    fn solve_constant(
        position: Vec2,
        velocity: Vec2,
        target: Vec2,
        planes: &[HalfPlane],
        weights: &QpWeights,
    ) -> Result<MpcPlan, QpError> {
        let refs_p = vec![target; weights.horizon];
        let refs_v = vec![Vec2::zeros(); weights.horizon];
        solve(&MpcProblem {
            position,
            velocity,
            reference_positions: &refs_p,
            reference_velocities: &refs_v,
            half_planes: planes,
            dt: DT,
            u_max: U_MAX,
            v_max: V_MAX,
            weights,
        })
    }

    /// v_1 … v_H of the plan by the double integrator.
    fn velocities(v0: Vec2, plan: &MpcPlan) -> Vec<Vec2> {
        plan.accelerations
            .iter()
            .scan(v0, |v, &u| {
                *v += u * DT;
                Some(*v)
            })
            .collect()
    }

    #[test]
    fn at_rest_accelerates_toward_a_reference_ahead() {
        let weights = QpWeights::default();
        let target = vec2(1.0, 0.0);
        let plan = solve_constant(Vec2::zeros(), Vec2::zeros(), target, &[], &weights).unwrap();
        assert_eq!(plan.accelerations.len(), 15);
        assert_eq!(plan.positions.len(), 15);
        let u0 = plan.accelerations[0];
        assert!(u0.x > 1.0, "u_0 = {u0:?}");
        assert!(u0.y.abs() < 1e-6, "u_0 = {u0:?}");
        let first = (plan.positions[0] - target).norm();
        let last = (plan.positions[14] - target).norm();
        assert!(first < 1.0 && last < 0.1 * first, "distance {first} -> {last}");
        assert_eq!(plan.half_plane_violation, 0.0);
    }

    #[test]
    fn bounds_hold_for_a_far_reference() {
        let weights = QpWeights::default();
        for (v0, target) in [
            (Vec2::zeros(), vec2(1000.0, 500.0)),
            (vec2(-1.99, 0.0), vec2(1000.0, 0.0)),
            (vec2(0.0, 1.5), vec2(-300.0, -800.0)),
        ] {
            let plan = solve_constant(vec2(3.0, -4.0), v0, target, &[], &weights).unwrap();
            let mut max_speed: Real = 0.0;
            for (u, v) in plan.accelerations.iter().zip(velocities(v0, &plan)) {
                assert!(u.norm() <= U_MAX + 1e-6, "|u| = {}", u.norm());
                assert!(v.norm() <= V_MAX + 1e-6, "|v| = {}", v.norm());
                max_speed = max_speed.max(v.norm());
            }
            // The constraints are active: the plan runs at (about) full speed, the disc's
            // radius in every direction (an inscribed polygon would fall short of it).
            assert!(max_speed > V_MAX - 1e-3, "max speed {max_speed}");
        }
    }

    #[test]
    fn initial_speed_above_the_bound_is_braked_not_infeasible() {
        let weights = QpWeights::default();
        let v0 = vec2(6.0, 8.0);
        let plan = solve_constant(Vec2::zeros(), v0, vec2(50.0, 0.0), &[], &weights).unwrap();
        let speeds: Vec<Real> = velocities(v0, &plan).iter().map(|v| v.norm()).collect();
        assert!(speeds[0] < 10.0 - 1.0, "{speeds:?}");
        assert!(speeds[14] <= V_MAX + 1e-6, "{speeds:?}");
        assert!(plan.accelerations.iter().all(|u| u.norm() <= U_MAX + 1e-9));
    }

    #[test]
    fn a_half_plane_across_the_straight_path_pushes_the_path_aside() {
        let weights = QpWeights::default();
        let target = vec2(3.0, 0.0);
        // From step 5 on, stay at y ≥ 0.5 (reachable: ½ u_max (0.5 s)² ≈ 1.9 m).
        let planes: Vec<HalfPlane> =
            (5..=15).map(|step| HalfPlane { step, normal: vec2(0.0, 1.0), offset: 0.5 }).collect();
        let free = solve_constant(Vec2::zeros(), Vec2::zeros(), target, &[], &weights).unwrap();
        assert!(free.positions.iter().all(|p| p.y.abs() < 1e-6));
        let plan = solve_constant(Vec2::zeros(), Vec2::zeros(), target, &planes, &weights).unwrap();
        for plane in &planes {
            let p = plan.positions[plane.step - 1];
            assert!(p.y >= 0.5 - 1e-4, "p_{} = {p:?}", plane.step);
        }
        assert!(plan.half_plane_violation < 1e-4);
        assert!(plan.positions[14].x > 1.5, "still heads for the target: {:?}", plan.positions[14]);
    }

    #[test]
    fn an_unreachable_half_plane_is_violated_softly() {
        let weights = QpWeights::default();
        let planes = [HalfPlane { step: 1, normal: vec2(1.0, 0.0), offset: 100.0 }];
        let plan = solve_constant(Vec2::zeros(), Vec2::zeros(), Vec2::zeros(), &planes, &weights).unwrap();
        // It pushes as hard as allowed toward the half-plane.
        assert!(plan.accelerations[0].x > 0.99 * U_MAX, "{:?}", plan.accelerations[0]);
        assert!(plan.half_plane_violation > 99.0);
    }

    #[test]
    fn predicted_positions_match_the_world_dynamics() {
        let weights = QpWeights { horizon: 12, ..QpWeights::default() };
        let refs_p: Vec<Vec2> = (1..=12).map(|t| vec2(0.3 * t as Real, 2.0 - 0.1 * t as Real)).collect();
        let refs_v = vec![vec2(1.0, -0.5); 12];
        let planes = [
            HalfPlane { step: 4, normal: vec2(0.6, 0.8), offset: 0.7 },
            HalfPlane { step: 9, normal: vec2(-1.0, 0.0), offset: -2.0 },
        ];
        let (p0, v0) = (vec2(0.5, -1.0), vec2(-1.0, 1.2));
        let plan = solve(&MpcProblem {
            position: p0,
            velocity: v0,
            reference_positions: &refs_p,
            reference_velocities: &refs_v,
            half_planes: &planes,
            dt: DT,
            u_max: U_MAX,
            v_max: V_MAX,
            weights: &weights,
        })
        .unwrap();
        // The world clips |v| to v_max (disc); the plan's velocities lie in it, so the
        // trapezoidal update reproduces p_{t+1} = p_t + v_t dt + ½ u_t dt² exactly.
        let limits = Limits { v_max: V_MAX, u_max: U_MAX };
        let mut robot = Robot { position: p0, velocity: v0 };
        for (t, (&u, &p)) in plan.accelerations.iter().zip(&plan.positions).enumerate() {
            integrate(&limits, DT, &mut robot, u);
            assert!((robot.position - p).norm() < 1e-9, "step {}: {:?} vs {p:?}", t + 1, robot.position);
        }
        assert!(plan.accelerations.iter().any(|u| u.norm() > 0.1), "a trivial plan proves nothing");
    }

    #[test]
    fn plans_stay_in_the_speed_disc_so_the_world_follows_them() {
        // Busy programmes (velocity references partly above v_max, half-planes) whose plans
        // run at the speed bound: their velocities must not leave the disc even by the
        // solver's round-off, or the world would clip them and leave the predicted positions.
        let weights = QpWeights::default();
        let limits = Limits { v_max: V_MAX, u_max: U_MAX };
        let mut state: u64 = 0x2545_F491_4F6C_DD1D;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as Real / (1u64 << 53) as Real
        };
        let mut in_disc = |radius: Real| loop {
            let v = vec2(2.0 * uniform() - 1.0, 2.0 * uniform() - 1.0);
            if v.norm() <= 1.0 {
                break v * radius;
            }
        };
        let mut full_speed = 0;
        for k in 0..300 {
            let (p0, v0) = (in_disc(50.0), in_disc(V_MAX));
            let refs_p = vec![p0 + in_disc(6.0); 15];
            let refs_v: Vec<Vec2> = (0..15).map(|_| in_disc(2.5)).collect();
            let planes: Vec<HalfPlane> = (0..1 + k % 20)
                .map(|i| {
                    let normal = in_disc(1.0).normalize();
                    HalfPlane { step: 1 + (7 * i + k) % 15, normal, offset: normal.dot(&(p0 + in_disc(4.0))) }
                })
                .collect();
            let plan = solve(&MpcProblem {
                position: p0,
                velocity: v0,
                reference_positions: &refs_p,
                reference_velocities: &refs_v,
                half_planes: &planes,
                dt: DT,
                u_max: U_MAX,
                v_max: V_MAX,
                weights: &weights,
            })
            .unwrap();
            let mut robot = Robot { position: p0, velocity: v0 };
            for (t, (&u, &p)) in plan.accelerations.iter().zip(&plan.positions).enumerate() {
                assert!(u.norm() <= U_MAX, "k {k}: |u_{t}| = {}", u.norm());
                let speed = (robot.velocity + u * DT).norm();
                assert!(speed <= V_MAX * (1.0 + 1e-15), "k {k}: |v_{}| - v_max = {:e}", t + 1, speed - V_MAX);
                full_speed += usize::from(speed > V_MAX - 1e-6);
                integrate(&limits, DT, &mut robot, u);
                assert!((robot.position - p).norm() < 1e-12, "k {k}, step {}", t + 1);
            }
        }
        assert!(full_speed > 100, "the speed bound must be active: {full_speed} steps at full speed");
    }

    /// J of the module documentation (without slacks), by forward simulation.
    fn direct_cost(problem: &MpcProblem<'_>, accelerations: &[Vec2]) -> Real {
        let w = problem.weights;
        let (mut p, mut v) = (problem.position, problem.velocity);
        let mut cost = 0.0;
        for (t, &u) in accelerations.iter().enumerate() {
            p += v * problem.dt + u * (0.5 * problem.dt * problem.dt);
            v += u * problem.dt;
            cost += w.position * (p - problem.reference_positions[t]).norm_squared()
                + w.velocity * (v - problem.reference_velocities[t]).norm_squared()
                + w.effort * u.norm_squared();
        }
        cost + w.terminal * (p - problem.reference_positions[accelerations.len() - 1]).norm_squared()
    }

    #[test]
    fn an_interior_plan_is_a_stationary_point_of_the_cost() {
        let weights = QpWeights { horizon: 10, ..QpWeights::default() };
        let refs_p: Vec<Vec2> = (1..=10).map(|t| vec2(0.5 + 0.05 * t as Real, -1.0 + 0.02 * t as Real)).collect();
        let refs_v = vec![vec2(0.3, 0.1); 10];
        let problem = MpcProblem {
            position: vec2(0.4, -0.9),
            velocity: vec2(-0.3, 0.4),
            reference_positions: &refs_p,
            reference_velocities: &refs_v,
            half_planes: &[],
            dt: DT,
            u_max: U_MAX,
            v_max: V_MAX,
            weights: &weights,
        };
        let plan = solve(&problem).unwrap();
        // No constraint is active, so the gradient of J vanishes at the plan.
        assert!(plan.accelerations.iter().all(|u| u.norm() < 0.8 * U_MAX));
        assert!(velocities(problem.velocity, &plan).iter().all(|v| v.norm() < 0.8 * V_MAX));
        let gradient = |at: &[Vec2]| -> Vec<Real> {
            let eps = 1e-3;
            (0..2 * at.len())
                .map(|i| {
                    let (mut plus, mut minus) = (at.to_vec(), at.to_vec());
                    plus[i / 2][i % 2] += eps;
                    minus[i / 2][i % 2] -= eps;
                    (direct_cost(&problem, &plus) - direct_cost(&problem, &minus)) / (2.0 * eps)
                })
                .collect()
        };
        let at_zero = gradient(&[Vec2::zeros(); 10]);
        assert!(at_zero.iter().map(|g| g.abs()).fold(0.0, Real::max) > 1.0, "the test needs a non-trivial cost");
        for (i, g) in gradient(&plan.accelerations).iter().enumerate() {
            assert!(g.abs() < 1e-5, "∂J/∂x_{i} = {g}");
        }
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let weights = QpWeights::default();
        let refs = vec![Vec2::zeros(); 15];
        let short = vec![Vec2::zeros(); 14];
        let mut with_nan = refs.clone();
        with_nan[3].y = Real::NAN;
        let base = MpcProblem {
            position: Vec2::zeros(),
            velocity: Vec2::zeros(),
            reference_positions: &refs,
            reference_velocities: &refs,
            half_planes: &[],
            dt: DT,
            u_max: U_MAX,
            v_max: V_MAX,
            weights: &weights,
        };
        assert!(solve(&base).is_ok());
        let zero_horizon = QpWeights { horizon: 0, ..weights };
        let negative_weight = QpWeights { effort: -1.0, ..weights };
        let bad_planes = [HalfPlane { step: 16, normal: vec2(1.0, 0.0), offset: 0.0 }];
        let zero_normal = [HalfPlane { step: 3, normal: Vec2::zeros(), offset: 0.0 }];
        let cases = [
            ("reference_positions", MpcProblem { reference_positions: &short, ..base }),
            ("reference_velocities", MpcProblem { reference_velocities: &short, ..base }),
            ("reference_positions", MpcProblem { reference_positions: &with_nan, ..base }),
            ("position", MpcProblem { position: vec2(Real::NAN, 0.0), ..base }),
            ("velocity", MpcProblem { velocity: vec2(0.0, Real::INFINITY), ..base }),
            ("dt", MpcProblem { dt: 0.0, ..base }),
            ("u_max", MpcProblem { u_max: Real::NAN, ..base }),
            ("v_max", MpcProblem { v_max: -2.0, ..base }),
            ("weights.horizon", MpcProblem { weights: &zero_horizon, ..base }),
            ("weights.effort", MpcProblem { weights: &negative_weight, ..base }),
            ("half_planes", MpcProblem { half_planes: &bad_planes, ..base }),
            ("half_planes", MpcProblem { half_planes: &zero_normal, ..base }),
        ];
        for (expected, problem) in cases {
            match solve(&problem) {
                Err(QpError::BadInput { field, .. }) => assert_eq!(field, expected),
                other => panic!("{expected}: {other:?}"),
            }
        }
    }

    #[test]
    fn reference_at_the_current_state_gives_no_acceleration() {
        let weights = QpWeights::default();
        let here = vec2(-7.0, 12.5);
        let plan = solve_constant(here, Vec2::zeros(), here, &[], &weights).unwrap();
        for u in &plan.accelerations {
            assert!(u.norm() < 1e-5, "{u:?}");
        }
        for p in &plan.positions {
            assert!((p - here).norm() < 1e-6, "{p:?}");
        }
    }

    /// `cargo test -p herding-baselines qp::tests::timing -- --ignored --nocapture`
    #[test]
    #[ignore = "timing, prints the mean solve time"]
    fn timing() {
        let weights = QpWeights::default();
        let h = weights.horizon;
        let refs_p: Vec<Vec2> = (1..=h).map(|t| vec2(0.25 * t as Real, 0.1 * t as Real)).collect();
        let refs_v = vec![vec2(2.0, 0.5); h];
        // 16 half-planes: neighbours' plans at a few steps, and an obstacle at every fourth.
        let planes: Vec<HalfPlane> = (0..16)
            .map(|i| {
                let angle = 0.4 * i as Real;
                HalfPlane { step: 1 + i % h, normal: vec2(angle.cos(), angle.sin()), offset: -1.5 + 0.05 * i as Real }
            })
            .collect();
        let problem = MpcProblem {
            position: Vec2::zeros(),
            velocity: vec2(0.5, -0.3),
            reference_positions: &refs_p,
            reference_velocities: &refs_v,
            half_planes: &planes,
            dt: DT,
            u_max: U_MAX,
            v_max: V_MAX,
            weights: &weights,
        };
        let runs = 500;
        let start = std::time::Instant::now();
        let mut violation = 0.0;
        for _ in 0..runs {
            violation += solve(&problem).unwrap().half_plane_violation;
        }
        let per_solve = start.elapsed() / runs;
        println!("H = {h}, {} half-planes: {per_solve:?} per solve (violation {})", planes.len(), violation / 500.0);
    }
}
