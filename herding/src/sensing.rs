//! The navigation system at p_p: distance-dependent measurement noise, a
//! constant-velocity Kalman filter per attacker, and the swarm descriptors
//! (SPEC.md §4).

use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::dynamics::Robot;
use crate::math::{Real, Vec2};

/// How noise grows with distance from p_p.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseProfile {
    /// 0 within r_env/3, rising linearly to the maximum at 2 r_env/3 (default).
    #[default]
    Paper,
    /// The prototype's heavier noise: 2.0 m and 0.4 m/s per metre beyond r_env/3, capped at r_env/3 m.
    Slope,
    /// No noise.
    Off,
}

/// Sensing settings (defaults from SPEC.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensingConfig {
    /// How σ grows with range (paper).
    pub profile: NoiseProfile,
    /// σ_p max, m (2.0); the per-metre slope in `slope`.
    pub position_sigma_max: Real,
    /// σ_v max, m/s (0.4); the per-metre slope in `slope`.
    pub velocity_sigma_max: Real,
    /// constant-velocity Kalman filter on (true).
    pub kalman: bool,
    /// σ_a of the filter's white-acceleration process noise, m/s² (10: the attackers'
    /// bound 20 m/s² is 2σ_a; see [`Navigation`]).
    pub process_acceleration_sigma: Real,
}

impl Default for SensingConfig {
    fn default() -> Self {
        Self {
            profile: NoiseProfile::Paper,
            position_sigma_max: 2.0,
            velocity_sigma_max: 0.4,
            kalman: true,
            process_acceleration_sigma: 10.0,
        }
    }
}

/// (σ_p, σ_v) at distance `r` from p_p; `env_scale` is r_env (15 m). SPEC.md §4:
/// ```text
/// paper:  σ(r) = σ_max · clamp((r − r_env/3) / (r_env/3), 0, 1)     (σ_p = 1 m at 7.5 m)
/// slope:  σ(r) = σ_max per metre · clamp(r − r_env/3, 0, r_env/3)   (10 m and 2 m/s far out)
/// off:    σ = 0
/// ```
/// In `slope` the configured maxima are read as the per-metre slopes (2.0, 0.4).
pub fn noise_sigma(r: Real, cfg: &SensingConfig, env_scale: Real) -> (Real, Real) {
    let third = env_scale / 3.0;
    let beyond = r - third;
    let scale = match cfg.profile {
        NoiseProfile::Paper => (beyond / third).clamp(0.0, 1.0),
        NoiseProfile::Slope => beyond.clamp(0.0, third),
        NoiseProfile::Off => 0.0,
    };
    (cfg.position_sigma_max * scale, cfg.velocity_sigma_max * scale)
}

/// The swarm as the defenders know it: per-attacker estimates and the descriptors.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SwarmEstimate {
    /// Estimated position and velocity per attacker.
    pub attackers: Vec<Robot>,
    /// c_att: mean estimated position, m.
    pub centre: Vec2,
    /// v_att: mean estimated velocity, m/s.
    pub velocity: Vec2,
    /// r_att: largest distance of an estimate from c_att (bias-corrected when the filter is off), m.
    pub radius: Real,
}

impl SwarmEstimate {
    /// The descriptors of exactly known attackers (no noise, no filter).
    pub fn exact(attackers: &[Robot]) -> Self {
        Self::from_estimates(attackers.to_vec(), |_| 0.0)
    }

    /// The descriptors of `estimates`; `radius_bias(j)` is subtracted from the squared
    /// distance of estimate j to the centre (clamped at 0) before taking the maximum.
    fn from_estimates(estimates: Vec<Robot>, radius_bias: impl Fn(usize) -> Real) -> Self {
        if estimates.is_empty() {
            return Self::default();
        }
        let m = estimates.len() as Real;
        let centre = estimates.iter().map(|a| a.position).sum::<Vec2>() / m;
        let velocity = estimates.iter().map(|a| a.velocity).sum::<Vec2>() / m;
        let radius = estimates
            .iter()
            .enumerate()
            .map(|(j, a)| ((a.position - centre).norm_squared() - radius_bias(j)).max(0.0).sqrt())
            .fold(0.0, Real::max);
        Self { attackers: estimates, centre, velocity, radius }
    }
}

/// A constant-velocity Kalman filter for one axis of one attacker: state (p, v),
/// covariance P (symmetric 2×2, stored as [P_pp, P_pv, P_vv]).
#[derive(Clone, Copy, Debug, PartialEq)]
struct AxisFilter {
    state: [Real; 2],
    covariance: [Real; 3],
}

impl AxisFilter {
    /// Starts at the measurement (p, v) with the measurement variances.
    fn start(measured: [Real; 2], variances: [Real; 2]) -> Self {
        Self { state: measured, covariance: [variances[0], 0.0, variances[1]] }
    }

    /// Prediction over `dt` with x' = F x, P' = F P Fᵀ + Q, F = [[1, dt], [0, 1]] and the
    /// white-noise-acceleration Q = σ_a² [[dt⁴/4, dt³/2], [dt³/2, dt²]].
    fn predict(&mut self, dt: Real, accel_variance: Real) {
        let [p, v] = self.state;
        self.state = [p + v * dt, v];
        let [pp, pv, vv] = self.covariance;
        let (dt2, dt3, dt4) = (dt * dt, dt * dt * dt, dt * dt * dt * dt);
        self.covariance = [
            pp + 2.0 * dt * pv + dt2 * vv + accel_variance * dt4 / 4.0,
            pv + dt * vv + accel_variance * dt3 / 2.0,
            vv + accel_variance * dt2,
        ];
    }

    /// Sequential scalar updates with the position then the velocity measurement (their
    /// noises are independent, so this equals the joint update). A measurement with zero
    /// variance sets its component exactly.
    fn update(&mut self, measured: [Real; 2], variances: [Real; 2]) {
        for component in 0..2 {
            self.update_component(component, measured[component], variances[component]);
        }
    }

    fn update_component(&mut self, component: usize, measured: Real, variance: Real) {
        let [pp, pv, vv] = self.covariance;
        let (own, cross) = if component == 0 { (pp, pv) } else { (vv, pv) };
        let innovation_variance = own + variance;
        if innovation_variance > 0.0 {
            let own_gain = own / innovation_variance;
            let cross_gain = cross / innovation_variance;
            let innovation = measured - self.state[component];
            let other = 1 - component;
            self.state[component] += own_gain * innovation;
            self.state[other] += cross_gain * innovation;
            // P − K H P with H selecting `component`.
            self.covariance = if component == 0 {
                [pp - own_gain * pp, pv - own_gain * pv, vv - cross_gain * pv]
            } else {
                [pp - cross_gain * pv, pv - own_gain * pv, vv - own_gain * vv]
            };
        }
        if variance == 0.0 {
            // Exact: no rounding residue, and no remaining uncertainty in this component.
            self.state[component] = measured;
            let [pp, _, vv] = self.covariance;
            self.covariance = if component == 0 { [0.0, 0.0, vv] } else { [pp, 0.0, 0.0] };
        }
    }
}

/// The two axis filters of one attacker.
#[derive(Clone, Copy, Debug, PartialEq)]
struct AttackerFilter {
    x: AxisFilter,
    y: AxisFilter,
}

impl AttackerFilter {
    fn estimate(&self) -> Robot {
        Robot {
            position: Vec2::new(self.x.state[0], self.y.state[0]),
            velocity: Vec2::new(self.x.state[1], self.y.state[1]),
        }
    }
}

/// The navigation system: measures every attacker each step and filters (SPEC.md §4).
///
/// Each step, each attacker j at range r_j = |p_j − p_p| is measured as
/// p_j + σ_p(r_j) n_p and v_j + σ_v(r_j) n_v with four standard normals drawn in the order
/// (n_p.x, n_p.y, n_v.x, n_v.y), whatever σ is, so a seed gives the same stream under every
/// noise setting. With the filter on, each attacker has a constant-velocity Kalman filter
/// per axis, started at its first measurement. Its process noise is white acceleration with
/// σ_a = [`SensingConfig::process_acceleration_sigma`] (10 m/s²: the attackers' bound
/// |u| <= 20 m/s² is 2σ_a), so Q_vv = (σ_a dt)² = 1 (m/s)² per step, far above R_vv <= 0.16:
/// the velocity follows the measurement with almost no lag through a manoeuvre, while the
/// position (σ_p up to 2 m) is smoothed by integrating that well-measured velocity.
/// With the filter off the estimates are the raw measurements and r_att is bias-corrected,
/// `max_j sqrt(max(|p̃_j − c̃|² − 2 σ_p(r̃_j)² (1 − 1/M), 0))`, with σ_p at the measured range r̃_j.
///
/// During a sensor dropout ([`Navigation::predict`]) nothing is measured: each estimate is
/// carried one step ahead by the constant-velocity model (the filter's prediction, or
/// p += v dt of the last raw measurement with the filter off), and no noise is drawn.
#[derive(Clone, Debug)]
pub struct Navigation {
    cfg: SensingConfig,
    env_scale: Real,
    protected_centre: Vec2,
    dt: Real,
    /// One filter per attacker; None until its first measurement.
    filters: Vec<Option<AttackerFilter>>,
    /// With the filter off: the latest estimate of each attacker and the position variance
    /// its bias correction used (None until its first measurement).
    raw: Vec<Option<(Robot, Real)>>,
}

impl Navigation {
    /// A navigation system at `protected_centre` for `attackers` attackers, stepping every `dt` s.
    pub fn new(cfg: SensingConfig, env_scale: Real, protected_centre: Vec2, dt: Real, attackers: usize) -> Self {
        Self { cfg, env_scale, protected_centre, dt, filters: vec![None; attackers], raw: vec![None; attackers] }
    }

    /// Measures the true `attackers` with noise drawn from `rng`, updates the filters and returns
    /// the estimate. Every call draws the same number of random values (determinism): four
    /// standard normals per attacker. Attackers beyond the count given to [`Navigation::new`]
    /// get filters started at their first measurement.
    pub fn observe(&mut self, rng: &mut impl rand::Rng, attackers: &[Robot]) -> SwarmEstimate {
        if self.filters.len() < attackers.len() {
            self.filters.resize(attackers.len(), None);
            self.raw.resize(attackers.len(), None);
        }
        let mut estimates = Vec::with_capacity(attackers.len());
        let mut position_variances = Vec::with_capacity(attackers.len());
        for (j, attacker) in attackers.iter().enumerate() {
            let normals: [Real; 4] = std::array::from_fn(|_| rng.sample(StandardNormal));
            let range = (attacker.position - self.protected_centre).norm();
            let (sigma_p, sigma_v) = noise_sigma(range, &self.cfg, self.env_scale);
            let measured = Robot {
                position: attacker.position + Vec2::new(normals[0], normals[1]) * sigma_p,
                velocity: attacker.velocity + Vec2::new(normals[2], normals[3]) * sigma_v,
            };
            // The correction can only know σ at the measured range.
            let measured_range = (measured.position - self.protected_centre).norm();
            let (known_sigma_p, _) = noise_sigma(measured_range, &self.cfg, self.env_scale);
            position_variances.push(known_sigma_p * known_sigma_p);
            estimates.push(if self.cfg.kalman { self.filter(j, &measured, sigma_p, sigma_v) } else { measured });
            self.raw[j] = Some((measured, known_sigma_p * known_sigma_p));
        }
        self.descriptors(estimates, &position_variances)
    }

    /// One step without a measurement (a sensor dropout): every estimate predicted one step
    /// ahead by the constant-velocity model, no noise drawn. `None` while some attacker has
    /// never been measured (there is nothing to predict from).
    pub fn predict(&mut self) -> Option<SwarmEstimate> {
        if self.raw.iter().any(Option::is_none) {
            return None;
        }
        let accel_variance = self.cfg.process_acceleration_sigma.powi(2);
        let mut estimates = Vec::with_capacity(self.raw.len());
        let mut position_variances = Vec::with_capacity(self.raw.len());
        for (filter, raw) in self.filters.iter_mut().zip(&mut self.raw) {
            let (last, variance) = raw.as_mut().expect("checked above");
            last.position += last.velocity * self.dt;
            position_variances.push(*variance);
            estimates.push(match filter {
                Some(f) if self.cfg.kalman => {
                    f.x.predict(self.dt, accel_variance);
                    f.y.predict(self.dt, accel_variance);
                    f.estimate()
                }
                _ => *last,
            });
        }
        Some(self.descriptors(estimates, &position_variances))
    }

    /// How far each attacker's latest estimate may be from the truth: the standard deviation
    /// of its position, m, per axis (the larger axis). With the filter on, the filter's own
    /// (posterior) σ, sqrt(max(P_xx, P_yy)); with it off, the measurement's σ_p at the
    /// measured range (what the bias correction of r_att uses). 0 for an attacker never
    /// measured.
    pub fn position_sigmas(&self) -> Vec<Real> {
        self.raw
            .iter()
            .zip(&self.filters)
            .map(|(raw, filter)| match (filter, raw) {
                (Some(f), _) if self.cfg.kalman => f.x.covariance[0].max(f.y.covariance[0]).max(0.0).sqrt(),
                (_, Some((_, variance))) => variance.sqrt(),
                _ => 0.0,
            })
            .collect()
    }

    /// The swarm descriptors of the estimates (SPEC.md §4): with the filter off, r_att is
    /// bias-corrected with each estimate's position variance.
    fn descriptors(&self, estimates: Vec<Robot>, position_variances: &[Real]) -> SwarmEstimate {
        if self.cfg.kalman {
            SwarmEstimate::from_estimates(estimates, |_| 0.0)
        } else {
            // E|p̃_j − c̃|² = |p_j − c|² + 2 σ_p(r_j)² (1 − 1/M) for isotropic noise.
            let m = estimates.len() as Real;
            SwarmEstimate::from_estimates(estimates, |j| 2.0 * position_variances[j] * (1.0 - 1.0 / m))
        }
    }

    /// Advances attacker j's filter by one step with `measured` and returns its estimate.
    fn filter(&mut self, j: usize, measured: &Robot, sigma_p: Real, sigma_v: Real) -> Robot {
        let variances = [sigma_p * sigma_p, sigma_v * sigma_v];
        let along = |axis: usize| [measured.position[axis], measured.velocity[axis]];
        let accel_variance = self.cfg.process_acceleration_sigma.powi(2);
        let filter = match &mut self.filters[j] {
            Some(f) => {
                for (axis, axis_filter) in [&mut f.x, &mut f.y].into_iter().enumerate() {
                    axis_filter.predict(self.dt, accel_variance);
                    axis_filter.update(along(axis), variances);
                }
                *f
            }
            slot @ None => *slot.insert(AttackerFilter {
                x: AxisFilter::start(along(0), variances),
                y: AxisFilter::start(along(1), variances),
            }),
        };
        filter.estimate()
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::math::vec2;

    const ENV: Real = 15.0;

    fn cfg(profile: NoiseProfile, kalman: bool) -> SensingConfig {
        SensingConfig { profile, kalman, ..SensingConfig::default() }
    }

    #[test]
    fn the_filter_knows_its_estimates_better_than_one_measurement() {
        let far = [Robot { position: vec2(20.0, 0.0), velocity: vec2(-1.0, 0.0) }];
        let near = [Robot { position: vec2(2.0, 0.0), velocity: Vec2::zeros() }];
        let sigmas = |kalman: bool, attackers: &[Robot], steps: usize| {
            let mut nav = Navigation::new(cfg(NoiseProfile::Paper, kalman), ENV, Vec2::zeros(), 0.1, 1);
            assert_eq!(nav.position_sigmas(), vec![0.0], "never measured");
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            for _ in 0..steps {
                nav.observe(&mut rng, attackers);
            }
            nav.position_sigmas()[0]
        };
        // σ_p is 2 m at 20 m from p_p (paper profile, beyond 2 r_env/3).
        let raw = sigmas(false, &far, 20);
        assert!((raw - 2.0).abs() < 1e-12, "{raw}");
        let filtered = sigmas(true, &far, 20);
        assert!(filtered > 0.2 && filtered < 1.5, "the filter's own σ after 20 steps: {filtered}");
        assert_eq!(sigmas(true, &near, 5), 0.0, "no noise within r_env/3");
    }

    #[test]
    fn paper_profile_ramps_between_a_third_and_two_thirds_of_r_env() {
        let c = cfg(NoiseProfile::Paper, true);
        assert_eq!(noise_sigma(3.0, &c, ENV), (0.0, 0.0));
        assert_eq!(noise_sigma(5.0, &c, ENV), (0.0, 0.0));
        let (p, v) = noise_sigma(7.5, &c, ENV);
        assert!((p - 1.0).abs() < 1e-12 && (v - 0.2).abs() < 1e-12);
        assert_eq!(noise_sigma(10.0, &c, ENV), (2.0, 0.4));
        assert_eq!(noise_sigma(20.0, &c, ENV), (2.0, 0.4));
    }

    #[test]
    fn slope_profile_grows_per_metre_and_caps_at_r_env_over_three() {
        let c = cfg(NoiseProfile::Slope, true);
        assert_eq!(noise_sigma(4.0, &c, ENV), (0.0, 0.0));
        let (p, v) = noise_sigma(7.5, &c, ENV);
        assert!((p - 5.0).abs() < 1e-12 && (v - 1.0).abs() < 1e-12);
        let (p, v) = noise_sigma(30.0, &c, ENV);
        assert!((p - 10.0).abs() < 1e-12 && (v - 2.0).abs() < 1e-12);
        assert_eq!(noise_sigma(30.0, &cfg(NoiseProfile::Off, true), ENV), (0.0, 0.0));
    }

    /// Empirical per-axis standard deviations of raw measurement errors at range `r`.
    fn measured_std(r: Real) -> (Real, Real) {
        let mut nav = Navigation::new(cfg(NoiseProfile::Paper, false), ENV, Vec2::zeros(), 0.1, 1);
        let truth = [Robot { position: vec2(0.6, 0.8) * r, velocity: vec2(1.0, -0.5) }];
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let draws = 20_000;
        let (mut sp, mut sv) = (0.0, 0.0);
        for _ in 0..draws {
            let est = nav.observe(&mut rng, &truth).attackers[0];
            sp += (est.position - truth[0].position).norm_squared();
            sv += (est.velocity - truth[0].velocity).norm_squared();
        }
        ((sp / (2 * draws) as Real).sqrt(), (sv / (2 * draws) as Real).sqrt())
    }

    #[test]
    fn measurement_noise_has_the_profile_standard_deviation() {
        assert_eq!(measured_std(3.0), (0.0, 0.0));
        for (r, sigma_p, sigma_v) in [(7.5, 1.0, 0.2), (20.0, 2.0, 0.4)] {
            let (p, v) = measured_std(r);
            assert!((p / sigma_p - 1.0).abs() < 0.03, "r = {r}: σ_p {p}");
            assert!((v / sigma_v - 1.0).abs() < 0.03, "r = {r}: σ_v {v}");
        }
    }

    /// A manoeuvring attacker far out: circles of radius 6 m round (25, 0) at 2 m/s.
    fn manoeuvring(k: usize) -> Robot {
        let w = 2.0 / 6.0;
        let a = w * 0.1 * k as Real;
        Robot { position: vec2(25.0, 0.0) + vec2(a.cos(), a.sin()) * 6.0, velocity: vec2(-a.sin(), a.cos()) * 2.0 }
    }

    #[test]
    fn filter_with_zero_noise_returns_the_truth_exactly() {
        let mut nav = Navigation::new(cfg(NoiseProfile::Off, true), ENV, Vec2::zeros(), 0.1, 2);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for k in 0..300 {
            let truth = [manoeuvring(k), Robot::at_rest(vec2(-3.0, 1.0 + 0.01 * k as Real))];
            let est = nav.observe(&mut rng, &truth);
            assert_eq!(est.attackers, truth.to_vec(), "step {k}");
        }
    }

    #[test]
    fn filter_starts_at_the_first_measurement_and_converges() {
        let mut raw_sq = 0.0;
        let mut filtered_sq = 0.0;
        let mut velocity_sq = 0.0;
        let mut samples = 0;
        for seed in 0..20 {
            let mut nav = Navigation::new(cfg(NoiseProfile::Paper, true), ENV, Vec2::zeros(), 0.1, 1);
            let mut raw = Navigation::new(cfg(NoiseProfile::Paper, false), ENV, Vec2::zeros(), 0.1, 1);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut raw_rng = ChaCha8Rng::seed_from_u64(seed);
            for k in 0..300 {
                let truth = [manoeuvring(k)];
                let est = nav.observe(&mut rng, &truth).attackers[0];
                let measured = raw.observe(&mut raw_rng, &truth).attackers[0];
                if k == 0 {
                    assert_eq!(est, measured, "the filter starts at the first measurement");
                }
                if k >= 100 {
                    raw_sq += (measured.position - truth[0].position).norm_squared();
                    filtered_sq += (est.position - truth[0].position).norm_squared();
                    velocity_sq += (est.velocity - truth[0].velocity).norm_squared();
                    samples += 1;
                }
            }
        }
        let rms = |s: Real| (s / samples as Real).sqrt();
        // Raw: σ_p √2 ≈ 2.83 m per point; filtered well below, even while turning.
        assert!((rms(raw_sq) - 2.0 * 2f64.sqrt()).abs() < 0.1, "raw {}", rms(raw_sq));
        assert!(rms(filtered_sq) < 0.35 * rms(raw_sq), "filtered {} vs raw {}", rms(filtered_sq), rms(raw_sq));
        assert!(rms(velocity_sq) < 0.4 * 2f64.sqrt(), "velocity {}", rms(velocity_sq));
    }

    #[test]
    fn every_step_draws_four_normals_per_attacker_whatever_the_noise() {
        let truth = [Robot::at_rest(vec2(2.0, 0.0)), Robot::at_rest(vec2(30.0, 0.0))];
        let mut next = Vec::new();
        for c in [cfg(NoiseProfile::Off, true), cfg(NoiseProfile::Paper, true), cfg(NoiseProfile::Slope, false)] {
            let mut nav = Navigation::new(c, ENV, Vec2::zeros(), 0.1, 2);
            let mut rng = ChaCha8Rng::seed_from_u64(9);
            for _ in 0..10 {
                nav.observe(&mut rng, &truth);
            }
            next.push(rng.random::<u64>());
        }
        assert!(next.windows(2).all(|w| w[0] == w[1]));
    }

    #[test]
    fn exact_descriptors_are_mean_and_largest_distance() {
        let a = [
            Robot { position: vec2(0.0, 0.0), velocity: vec2(1.0, 0.0) },
            Robot { position: vec2(4.0, 0.0), velocity: vec2(0.0, 1.0) },
            Robot { position: vec2(2.0, 3.0), velocity: vec2(-1.0, 2.0) },
        ];
        let e = SwarmEstimate::exact(&a);
        assert!((e.centre - vec2(2.0, 1.0)).norm() < 1e-12);
        assert!((e.velocity - vec2(0.0, 1.0)).norm() < 1e-12);
        // Largest: (2, 3) at distance 2, or (0, 0) and (4, 0) at sqrt(5).
        assert!((e.radius - 5f64.sqrt()).abs() < 1e-12);
        assert_eq!(SwarmEstimate::exact(&[]), SwarmEstimate::default());
    }

    #[test]
    fn bias_corrected_radius_removes_most_of_the_noise_bias() {
        // Three attackers at distance 1.02 m from their centre, 20 m out (σ_p = 2 m).
        let truth: Vec<Robot> = (0..3)
            .map(|i| {
                let a = 2.0 * std::f64::consts::PI * i as Real / 3.0;
                Robot::at_rest(vec2(20.0, 0.0) + vec2(a.cos(), a.sin()) * 1.02)
            })
            .collect();
        let mut nav = Navigation::new(cfg(NoiseProfile::Paper, false), ENV, Vec2::zeros(), 0.1, 3);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let draws = 5000;
        let (mut corrected, mut raw) = (0.0, 0.0);
        for _ in 0..draws {
            let e = nav.observe(&mut rng, &truth);
            corrected += e.radius;
            raw += SwarmEstimate::exact(&e.attackers).radius;
        }
        let (corrected, raw) = (corrected / draws as Real, raw / draws as Real);
        assert!((raw - 2.95).abs() < 0.15, "raw mean radius {raw}");
        assert!(corrected < raw - 0.8, "corrected {corrected} vs raw {raw}");
    }
}
