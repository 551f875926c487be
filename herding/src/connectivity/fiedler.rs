//! λ2 of a weighted clique and dλ2/dp_k from the Fiedler vector (SPEC.md §9, paper Appendix A).
//!
//! For a simple eigenvalue, first-order perturbation gives dλ2/dx = vᵀ (dL/dx) v, and
//! vᵀ L v = Σ_{i<j} a_ij (v_i − v_j)², in which only the edges touching k depend on p_k:
//!
//! ```text
//! a_ij = h(r_ij) = (1 + cos(π r_ij / r_com)) / 2   for r_ij <= r_com, else 0
//! L    = D − A,   λ2 = the second-smallest eigenvalue of L, v its unit eigenvector
//! dλ2/dp_k = Σ_j (v_k − v_j)² h'(r_kj) (p_k − p_j)/r_kj,   h'(r) = −π/(2 r_com) sin(π r/r_com)
//! ```
//! When λ2 is repeated (within 1e-9 of the matrix scale) the gradient is the average over
//! an orthonormal basis of its eigenspace: the gradient of the cluster mean, independent of
//! the basis the solver returns. A 2-clique needs no eigen-solve: λ2 = 2 a_12.

use std::f64::consts::PI;

use nalgebra::{DMatrix, SymmetricEigen};

use crate::math::{Real, Vec2};

/// Relative width of the eigenvalue cluster treated as one repeated λ2.
const REPEATED_TOLERANCE: Real = 1e-9;

/// Distances below this give no direction; their edge contributes no gradient.
const COINCIDENT: Real = 1e-12;

/// Edge weight h(r) = (1 + cos(π r/r_com))/2 on [0, r_com], 0 beyond.
#[inline]
pub fn edge_weight(distance: Real, comm_radius: Real) -> Real {
    if distance > comm_radius { 0.0 } else { 0.5 * (1.0 + (PI * distance / comm_radius).cos()) }
}

/// h'(r) = −π/(2 r_com) sin(π r/r_com) on [0, r_com], 0 beyond.
#[inline]
pub fn edge_weight_derivative(distance: Real, comm_radius: Real) -> Real {
    if distance > comm_radius { 0.0 } else { -PI / (2.0 * comm_radius) * (PI * distance / comm_radius).sin() }
}

/// λ2 of the clique `members` (indices into `positions`) with weights
/// a_ij = (1 + cos(π r_ij/r_com))/2, and dλ2/dp_k for member `k` (averaged over the
/// eigenspace when λ2 is repeated).
///
/// `k` is an index into `positions` (a defender); when it is not one of `members` the
/// gradient is zero. Cliques of fewer than two members have λ2 = 0 and no gradient.
pub fn algebraic_connectivity_gradient(
    members: &[usize],
    positions: &[Vec2],
    comm_radius: Real,
    k: usize,
) -> (Real, Vec2) {
    let member_positions: Vec<Vec2> = members.iter().map(|&m| positions[m]).collect();
    match members.iter().position(|&m| m == k) {
        Some(local) => clique_algebraic_connectivity_gradient(&member_positions, comm_radius, local),
        None => (clique_algebraic_connectivity(&member_positions, comm_radius), Vec2::zeros()),
    }
}

/// λ2 of the weighted complete graph on `points` (0 for fewer than two points).
pub fn clique_algebraic_connectivity(points: &[Vec2], comm_radius: Real) -> Real {
    match points.len() {
        0 | 1 => 0.0,
        2 => 2.0 * edge_weight((points[0] - points[1]).norm(), comm_radius),
        _ => {
            let eigen = SymmetricEigen::new(shifted_laplacian(points, comm_radius));
            eigen.eigenvalues.min()
        }
    }
}

/// A lower bound on λ2 of the weighted complete graph on `points`, from Gershgorin's circle
/// theorem, for the controller to tell a clique that provably needs no eigen-solve.
///
/// ```text
/// M(c) = L + c·11ᵀ has the eigenvalues n·c and λ2..λn of L, so λ_min(M) = min(n c, λ2) <= λ2;
/// Gershgorin: λ_min(M) >= min_i [ d_i + c − Σ_{j≠i} |c − a_ij| ]   (d_i = Σ_j a_ij), any c
/// ```
/// Each row's bound is concave in c and linear between the weights, so their minimum is
/// highest at one of the weights, and a binary search over the sorted weights finds it. At
/// c = min a_ij it is n·min a_ij (the bound of a clique's widest edge); the best c is often
/// far above that, since one long edge of a clique costs a row only that edge.
///
/// L grows with every weight (each edge adds a positive semi-definite term), so λ2 of
/// smaller weights bounds λ2 from below too: the bound takes [`edge_weight_lower_bound`],
/// which needs neither a square root nor a cosine. 0 for fewer than two points.
pub fn algebraic_connectivity_lower_bound(points: &[Vec2], comm_radius: Real) -> Real {
    let n = points.len();
    if n < 2 {
        return 0.0;
    }
    let mut weights = vec![0.0; n * n];
    let mut degrees = vec![0.0; n];
    let mut sorted = Vec::with_capacity(n * (n - 1) / 2);
    for i in 0..n {
        for j in (i + 1)..n {
            let a = edge_weight_lower_bound((points[i] - points[j]).norm_squared(), comm_radius);
            weights[i * n + j] = a;
            weights[j * n + i] = a;
            degrees[i] += a;
            degrees[j] += a;
            sorted.push(a);
        }
    }
    sorted.sort_by(Real::total_cmp);
    // Row i's bound is d_i + c − Σ_{j≠i} |c − a_ij| = d_i + 2c − Σ_j |c − a_ij| (a_ii = 0, c >= 0).
    let bound_at = |c: Real| {
        weights
            .chunks_exact(n)
            .zip(&degrees)
            .map(|(row, degree)| degree + 2.0 * c - row.iter().map(|a| (c - a).abs()).sum::<Real>())
            .fold(Real::INFINITY, Real::min)
    };
    let mut known: Vec<Option<Real>> = vec![None; sorted.len()];
    let mut bound_at_weight = |k: usize| *known[k].get_or_insert_with(|| bound_at(sorted[k]));
    let (mut low, mut high) = (0, sorted.len() - 1);
    while low < high {
        let middle = (low + high) / 2;
        if bound_at_weight(middle) < bound_at_weight(middle + 1) {
            low = middle + 1;
        } else {
            high = middle;
        }
    }
    bound_at_weight(low)
}

/// A lower bound on h(r) = cos²(x), x = π r/(2 r_com), from the squared distance:
/// cos x >= 1 − x²/2 + x⁴/24 − x⁶/720 (the cosine's series stopped after a negative term),
/// and cos x >= 0 on [0, π/2], so h >= max(0, that)². Within 3e-4 of h on [0, r_com];
/// 0 beyond r_com, as h.
#[inline]
pub fn edge_weight_lower_bound(squared_distance: Real, comm_radius: Real) -> Real {
    if squared_distance > comm_radius * comm_radius {
        return 0.0;
    }
    let x2 = squared_distance * (PI * PI / 4.0) / (comm_radius * comm_radius);
    let cos_below = 1.0 - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0));
    let cos_below = cos_below.max(0.0);
    cos_below * cos_below
}

/// λ2 of the weighted complete graph on `points` and dλ2/dp for `points[local]`.
pub fn clique_algebraic_connectivity_gradient(points: &[Vec2], comm_radius: Real, local: usize) -> (Real, Vec2) {
    let n = points.len();
    if n < 2 || local >= n {
        return (clique_algebraic_connectivity(points, comm_radius), Vec2::zeros());
    }
    let clique = CliqueConnectivity::of(points.to_vec(), comm_radius);
    (clique.lambda2(), clique.gradient(local))
}

/// One clique's λ2 with what dλ2/dp of any of its members needs: the eigen-decomposition
/// is made once and serves every member (the controller asks it for each member in turn).
/// [`gradient`](Self::gradient) computes exactly what
/// [`clique_algebraic_connectivity_gradient`] gives for that member.
#[derive(Clone, Debug)]
pub struct CliqueConnectivity {
    points: Vec<Vec2>,
    comm_radius: Real,
    lambda2: Real,
    /// The eigen-decomposition of the shifted Laplacian (three or more points) with the
    /// width of the λ2 cluster.
    eigen: Option<(SymmetricEigen<Real, nalgebra::Dyn>, Real)>,
}

impl CliqueConnectivity {
    /// Solves the clique on `points` (two or more).
    pub fn of(points: Vec<Vec2>, comm_radius: Real) -> Self {
        if points.len() < 3 {
            let lambda2 = clique_algebraic_connectivity(&points, comm_radius);
            return Self { points, comm_radius, lambda2, eigen: None };
        }
        let eigen = SymmetricEigen::new(shifted_laplacian(&points, comm_radius));
        let lambda2 = eigen.eigenvalues.min();
        let scale = eigen.eigenvalues.iter().fold(lambda2.abs(), |m, &e| m.max(e.abs()));
        let tolerance = REPEATED_TOLERANCE * scale.max(Real::MIN_POSITIVE);
        Self { points, comm_radius, lambda2, eigen: Some((eigen, tolerance)) }
    }

    /// λ2 of the clique.
    pub fn lambda2(&self) -> Real {
        self.lambda2
    }

    /// dλ2/dp of `points[local]` (zero outside the clique or for fewer than two points).
    pub fn gradient(&self, local: usize) -> Vec2 {
        let (points, comm_radius) = (&self.points, self.comm_radius);
        let n = points.len();
        if n < 2 || local >= n {
            return Vec2::zeros();
        }
        let Some((eigen, tolerance)) = &self.eigen else {
            let offset = points[local] - points[1 - local];
            let r = offset.norm();
            if r < COINCIDENT {
                return Vec2::zeros();
            }
            return offset * (2.0 * edge_weight_derivative(r, comm_radius) / r);
        };
        let mut gradient = Vec2::zeros();
        let mut multiplicity = 0usize;
        for (index, &value) in eigen.eigenvalues.iter().enumerate() {
            if value - self.lambda2 > *tolerance {
                continue;
            }
            let v = eigen.eigenvectors.column(index);
            for j in (0..n).filter(|&j| j != local) {
                let offset = points[local] - points[j];
                let r = offset.norm();
                if r < COINCIDENT {
                    continue;
                }
                let difference = v[local] - v[j];
                gradient += offset * (difference * difference * edge_weight_derivative(r, comm_radius) / r);
            }
            multiplicity += 1;
        }
        gradient / multiplicity as Real
    }
}

/// L + s·11ᵀ/n with s above every eigenvalue of L: the constant vector (L's 0-mode)
/// moves to eigenvalue s, so the smallest eigenvalue is λ2 and its eigenspace is ⟂ 1
/// even when the weights leave the clique disconnected (λ1 = λ2 = 0).
fn shifted_laplacian(points: &[Vec2], comm_radius: Real) -> DMatrix<Real> {
    let n = points.len();
    // λ_max(L) <= 2 max weighted degree <= 2(n − 1), since a_ij <= 1.
    let shift = 2.0 * n as Real + 1.0;
    let mut laplacian = DMatrix::from_element(n, n, shift / n as Real);
    for i in 0..n {
        for j in (i + 1)..n {
            let a = edge_weight((points[i] - points[j]).norm(), comm_radius);
            laplacian[(i, j)] -= a;
            laplacian[(j, i)] -= a;
            laplacian[(i, i)] += a;
            laplacian[(j, j)] += a;
        }
    }
    laplacian
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec2;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const R_COM: Real = 5.0;

    fn finite_difference_gradient(points: &[Vec2], local: usize) -> Vec2 {
        let step = 1e-6;
        let mut gradient = Vec2::zeros();
        for axis in 0..2 {
            let mut plus = points.to_vec();
            let mut minus = points.to_vec();
            plus[local][axis] += step;
            minus[local][axis] -= step;
            gradient[axis] = (clique_algebraic_connectivity(&plus, R_COM)
                - clique_algebraic_connectivity(&minus, R_COM))
                / (2.0 * step);
        }
        gradient
    }

    #[test]
    fn gradient_matches_central_differences_on_random_cliques() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for trial in 0..200 {
            let n = 3 + trial % 4;
            let points: Vec<Vec2> =
                (0..n).map(|_| vec2(rng.random_range(0.0..3.5), rng.random_range(0.0..3.5))).collect();
            for local in 0..n {
                let (_, analytic) = clique_algebraic_connectivity_gradient(&points, R_COM, local);
                let numeric = finite_difference_gradient(&points, local);
                assert!((analytic - numeric).norm() < 1e-6 * (1.0 + numeric.norm()), "{analytic} vs {numeric}");
            }
        }
    }

    #[test]
    fn pair_has_twice_the_edge_weight() {
        let points = [vec2(0.0, 0.0), vec2(2.5, 0.0)];
        let (lambda2, gradient) = clique_algebraic_connectivity_gradient(&points, R_COM, 0);
        // h(2.5) = (1 + cos(π/2))/2 = 0.5; h'(2.5) = −π/10; the gradient pulls 0 toward 1.
        assert!((lambda2 - 1.0).abs() < 1e-12);
        assert!((gradient - vec2(2.0 * PI / 10.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn equilateral_triangle_lambda2_is_three_times_the_weight() {
        let points = [vec2(0.0, 0.0), vec2(2.0, 0.0), vec2(1.0, 3f64.sqrt())];
        let a = edge_weight(2.0, R_COM);
        let (lambda2, gradient) = clique_algebraic_connectivity_gradient(&points, R_COM, 0);
        assert!((lambda2 - 3.0 * a).abs() < 1e-12);
        // Repeated λ2 (multiplicity 2): the averaged gradient is the gradient of the mean
        // of the two top eigenvalues, 3a each, so it points from 0 toward the centroid.
        let toward_centroid = (vec2(1.0, 1.0 / 3f64.sqrt()) - points[0]).normalize();
        assert!((gradient.normalize() - toward_centroid).norm() < 1e-9);
        // Σ over an orthonormal eigenbasis of (v_0 − v_j)² = |e_0 − e_j|² = 2, averaged over
        // the two modes: 1, so ∇ = Σ_j h'(2)(p_0 − p_j)/2.
        let expected =
            -edge_weight_derivative(2.0, R_COM) * ((points[1] - points[0]) + (points[2] - points[0])).norm() / 2.0;
        assert!((gradient.norm() - expected).abs() < 1e-9, "{} vs {expected}", gradient.norm());
    }

    #[test]
    fn weightless_clique_has_zero_lambda2() {
        let points = [vec2(0.0, 0.0), vec2(5.0, 0.0), vec2(10.0, 0.0)];
        let (lambda2, _) = clique_algebraic_connectivity_gradient(&points, R_COM, 1);
        assert!(lambda2.abs() < 1e-12);
    }

    #[test]
    fn non_member_gets_no_gradient() {
        let positions = [vec2(0.0, 0.0), vec2(1.0, 0.0), vec2(9.0, 9.0)];
        let (lambda2, gradient) = algebraic_connectivity_gradient(&[0, 1], &positions, R_COM, 2);
        assert!((lambda2 - 2.0 * edge_weight(1.0, R_COM)).abs() < 1e-12);
        assert_eq!(gradient, Vec2::zeros());
    }

    #[test]
    fn the_circle_bound_stays_below_lambda2_and_beats_the_widest_edge() {
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let mut stronger = 0;
        for trial in 0..500 {
            let n = 2 + trial % 9;
            // Cliques along a line of a few metres, as a formation's arc gives them.
            let points: Vec<Vec2> =
                (0..n).map(|_| vec2(rng.random_range(0.0..4.8), rng.random_range(-0.5..0.5))).collect();
            let bound = algebraic_connectivity_lower_bound(&points, R_COM);
            let lambda2 = clique_algebraic_connectivity(&points, R_COM);
            assert!(bound <= lambda2 + 1e-12, "trial {trial}: bound {bound} above λ2 {lambda2}");
            let mut widest: Real = 0.0;
            for (k, p) in points.iter().enumerate() {
                for q in &points[k + 1..] {
                    widest = widest.max((p - q).norm());
                }
            }
            // Its weights are at most 3e-4 below h.
            let widest_edge_bound = n as Real * edge_weight(widest, R_COM);
            assert!(bound >= widest_edge_bound - 3e-4 * n as Real, "trial {trial}: {bound} below {widest_edge_bound}");
            if bound > 2.0 * widest_edge_bound + 0.05 {
                stronger += 1;
            }
        }
        assert!(stronger > 100, "the circle bound is much stronger on {stronger} of 500 cliques only");
        assert_eq!(algebraic_connectivity_lower_bound(&[vec2(1.0, 2.0)], R_COM), 0.0);
    }

    #[test]
    fn the_weight_bound_stays_below_the_weight_and_close_to_it() {
        let mut worst: Real = 0.0;
        for k in 0..=10_000 {
            let r = R_COM * 1.1 * k as Real / 10_000.0;
            let (h, below) = (edge_weight(r, R_COM), edge_weight_lower_bound(r * r, R_COM));
            assert!(below <= h + 1e-15, "r = {r}: {below} above {h}");
            worst = worst.max(h - below);
        }
        assert!(worst < 3e-4, "the bound is {worst} below h somewhere");
    }
}
