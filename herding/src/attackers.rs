//! The attacking swarm's strategy (SPEC.md §3, paper Eq. 1 with the sign fixed and the
//! plateaued kernel of Eq. 2), and its hidden hyper-parameters (Table II).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::dynamics::Robot;
use crate::geometry::{Disk, gap_squared_to_box};
use crate::math::{Real, Vec2, unit};
use crate::strings::Strings;

/// The hidden hyper-parameters of one swarm (one set per episode; defenders never see them).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttackerParams {
    /// k_ad: gain of the repulsion from the formation (and from obstacles).
    pub k_ad: Real,
    /// k_ap: gain of the attraction to p_p.
    pub k_ap: Real,
    /// k_aa: gain of the repulsion from the nearest other attacker.
    pub k_aa: Real,
    /// r_aa_safe: r1 of the attacker–attacker kernel, m.
    pub r_aa_safe: Real,
    /// r_aa_avo: r2 of the attacker–attacker kernel, m.
    pub r_aa_avo: Real,
    /// r_ad_safe: r1 of the attacker–formation kernel, m.
    pub r_ad_safe: Real,
    /// r_ad_avo: r2 of the attacker–formation kernel, m.
    pub r_ad_avo: Real,
}

impl AttackerParams {
    /// The fixed set used for the first 2000 training episodes (SPEC.md §3).
    pub fn fixed() -> Self {
        Self { k_ad: 10.0, k_ap: 6.67, k_aa: 4.0, r_aa_safe: 1.0, r_aa_avo: 2.0, r_ad_safe: 0.9, r_ad_avo: 10.0 }
    }
}

/// Ranges of Table II, each [lo, hi]; r_aa_avo is drawn in [max(lo, r_aa_safe + 0.5), hi].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HiddenRanges {
    /// k_ad range (Table II: [8, 12]).
    pub k_ad: [Real; 2],
    /// k_ap range ([5, 8]).
    pub k_ap: [Real; 2],
    /// k_aa range ([2, 4]).
    pub k_aa: [Real; 2],
    /// r_aa_safe range, m ([1, 2]).
    pub r_aa_safe: [Real; 2],
    /// r_aa_avo range, m ([2, 5]; the draw's lower end is raised to r_aa_safe + 0.5).
    pub r_aa_avo: [Real; 2],
    /// r_ad_safe range, m ([0.9, 1.8]).
    pub r_ad_safe: [Real; 2],
    /// r_ad_avo range, m ([7, 14]).
    pub r_ad_avo: [Real; 2],
}

impl Default for HiddenRanges {
    fn default() -> Self {
        Self {
            k_ad: [8.0, 12.0],
            k_ap: [5.0, 8.0],
            k_aa: [2.0, 4.0],
            r_aa_safe: [1.0, 2.0],
            r_aa_avo: [2.0, 5.0],
            r_ad_safe: [0.9, 1.8],
            r_ad_avo: [7.0, 14.0],
        }
    }
}

impl HiddenRanges {
    /// One draw of the hidden parameters, each uniform in its range (Table II), drawn in
    /// field order; r_aa_avo is uniform in [max(lo, r_aa_safe + 0.5), hi] so that r2 > r1
    /// (SPEC.md §3 choice). A range with lo >= hi yields lo.
    pub fn sample(&self, rng: &mut impl rand::Rng) -> AttackerParams {
        let k_ad = uniform(rng, self.k_ad);
        let k_ap = uniform(rng, self.k_ap);
        let k_aa = uniform(rng, self.k_aa);
        let r_aa_safe = uniform(rng, self.r_aa_safe);
        let r_aa_avo = uniform(rng, [self.r_aa_avo[0].max(r_aa_safe + 0.5), self.r_aa_avo[1]]);
        let r_ad_safe = uniform(rng, self.r_ad_safe);
        let r_ad_avo = uniform(rng, self.r_ad_avo);
        AttackerParams { k_ad, k_ap, k_aa, r_aa_safe, r_aa_avo, r_ad_safe, r_ad_avo }
    }
}

/// A uniform draw in [lo, hi] that consumes exactly one random value; lo when hi <= lo.
fn uniform(rng: &mut impl rand::Rng, [lo, hi]: [Real; 2]) -> Real {
    let t: Real = rng.random();
    if hi > lo { lo + (hi - lo) * t } else { lo }
}

/// Where the plateau starts: g is constant for r <= 1.01 r1 (SPEC.md §3).
const PLATEAU_FACTOR: Real = 1.01;

/// The Eq. 2 branch [1 + cos(π (r − r1)/(r2 − r1))] / (r − r1), valid for r > r1.
#[inline]
fn kernel_branch(r: Real, r1: Real, r2: Real) -> Real {
    let x = r - r1;
    (1.0 + (PI * x / (r2 - r1)).cos()) / x
}

/// The plateaued kernel g(r; r1, r2) of SPEC.md §3 (paper Eq. 2, fixed):
/// ```text
/// g(r) = [1 + cos(π (r − r1)/(r2 − r1))] / (r − r1)   for 1.01 r1 < r <= r2
///      = g(1.01 r1)                                     for r <= 1.01 r1
///      = 0                                              for r > r2
/// ```
/// E.g. g(1.5; 1, 2) = (1 + cos(π/2))/0.5 = 2. Expects 0 < r1 and 1.01 r1 < r2.
#[inline]
pub fn kernel(r: Real, r1: Real, r2: Real) -> Real {
    if r > r2 { 0.0 } else { kernel_branch(r.max(PLATEAU_FACTOR * r1), r1, r2) }
}

/// g'(r; r1, r2): the Eq. 2 branch's derivative at max(r, 1.01 r1) for r <= r2, else 0
/// (SPEC.md §3 fix: the plateau's zero slope would switch a repulsion off when robots are
/// closest). With x = r − r1 and a = π/(r2 − r1):
/// ```text
/// g'(r) = −[a x sin(a x) + 1 + cos(a x)] / x²
/// ```
#[inline]
pub fn kernel_derivative(r: Real, r1: Real, r2: Real) -> Real {
    if r > r2 {
        return 0.0;
    }
    let x = r.max(PLATEAU_FACTOR * r1) - r1;
    let a = PI / (r2 - r1);
    let (s, c) = (a * x).sin_cos();
    -(a * x * s + 1.0 + c) / (x * x)
}

/// What the attackers react to.
#[derive(Clone, Copy, Debug)]
pub struct AttackerInputs<'a> {
    /// True attacker states.
    pub attackers: &'a [Robot],
    /// True defender positions.
    pub defenders: &'a [Vec2],
    /// Effective strings between `defenders`.
    pub strings: &'a Strings,
    /// p_p, m.
    pub protected_centre: Vec2,
    /// Circular obstacles.
    pub obstacles: &'a [Disk],
    /// Attackers avoid obstacles (SPEC.md §3 choice; default true).
    pub avoid_obstacles: bool,
    /// The other sub-groups' defenders and strings (none for one team): the formation an
    /// attacker sees is every team's.
    pub others: &'a [Barrier<'a>],
}

/// One team's defender positions and the strings between them: what an attacker of
/// another sub-group also sees.
#[derive(Clone, Copy, Debug)]
pub struct Barrier<'a> {
    /// True defender positions.
    pub defenders: &'a [Vec2],
    /// Effective strings between `defenders`.
    pub strings: &'a Strings,
}

/// The obstacle kernel's band (r1, r2) = (0.3, 2.0) m (SPEC.md §3).
pub const OBSTACLE_BAND: (Real, Real) = (0.3, 2.0);

/// u_j for every attacker (paper Eq. 1, fixed; SPEC.md §3):
/// ```text
/// u_j = k_ad g(d_j; r_ad_safe, r_ad_avo) n_j          nearest formation point
///     + k_ap unit(p_p − p_j)                          attraction to the protected area
///     + k_aa g(d_aa; r_aa_safe, r_aa_avo) e_aa        nearest other attacker (M >= 2)
///     + k_ad g(d_obs; 0.3, 2.0) n_obs                 nearest obstacle surface (if avoiding)
/// ```
/// d_j is the distance to the nearest point of the formation: every defender (a point) and
/// every existing string segment, of this team and of the [`AttackerInputs::others`]; n_j, e_aa, n_obs are unit vectors away from the nearest
/// point, attacker and obstacle. Commands are not clipped here (the plant clips them).
pub fn attacker_commands(inputs: &AttackerInputs<'_>, params: &AttackerParams) -> Vec<Vec2> {
    let own = Barrier { defenders: inputs.defenders, strings: inputs.strings };
    let outlines: Vec<Outline<'_>> = std::iter::once(&own).chain(inputs.others).map(Outline::of).collect();
    inputs
        .attackers
        .iter()
        .enumerate()
        .map(|(j, attacker)| {
            let p = attacker.position;
            let mut u = params.k_ap * unit(inputs.protected_centre - p);
            if let Some(nearest) = nearest_formation_point(p, &outlines) {
                let away = p - nearest;
                u += params.k_ad * kernel(away.norm(), params.r_ad_safe, params.r_ad_avo) * unit(away);
            }
            if let Some(other) = nearest_other_attacker(j, inputs.attackers) {
                let away = p - other;
                u += params.k_aa * kernel(away.norm(), params.r_aa_safe, params.r_aa_avo) * unit(away);
            }
            let obstacle = inputs.avoid_obstacles.then(|| nearest_obstacle_surface(p, inputs.obstacles)).flatten();
            if let Some((gap, away)) = obstacle {
                let (r1, r2) = OBSTACLE_BAND;
                u += params.k_ad * kernel(gap, r1, r2) * away;
            }
            u
        })
        .collect()
}

/// One team's formation as every attacker of a step searches it: its defender positions,
/// and its existing string segments with what their bounding-box test needs, made once per
/// step instead of once per attacker.
struct Outline<'a> {
    defenders: &'a [Vec2],
    segments: Vec<OutlineSegment>,
}

/// A string segment [a, b], its bounding box and |a.x| + |a.y| + |b.x| + |b.y|.
#[derive(Clone, Copy)]
struct OutlineSegment {
    a: Vec2,
    b: Vec2,
    low: Vec2,
    high: Vec2,
    size: Real,
}

impl<'a> Outline<'a> {
    fn of(team: &Barrier<'a>) -> Self {
        let segments = team
            .strings
            .segments(team.defenders)
            .map(|(a, b)| OutlineSegment {
                a,
                b,
                low: Vec2::new(a.x.min(b.x), a.y.min(b.y)),
                high: Vec2::new(a.x.max(b.x), a.y.max(b.y)),
                size: a.x.abs() + a.y.abs() + b.x.abs() + b.y.abs(),
            })
            .collect();
        Self { defenders: team.defenders, segments }
    }
}

/// The nearest point of the formations to `p`: the defenders and the existing strings of
/// every team, in that order.
fn nearest_formation_point(p: Vec2, teams: &[Outline<'_>]) -> Option<Vec2> {
    let mut best: Option<(Real, Vec2)> = None;
    let consider = |best: &mut Option<(Real, Vec2)>, q: Vec2| {
        let d2 = (p - q).norm_squared();
        if best.is_none_or(|(b, _)| d2 < b) {
            *best = Some((d2, q));
        }
    };
    let p_size = 1.0 + p.x.abs() + p.y.abs();
    for team in teams {
        for &q in team.defenders {
            consider(&mut best, q);
        }
        for s in &team.segments {
            if best.is_some_and(|(nearest, _)| segment_clearly_farther(p, p_size, s, nearest)) {
                continue;
            }
            consider(&mut best, nearest_point_on_segment(p, s.a, s.b));
        }
    }
    best.map(|(_, q)| q)
}

/// Whether every point of segment `s` is clearly farther from `p` than the squared
/// distance `than`, by the segment's bounding box: its nearest point could not be taken.
/// The margin (`p_size` is 1 + |p.x| + |p.y|) is wider than any rounding of that point and
/// of its squared distance, so the choice is the one the exact comparison makes.
#[inline]
fn segment_clearly_farther(p: Vec2, p_size: Real, s: &OutlineSegment, than: Real) -> bool {
    gap_squared_to_box(p, s.low, s.high, 1e-9 * (p_size + s.size)) > than * (1.0 + 1e-9)
}

/// The point of [a, b] nearest to `p` (a when a = b).
#[inline]
fn nearest_point_on_segment(p: Vec2, a: Vec2, b: Vec2) -> Vec2 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2 == 0.0 { a } else { a + ab * ((p - a).dot(&ab) / len2).clamp(0.0, 1.0) }
}

/// The position of the attacker nearest to attacker `j`, if there is another.
fn nearest_other_attacker(j: usize, attackers: &[Robot]) -> Option<Vec2> {
    let p = attackers[j].position;
    attackers
        .iter()
        .enumerate()
        .filter(|&(k, _)| k != j)
        .map(|(_, a)| ((a.position - p).norm_squared(), a.position))
        .min_by(|x, y| x.0.total_cmp(&y.0))
        .map(|(_, q)| q)
}

/// Distance from `p` to the nearest obstacle surface (negative inside) and the unit vector
/// away from that obstacle's centre.
fn nearest_obstacle_surface(p: Vec2, obstacles: &[Disk]) -> Option<(Real, Vec2)> {
    obstacles
        .iter()
        .map(|o| {
            let away = p - o.centre;
            (away.norm() - o.radius, unit(away))
        })
        .min_by(|x, y| x.0.total_cmp(&y.0))
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::dynamics::{Limits, integrate};
    use crate::math::{heading_vector, vec2};

    const SUPERIOR: Limits = Limits { v_max: 2.5, u_max: 20.0 };

    #[test]
    fn kernel_branch_matches_hand_values() {
        // (1 + cos(π/2)) / 0.5 = 2.
        assert!((kernel(1.5, 1.0, 2.0) - 2.0).abs() < 1e-12);
        // r1 = 1, r2 = 3, r = 1.5: (1 + cos(π/4)) / 0.5.
        let expected = (1.0 + (PI / 4.0).cos()) / 0.5;
        assert!((kernel(1.5, 1.0, 3.0) - expected).abs() < 1e-12);
        // At r2 the branch reaches 0.
        assert!(kernel(2.0, 1.0, 2.0).abs() < 1e-12);
    }

    #[test]
    fn kernel_is_flat_on_the_plateau() {
        // g(1.01 r1) = (1 + cos(0.01 π)) / 0.01 for r1 = 1, r2 = 2.
        let plateau = (1.0 + (0.01 * PI).cos()) / 0.01;
        for r in [0.0, 0.5, 1.0, 1.01] {
            assert!((kernel(r, 1.0, 2.0) - plateau).abs() < 1e-9, "r = {r}");
        }
        assert!(kernel(1.02, 1.0, 2.0) < plateau);
    }

    #[test]
    fn kernel_vanishes_beyond_r2() {
        assert_eq!(kernel(2.000001, 1.0, 2.0), 0.0);
        assert_eq!(kernel(50.0, 0.9, 10.0), 0.0);
        assert_eq!(kernel_derivative(2.5, 1.0, 2.0), 0.0);
    }

    #[test]
    fn kernel_derivative_matches_hand_value_and_finite_differences() {
        // At r = 1.5, r1 = 1, r2 = 2: −(π·0.5·1 + 1 + 0)/0.25.
        let expected = -(PI * 0.5 + 1.0) / 0.25;
        assert!((kernel_derivative(1.5, 1.0, 2.0) - expected).abs() < 1e-12);
        let (r1, r2) = (0.9, 10.0);
        let h = 1e-6;
        for r in [0.95, 1.2, 2.0, 5.0, 9.5] {
            let fd = (kernel(r + h, r1, r2) - kernel(r - h, r1, r2)) / (2.0 * h);
            let d = kernel_derivative(r, r1, r2);
            assert!((fd - d).abs() <= 1e-5 * d.abs().max(1.0), "r = {r}: {fd} vs {d}");
        }
        // On the plateau: the branch slope at 1.01 r1, not zero.
        let at_plateau_edge = kernel_derivative(PLATEAU_FACTOR * r1, r1, r2);
        assert!(at_plateau_edge < -1.0);
        assert_eq!(kernel_derivative(0.1, r1, r2), at_plateau_edge);
    }

    #[test]
    fn hidden_draws_stay_in_table_ii_ranges() {
        let ranges = HiddenRanges::default();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let inside = |x: Real, [lo, hi]: [Real; 2]| (lo..=hi).contains(&x);
        for _ in 0..2000 {
            let p = ranges.sample(&mut rng);
            assert!(inside(p.k_ad, ranges.k_ad));
            assert!(inside(p.k_ap, ranges.k_ap));
            assert!(inside(p.k_aa, ranges.k_aa));
            assert!(inside(p.r_aa_safe, ranges.r_aa_safe));
            assert!(inside(p.r_aa_avo, ranges.r_aa_avo));
            assert!(p.r_aa_avo >= p.r_aa_safe + 0.5);
            assert!(inside(p.r_ad_safe, ranges.r_ad_safe));
            assert!(inside(p.r_ad_avo, ranges.r_ad_avo));
        }
    }

    #[test]
    fn hidden_draws_cover_their_ranges() {
        let ranges = HiddenRanges::default();
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let draws: Vec<AttackerParams> = (0..2000).map(|_| ranges.sample(&mut rng)).collect();
        let min = draws.iter().map(|p| p.k_ad).fold(Real::INFINITY, Real::min);
        let max = draws.iter().map(|p| p.k_ad).fold(Real::NEG_INFINITY, Real::max);
        assert!(min < 8.1 && max > 11.9, "k_ad spans [{min}, {max}]");
    }

    fn inputs<'a>(
        attackers: &'a [Robot],
        defenders: &'a [Vec2],
        strings: &'a Strings,
        obstacles: &'a [Disk],
    ) -> AttackerInputs<'a> {
        AttackerInputs {
            attackers,
            defenders,
            strings,
            protected_centre: vec2(0.0, 0.0),
            obstacles,
            avoid_obstacles: true,
            others: &[],
        }
    }

    #[test]
    fn lone_attacker_without_defenders_is_pulled_to_the_protected_area() {
        let params = AttackerParams::fixed();
        let mut attacker = [Robot::at_rest(vec2(30.0, 40.0))];
        let strings = Strings::default();
        let u = attacker_commands(&inputs(&attacker, &[], &strings, &[]), &params);
        assert!((u[0] - vec2(-0.6, -0.8) * params.k_ap).norm() < 1e-12);
        for _ in 0..300 {
            let u = attacker_commands(&inputs(&attacker, &[], &strings, &[]), &params);
            integrate(&SUPERIOR, 0.1, &mut attacker[0], u[0]);
        }
        assert!(attacker[0].position.norm() < 2.0, "ended at {:?}", attacker[0].position);
    }

    #[test]
    fn an_attacker_is_repelled_by_another_sub_groups_string_too() {
        let attacker = [Robot::at_rest(vec2(0.0, 7.0))];
        let params = AttackerParams::fixed();
        let (none, far) = (Strings { present: vec![false] }, [vec2(40.0, 40.0)]);
        let alone = attacker_commands(&inputs(&attacker, &far, &none, &[]), &params);
        let defenders = [vec2(-1.5, 5.0), vec2(1.5, 5.0)];
        let string = Strings { present: vec![true, true] };
        let others = [Barrier { defenders: &defenders, strings: &string }];
        let seen =
            attacker_commands(&AttackerInputs { others: &others, ..inputs(&attacker, &far, &none, &[]) }, &params);
        let expected = params.k_ad * kernel(2.0, 0.9, 10.0) - params.k_ap;
        assert!((seen[0] - vec2(0.0, expected)).norm() < 1e-9, "the other team's string, 2 m below: {}", seen[0]);
        assert!((alone[0] - vec2(0.0, -params.k_ap)).norm() < 1e-3, "its own team is far: {}", alone[0]);
    }

    /// The search without the bounding-box pruning.
    fn every_formation_point_considered(p: Vec2, defenders: &[Vec2], strings: &Strings) -> Option<Vec2> {
        let points = defenders
            .iter()
            .copied()
            .chain(strings.segments(defenders).map(|(a, b)| nearest_point_on_segment(p, a, b)));
        let mut best: Option<(Real, Vec2)> = None;
        for q in points.collect::<Vec<_>>() {
            let d2 = (p - q).norm_squared();
            if best.is_none_or(|(b, _)| d2 < b) {
                best = Some((d2, q));
            }
        }
        best.map(|(_, q)| q)
    }

    proptest::proptest! {
        #[test]
        fn the_pruned_nearest_point_is_the_exhaustive_one_to_the_last_bit(
            ring in proptest::collection::vec((-20.0f64..20.0, -20.0f64..20.0), 2..30),
            present in proptest::collection::vec(proptest::bool::weighted(0.8), 30),
            on_segment in 0usize..30,
            along in 0.0f64..1.0,
            free in (-25.0f64..25.0, -25.0f64..25.0),
        ) {
            let defenders: Vec<Vec2> = ring.iter().map(|&(x, y)| vec2(x, y)).collect();
            let n = defenders.len();
            let strings = Strings { present: present[..n].to_vec() };
            let barrier = Barrier { defenders: &defenders, strings: &strings };
            // A free point, and one on (or a rounding away from) a string.
            let (a, b) = (defenders[on_segment % n], defenders[(on_segment + 1) % n]);
            for p in [vec2(free.0, free.1), a + (b - a) * along] {
                let pruned = nearest_formation_point(p, &[Outline::of(&barrier)]);
                let exhaustive = every_formation_point_considered(p, &defenders, &strings);
                proptest::prop_assert_eq!(pruned, exhaustive);
            }
        }
    }

    #[test]
    fn nearest_formation_point_includes_string_interiors() {
        // Two defenders 3 m apart with a string; the attacker faces the string's middle.
        let defenders = [vec2(-1.5, 5.0), vec2(1.5, 5.0)];
        let attacker = [Robot::at_rest(vec2(0.0, 7.0))];
        let params = AttackerParams::fixed();
        let with = Strings { present: vec![true, true] };
        let without = Strings { present: vec![false, false] };
        let u_with = attacker_commands(&inputs(&attacker, &defenders, &with, &[]), &params);
        let u_without = attacker_commands(&inputs(&attacker, &defenders, &without, &[]), &params);
        // d = 2 to the string: k_ad g(2; 0.9, 10) straight up, minus the pull k_ap down.
        let expected = params.k_ad * kernel(2.0, 0.9, 10.0) - params.k_ap;
        assert!((u_with[0] - vec2(0.0, expected)).norm() < 1e-9);
        // Without the string the nearest point is a defender at distance sqrt(1.5² + 2²) = 2.5.
        let push = params.k_ad * kernel(2.5, 0.9, 10.0);
        assert!((u_without[0].y - (push * 0.8 - params.k_ap)).abs() < 1e-9);
    }

    #[test]
    fn attackers_repel_each_other_and_obstacles() {
        let params = AttackerParams::fixed();
        let strings = Strings::default();
        // Two attackers side by side, equally far from p_p: the x components push apart.
        let pair = [Robot::at_rest(vec2(-0.75, 20.0)), Robot::at_rest(vec2(0.75, 20.0))];
        let u = attacker_commands(&inputs(&pair, &[], &strings, &[]), &params);
        let push = params.k_aa * kernel(1.5, params.r_aa_safe, params.r_aa_avo);
        assert!(push > 0.0);
        assert!((u[0].x - (-push + params.k_ap * 0.75 / pair[0].position.norm())).abs() < 1e-9);
        assert!((u[0].x + u[1].x).abs() < 1e-12);
        // An obstacle 1 m below the attacker's surface pushes it up; off, only the pull remains.
        let obstacle = [Disk { centre: vec2(0.0, 17.0), radius: 2.0 }];
        let lone = [Robot::at_rest(vec2(0.0, 20.0))];
        let u = attacker_commands(&inputs(&lone, &[], &strings, &obstacle), &params);
        let expected = params.k_ad * kernel(1.0, 0.3, 2.0) - params.k_ap;
        assert!((u[0] - vec2(0.0, expected)).norm() < 1e-9);
        let mut blind = inputs(&lone, &[], &strings, &obstacle);
        blind.avoid_obstacles = false;
        assert!((attacker_commands(&blind, &params)[0] - vec2(0.0, -params.k_ap)).norm() < 1e-12);
    }

    #[test]
    fn a_closed_string_is_never_crossed() {
        // A closed ring of 12 defenders round p_p, radius 5.5 m: chords 2.85 m <= 3.15 m.
        let n = 12;
        let radius = 5.5;
        let defenders: Vec<Vec2> = (0..n).map(|i| heading_vector(2.0 * PI * i as Real / n as Real) * radius).collect();
        let strings = Strings { present: vec![true; n] };
        let inradius = radius * (PI / n as Real).cos();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut sets = vec![AttackerParams::fixed()];
        sets.extend((0..5).map(|_| HiddenRanges::default().sample(&mut rng)));
        // Weakest repulsion against the strongest pull in Table II.
        sets.push(AttackerParams {
            k_ad: 8.0,
            k_ap: 8.0,
            k_aa: 4.0,
            r_aa_safe: 2.0,
            r_aa_avo: 5.0,
            r_ad_safe: 0.9,
            r_ad_avo: 7.0,
        });
        for params in sets {
            // Three attackers aimed at a vertex, a string's middle and in between.
            let mut attackers: Vec<Robot> = [0.0, PI / 12.0, PI / 24.0]
                .iter()
                .map(|&a| Robot { position: heading_vector(a) * 20.0, velocity: heading_vector(a) * -2.5 })
                .collect();
            for _ in 0..2000 {
                let u = attacker_commands(&inputs(&attackers, &defenders, &strings, &[]), &params);
                for (a, &c) in attackers.iter_mut().zip(&u) {
                    integrate(&SUPERIOR, 0.1, a, c);
                }
                for a in &attackers {
                    assert!(a.position.norm() > inradius, "{params:?}: attacker at {:?}", a.position);
                }
            }
        }
    }
}
