//! Scale-adaptive transfer and barrier correction (SPEC.md §9, Appendices D, E).
//! Turns θ at policy scale into the deployment values ζ', β' the slots use.
//!
//! ```text
//! ρ_g  = max(N/N_π, 1)
//! β'   = clip(κ_β β, π/4, 2π(N − 0.5)/N),   κ_β = ((N − 1)/N) / ((N_π − 1)/N_π)
//! paper:      z = f χ (N_π/N) ζ,  χ = max(r_att/r_att_ref, 1),  f = 1.1 if N > 2N_π else 1
//! consistent: z = κ (N_π/N) ζ,    κ = max(r_att/r_att_ref, 1)
//! C(z) = z                                   if z <= λ_str r_str   (correction on)
//!      = min(z/(ρ_g λ_str), λ_str r_str)     otherwise
//! C(z) = min(z, r_str)                                             (correction off)
//! ζ'   = max(r_d1/2, C(z))
//! p_c' = p_c + w (b_π − b')   for N > 2 N_π (the bottom anchor, our addition; w = 0.6)
//! ```
//! At N = N_π the transfer is the identity (χ = 1, z = ζ, β' = β); the barrier
//! correction and the r_d1/2 floor still apply, and are the identity too for
//! λ_str = 1 and ζ in the policy box. Worked number: N = 50, ζ = 2, r_att = 7 m gives
//! χ = 2, z = 1.1 · 2 · 0.16 · 2 = 0.704 m, and the closed β = 2π·7/8 maps to the
//! closed β' = 2π·49/50.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::{ArcGeometry, Formation};
use crate::math::{Real, Vec2};

/// θ as deployed: the same centroid and heading, deployment chord ζ' and opening β'.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Deployment {
    /// p_c, m.
    pub centroid: Vec2,
    /// φ, rad.
    pub heading: Real,
    /// ζ', m.
    pub chord: Real,
    /// β', rad.
    pub opening: Real,
}

/// `paper` (SPEC.md §9 as the paper) or `consistent` (the ring-to-swarm ratio is physical).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TransferMode {
    /// z = f χ (N_π/N) ζ and r_att_π = (N_π/N) r_att, as the paper.
    #[default]
    Paper,
    /// z = κ (N_π/N) ζ and r_att_π = r_att/κ, κ = max(r_att/r_att_ref, 1): the
    /// ring-to-swarm ratio the policy sees is the physical one.
    Consistent,
}

/// Everything the transfer needs besides θ and the swarm radius.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TransferConfig {
    /// paper | consistent (default paper).
    pub mode: TransferMode,
    /// Barrier correction on (default true); off means C(z) = min(z, r_str).
    pub barrier_correction: bool,
    /// f applied when N > 2 N_π (default 1.1).
    pub large_scale_factor: Real,
    /// w of the bottom anchor, for N > 2 N_π (default 0.6; 0 is SPEC.md §9's transfer):
    /// the deployed centroid moves by w (b_π − b'), toward the arc bottom the policy
    /// decided ([`bottom_anchor_shift`]).
    pub bottom_anchor: Real,
}

impl Default for TransferConfig {
    fn default() -> Self {
        Self {
            mode: TransferMode::Paper,
            barrier_correction: true,
            large_scale_factor: 1.1,
            bottom_anchor: DEFAULT_BOTTOM_ANCHOR,
        }
    }
}

/// Inputs of the transfer that come from the model parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransferContext {
    /// N, the deployed team size.
    pub team_size: usize,
    /// N_π, the team size the policy was trained on (8).
    pub trained_team_size: usize,
    /// r_att_ref, m (3.5).
    pub reference_swarm_radius: Real,
    /// λ_str (1.0).
    pub barrier_coefficient: Real,
    /// r_str nominal, m (3.0).
    pub barrier_threshold: Real,
    /// r_d1, m (1.0); ζ' >= r_d1/2.
    pub slot_spacing: Real,
}

/// The deployment of θ (SPEC.md §9): β' = clip(κ_β β, π/4, 2π(N−0.5)/N), ζ' = max(r_d1/2, C(z)).
/// At N = N_π there is no transfer: ζ' = ζ, β' = β. `swarm_radius` is r_att from the estimates.
pub fn deploy(theta: &Formation, swarm_radius: Real, ctx: &TransferContext, cfg: &TransferConfig) -> Deployment {
    let (scaled_chord, opening) = if ctx.team_size == ctx.trained_team_size {
        (theta.chord, theta.opening)
    } else {
        (transferred_chord(theta.chord, swarm_radius, ctx, cfg), transferred_opening(theta.opening, ctx))
    };
    let corrected = if cfg.barrier_correction {
        barrier_correction(scaled_chord, ctx)
    } else {
        scaled_chord.min(ctx.barrier_threshold)
    };
    let transferred = Deployment {
        centroid: theta.centroid,
        heading: theta.heading,
        chord: corrected.max(chord_floor(ctx)),
        opening,
    };
    Deployment { centroid: theta.centroid + bottom_anchor_shift(theta, &transferred, ctx, cfg), ..transferred }
}

/// The share w of the bottom anchor that the default transfer applies (`[model.transfer]
/// bottom_anchor`): chosen from the sweep of RESULTS.md §7 (0.2-1.0; 0.5-0.8 deliver alike
/// at 30 + 15 to 50 + 20 with the team-size policy).
pub const DEFAULT_BOTTOM_ANCHOR: Real = 0.6;

/// The bottom anchor, our addition to SPEC.md §9 for teams beyond 2 N_π (where the paper's
/// large-scale factor f applies too): w (b_π − b'), where b_π is the bottom (the middle of
/// the chain, SPEC.md §5) of the arc the policy decided, N_π defenders on θ's own ζ and β,
/// and b' the bottom of the arc deployed, N defenders on ζ' and β', both about θ's p_c.
///
/// Why: the transfer makes the ring of a large team f χ times the ring the policy pictures
/// for its ζ, while p_c and every distance in the state stay physical. The deployed chain
/// sags behind p_c by R'(1 − S'_N) instead of R_π(1 − S_π), 1-2 m more for 40 defenders,
/// so the barrier stands that much nearer p_p than the one the policy placed; a loop of
/// radius 11 m closed about a centre 10 m from p_p then has p_p on its edge. Moving the
/// deployment by w of that difference along e(φ) puts the barrier back where the policy
/// put it (w = 1) or part of the way. For w in [0, 1] a closed ring moved so still holds
/// what the pictured ring held: its centre moves by w (R' − R_π) <= R' − R_π, so the larger
/// circle contains the pictured one (at w = 1 they touch at the bottom). Zero (no shift)
/// for teams of at most 2 N_π and for w = 0.
pub fn bottom_anchor_shift(
    theta: &Formation,
    deployed: &Deployment,
    ctx: &TransferContext,
    cfg: &TransferConfig,
) -> Vec2 {
    if cfg.bottom_anchor == 0.0 || ctx.team_size <= 2 * ctx.trained_team_size {
        return Vec2::zeros();
    }
    let pictured =
        Deployment { centroid: theta.centroid, heading: theta.heading, chord: theta.chord, opening: theta.opening };
    let pictured_bottom = ArcGeometry::of_slots(&pictured, ctx.trained_team_size, ctx.slot_spacing).bottom;
    let deployed_bottom = ArcGeometry::of_slots(deployed, ctx.team_size, ctx.slot_spacing).bottom;
    (pictured_bottom - deployed_bottom) * cfg.bottom_anchor
}

/// r_d1/2: no deployed chord ζ' is shorter.
pub fn chord_floor(ctx: &TransferContext) -> Real {
    ctx.slot_spacing / 2.0
}

/// λ_str r_str: the effective barrier threshold, where the correction caps the chord.
pub fn effective_threshold(ctx: &TransferContext) -> Real {
    ctx.barrier_coefficient * ctx.barrier_threshold
}

/// κ_β = ((N − 1)/N) / ((N_π − 1)/N_π): maps the closed opening of N_π onto that of N.
pub fn opening_factor(ctx: &TransferContext) -> Real {
    let n = ctx.team_size as Real;
    let n_pi = ctx.trained_team_size as Real;
    ((n - 1.0) / n) / ((n_pi - 1.0) / n_pi)
}

/// β' = clip(κ_β β, π/4, 2π(N − 0.5)/N) (N ≠ N_π).
fn transferred_opening(opening: Real, ctx: &TransferContext) -> Real {
    let n = ctx.team_size as Real;
    (opening_factor(ctx) * opening).clamp(PI / 4.0, 2.0 * PI * (n - 0.5) / n)
}

/// max(r_att/r_att_ref, 1): χ of the paper mode, κ of the consistent mode.
fn swarm_enlargement(swarm_radius: Real, ctx: &TransferContext) -> Real {
    (swarm_radius / ctx.reference_swarm_radius).max(1.0)
}

/// z before the barrier correction (N ≠ N_π).
fn transferred_chord(chord: Real, swarm_radius: Real, ctx: &TransferContext, cfg: &TransferConfig) -> Real {
    let size_ratio = ctx.trained_team_size as Real / ctx.team_size as Real;
    let enlargement = swarm_enlargement(swarm_radius, ctx);
    match cfg.mode {
        TransferMode::Paper => {
            let large_scale = if ctx.team_size > 2 * ctx.trained_team_size { cfg.large_scale_factor } else { 1.0 };
            large_scale * enlargement * size_ratio * chord
        }
        TransferMode::Consistent => enlargement * size_ratio * chord,
    }
}

/// C(z) of Appendix E: z when within the effective threshold λ_str r_str, else
/// min(z/(ρ_g λ_str), λ_str r_str) with ρ_g = max(N/N_π, 1).
pub fn barrier_correction(z: Real, ctx: &TransferContext) -> Real {
    let effective = effective_threshold(ctx);
    if z <= effective {
        return z;
    }
    let group_advantage = (ctx.team_size as Real / ctx.trained_team_size as Real).max(1.0);
    (z / (group_advantage * ctx.barrier_coefficient)).min(effective)
}

/// r_att_π: the swarm radius as the policy sees it ((N_π/N) r_att in `paper`, r_att/κ in `consistent`;
/// r_att itself at N = N_π).
pub fn policy_swarm_radius(swarm_radius: Real, ctx: &TransferContext, cfg: &TransferConfig) -> Real {
    if ctx.team_size == ctx.trained_team_size {
        return swarm_radius;
    }
    match cfg.mode {
        TransferMode::Paper => ctx.trained_team_size as Real / ctx.team_size as Real * swarm_radius,
        TransferMode::Consistent => swarm_radius / swarm_enlargement(swarm_radius, ctx),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{heading_vector, vec2};

    fn ctx(team_size: usize, barrier_coefficient: Real) -> TransferContext {
        TransferContext {
            team_size,
            trained_team_size: 8,
            reference_swarm_radius: 3.5,
            barrier_coefficient,
            barrier_threshold: 3.0,
            slot_spacing: 1.0,
        }
    }

    fn theta(chord: Real, opening: Real) -> Formation {
        Formation { centroid: vec2(4.0, -1.0), heading: 0.7, chord, opening }
    }

    fn close(a: Real, b: Real) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn trained_team_size_deploys_theta_unchanged() {
        let cfg = TransferConfig::default();
        for (chord, opening, radius) in [(0.8, PI / 4.0, 1.0), (3.0, 2.0 * PI * 7.5 / 8.0, 9.0), (1.7, 2.0, 3.5)] {
            let t = theta(chord, opening);
            let d = deploy(&t, radius, &ctx(8, 1.0), &cfg);
            assert_eq!((d.centroid, d.heading, d.chord, d.opening), (t.centroid, t.heading, chord, opening));
            assert_eq!(policy_swarm_radius(radius, &ctx(8, 1.0), &cfg), radius);
            let consistent = TransferConfig { mode: TransferMode::Consistent, ..cfg };
            assert_eq!(deploy(&t, radius, &ctx(8, 1.0), &consistent).chord, chord);
        }
    }

    #[test]
    fn fifty_defenders_map_the_closed_opening_to_their_own_closed_opening() {
        let k = opening_factor(&ctx(50, 1.0));
        assert!(close(k, 0.98 / 0.875)); // 1.12
        let d = deploy(&theta(2.0, 2.0 * PI * 7.0 / 8.0), 7.0, &ctx(50, 1.0), &TransferConfig::default());
        assert!(close(d.opening, 2.0 * PI * 49.0 / 50.0));
        // π/3 · 1.12 = 1.1729
        let d = deploy(&theta(2.0, PI / 3.0), 7.0, &ctx(50, 1.0), &TransferConfig::default());
        assert!(close(d.opening, 1.12 * PI / 3.0));
        // Clipped: π/4 · (N=4: (3/4)/(7/8) = 6/7) is below π/4.
        let d = deploy(&theta(2.0, PI / 4.0), 7.0, &ctx(4, 1.0), &TransferConfig::default());
        assert!(close(d.opening, PI / 4.0));
        // Clipped above: 2π·7.5/8 · 1.12 = 2.1π > 2π·49.5/50 = 1.98π.
        let d = deploy(&theta(2.0, 2.0 * PI * 7.5 / 8.0), 7.0, &ctx(50, 1.0), &TransferConfig::default());
        assert!(close(d.opening, 2.0 * PI * 49.5 / 50.0));
    }

    #[test]
    fn fifty_defenders_scale_the_chord_by_swarm_size_team_size_and_large_scale_factor() {
        // χ = 7/3.5 = 2, f = 1.1: z = 1.1 · 2 · (8/50) · 2 = 0.704 m.
        let cfg = TransferConfig::default();
        let d = deploy(&theta(2.0, 2.0), 7.0, &ctx(50, 1.0), &cfg);
        assert!(close(d.chord, 0.704), "{}", d.chord);
        assert!(close(policy_swarm_radius(7.0, &ctx(50, 1.0), &cfg), 1.12));
        // A small swarm: χ = 1, z = 1.1 · 0.16 · 2 = 0.352 → floored at r_d1/2 = 0.5.
        assert!(close(deploy(&theta(2.0, 2.0), 2.0, &ctx(50, 1.0), &cfg).chord, 0.5));
        // Consistent: z = 2 · 0.16 · 2 = 0.64, r_att_π = 7/2 = 3.5.
        let consistent = TransferConfig { mode: TransferMode::Consistent, ..cfg };
        assert!(close(deploy(&theta(2.0, 2.0), 7.0, &ctx(50, 1.0), &consistent).chord, 0.64));
        assert!(close(policy_swarm_radius(7.0, &ctx(50, 1.0), &consistent), 3.5));
        assert!(close(policy_swarm_radius(2.0, &ctx(50, 1.0), &consistent), 2.0));
    }

    #[test]
    fn large_scale_factor_applies_only_beyond_twice_the_trained_size() {
        let cfg = TransferConfig::default();
        // N = 16 = 2N_π: f = 1; z = 2 · 0.5 · 3 = 3.0 → C = 3.0 (not > λ r_str).
        assert!(close(deploy(&theta(3.0, 2.0), 7.0, &ctx(16, 1.0), &cfg).chord, 3.0));
        // N = 17: f = 1.1; z = 1.1 · 2 · (8/17) · 3 = 3.1059 > 3 → min(3.1059/(17/8), 3) = 1.4616.
        let z: Real = 1.1 * 2.0 * 8.0 / 17.0 * 3.0;
        let d = deploy(&theta(3.0, 2.0), 7.0, &ctx(17, 1.0), &cfg);
        assert!(close(d.chord, z / (17.0 / 8.0)), "{}", d.chord);
    }

    #[test]
    fn the_bottom_anchor_puts_a_large_teams_arc_bottom_where_the_policy_decided_it() {
        let full = TransferConfig { bottom_anchor: 1.0, ..TransferConfig::default() };
        let forward = heading_vector(0.7);
        for opening in [3.0, 2.0 * PI * 7.5 / 8.0] {
            let t = theta(2.84, opening);
            let pictured = Deployment { centroid: t.centroid, heading: t.heading, chord: t.chord, opening: t.opening };
            let pictured_bottom = ArcGeometry::of_slots(&pictured, 8, 1.0).bottom;
            // 40 defenders around a swarm of radius 4.55 m: χ = 1.3.
            let anchored = deploy(&t, 4.55, &ctx(40, 1.0), &full);
            let bottom = ArcGeometry::of_slots(&anchored, 40, 1.0).bottom;
            assert!((bottom - pictured_bottom).norm() < 1e-9, "β = {opening}: {bottom:?} against {pictured_bottom:?}");
            // The shift is along e(φ), toward the opening, by 1.2-1.5 m here.
            let shift = anchored.centroid - t.centroid;
            let along = shift.dot(&forward);
            assert!((1.0..2.0).contains(&along), "β = {opening}: {along} m");
            assert!((shift - forward * along).norm() < 1e-9);
            // The default takes 0.6 of it; w = 0 is SPEC.md §9's deployment.
            let default = deploy(&t, 4.55, &ctx(40, 1.0), &TransferConfig::default());
            assert!(((default.centroid - t.centroid) - shift * DEFAULT_BOTTOM_ANCHOR).norm() < 1e-12);
            let none = TransferConfig { bottom_anchor: 0.0, ..full };
            assert_eq!(deploy(&t, 4.55, &ctx(40, 1.0), &none).centroid, t.centroid);
            assert_eq!((default.chord, default.opening), (anchored.chord, anchored.opening), "only p_c moves");
        }
        // Up to 2 N_π, where the paper's f does not apply either, no team moves.
        for n in [6, 8, 15, 16] {
            assert_eq!(
                deploy(&theta(2.84, 3.0), 4.55, &ctx(n, 1.0), &full).centroid,
                theta(2.84, 3.0).centroid,
                "N = {n}"
            );
        }
    }

    #[test]
    fn barrier_correction_shrinks_chords_beyond_the_effective_threshold() {
        // N = 50, λ = 0.2: z = 0.704 > 0.6 → min(0.704/(6.25 · 0.2), 0.6) = 0.5632.
        let cfg = TransferConfig::default();
        let d = deploy(&theta(2.0, 2.0), 7.0, &ctx(50, 0.2), &cfg);
        assert!(close(d.chord, 0.5632), "{}", d.chord);
        // Without correction: min(z, r_str) = 0.704.
        let off = TransferConfig { barrier_correction: false, ..cfg };
        assert!(close(deploy(&theta(2.0, 2.0), 7.0, &ctx(50, 0.2), &off).chord, 0.704));
        // N = 50, λ = 0.5: z = 0.704 <= 1.5, untouched.
        assert!(close(deploy(&theta(2.0, 2.0), 7.0, &ctx(50, 0.5), &cfg).chord, 0.704));
    }

    #[test]
    fn barrier_correction_also_acts_at_the_trained_team_size() {
        // N = 8, λ = 0.5, ζ = 2 > 1.5: ρ_g = 1, min(2/0.5, 1.5) = 1.5; β unchanged.
        let d = deploy(&theta(2.0, 2.0), 3.0, &ctx(8, 0.5), &TransferConfig::default());
        assert!(close(d.chord, 1.5));
        assert_eq!(d.opening, 2.0);
        // No correction: min(2, 3) = 2.
        let off = TransferConfig { barrier_correction: false, ..TransferConfig::default() };
        assert_eq!(deploy(&theta(2.0, 2.0), 3.0, &ctx(8, 0.5), &off).chord, 2.0);
    }
}
