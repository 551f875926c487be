//! `ScenarioFile` → [`Scenario`]: every value is checked against its domain, and a failure
//! names the origin, the dotted field, the value and the reason
//! ([`ScenarioError::Invalid`]). Degrees become radians here.

use std::fmt::Debug;

use super::file::{
    ExplicitFile, LabFile, ObstacleFile, PlacementFile, PlantFile, PlantKindFile, SafeFile, ScenarioFile, StartFile,
    SwarmShapeFile,
};
use super::{
    ExplicitStart, MAX_ATTACKERS, MAX_DEFENDERS, ObstaclePlacement, ObstacleSpec, SafePlacement, Scenario,
    ScenarioError, StartDistribution, SwarmShape,
};
use crate::attackers::{AttackerParams, HiddenRanges};
use crate::dynamics::{Limits, Robot};
use crate::formation::Formation;
use crate::geometry::Disk;
use crate::lab::LabScale;
use crate::math::{Real, Vec2, vec2};
use crate::params::ModelParams;
use crate::plant::{PlantModel, UnicycleLimits};

/// The kernel needs r2 above the plateau's start 1.01 r1 (SPEC.md §3).
const PLATEAU_FACTOR: Real = 1.01;

/// The longest time step a scenario may ask for, s (`model.dt`; SPEC.md: 0.1 s). With
/// `model.dt = 1e308` a mission's positions overflow to infinity, and drawing its figure
/// never ends.
const MAX_DT: Real = 1.0;

/// The validated scenario of `file`.
pub(super) fn validate(file: ScenarioFile, origin: &str) -> Result<Scenario, ScenarioError> {
    let c = Checker { origin };
    if file.name.trim().is_empty() {
        return Err(c.invalid("name", "\"\"", "a scenario needs a name"));
    }
    let defender_count = c.count("defenders.count", file.defenders.count, 3, MAX_DEFENDERS, "defenders")?;
    let attacker_count = c.count("attackers.count", file.attackers.count, 1, MAX_ATTACKERS, "attackers")?;
    let defender_limits = Limits {
        v_max: c.positive("defenders.v_max", file.defenders.v_max)?,
        u_max: c.positive("defenders.u_max", file.defenders.u_max)?,
    };
    let attacker_limits = Limits {
        v_max: c.positive("attackers.v_max", file.attackers.v_max)?,
        u_max: c.positive("attackers.u_max", file.attackers.u_max)?,
    };
    let hidden_ranges = c.ranges(file.attackers.ranges.into())?;
    let fixed_params = c.fixed(file.attackers.fixed.into())?;
    let protected = Disk {
        centre: c.point("protected.centre", file.protected.centre)?,
        radius: c.positive("protected.radius", file.protected.radius)?,
    };
    let safe = c.safe(&file.safe)?;
    let start = c.start(&file.start)?;
    if start.swarms > attacker_count {
        return Err(c.invalid("start.swarms", start.swarms, "more swarms than attackers"));
    }
    if start.swarm_delay.is_some() && start.swarms < 2 {
        return Err(c.invalid(
            "start.swarm_delay_s",
            file.start.swarm_delay_s.unwrap_or_default(),
            "a delay between swarms needs start.swarms of 2 or more",
        ));
    }
    if start.swarms > 1 && start.swarm_delay.is_none() && defender_count < 3 * start.swarms {
        return Err(c.invalid(
            "start.swarms",
            start.swarms,
            &format!("each sub-group needs at least 3 defenders; {defender_count} cannot make {}", start.swarms),
        ));
    }
    if start.swarms > 1 && file.start.explicit.is_some() {
        return Err(c.invalid("start.swarms", start.swarms, "an explicit start has one team and one swarm"));
    }
    let explicit = match &file.start.explicit {
        Some(e) => Some(c.explicit(e, defender_count, attacker_count)?),
        None => None,
    };
    let obstacles = file.obstacles.iter().enumerate().map(|(i, o)| c.obstacle(i, o)).collect::<Result<_, _>>()?;
    let mut model = c.model(file.model)?;
    let (plant, lab) = c.plant(file.plant.as_ref(), file.lab.as_ref(), &defender_limits, &attacker_limits)?;
    if let Some(lab) = &lab {
        if model.dt != ModelParams::default().dt {
            return Err(c.invalid(
                "model.dt",
                model.dt,
                "a lab scene's step follows from its control period: set lab.dt (lab seconds) instead",
            ));
        }
        model.dt = lab.seconds_simulated(file.lab.as_ref().expect("lab given").dt);
    }
    Ok(Scenario {
        name: file.name,
        description: file.description,
        model,
        defender_count,
        defender_limits,
        attacker_count,
        attacker_limits,
        hidden: file.attackers.hidden,
        hidden_ranges,
        fixed_params,
        protected,
        init: file.start.init,
        start,
        safe,
        obstacles,
        explicit,
        plant,
        lab,
    })
}

/// The checks, each naming its field.
struct Checker<'a> {
    origin: &'a str,
}

impl Checker<'_> {
    fn invalid(&self, field: &str, value: impl Debug, reason: &str) -> ScenarioError {
        ScenarioError::Invalid {
            origin: self.origin.to_string(),
            field: field.to_string(),
            value: format!("{value:?}"),
            reason: reason.to_string(),
        }
    }

    fn count(&self, field: &str, n: usize, min: usize, max: usize, what: &str) -> Result<usize, ScenarioError> {
        if n < min {
            Err(self.invalid(field, n, &format!("a team needs at least {min} {what}")))
        } else if n > max {
            Err(self.invalid(field, n, &format!("at most {max} {what} fit the fixed-size messages")))
        } else {
            Ok(n)
        }
    }

    fn finite(&self, field: &str, x: Real) -> Result<Real, ScenarioError> {
        if x.is_finite() { Ok(x) } else { Err(self.invalid(field, x, "must be a finite number")) }
    }

    fn positive(&self, field: &str, x: Real) -> Result<Real, ScenarioError> {
        if self.finite(field, x)? > 0.0 { Ok(x) } else { Err(self.invalid(field, x, "must be positive")) }
    }

    fn non_negative(&self, field: &str, x: Real) -> Result<Real, ScenarioError> {
        if self.finite(field, x)? >= 0.0 { Ok(x) } else { Err(self.invalid(field, x, "must not be negative")) }
    }

    fn point(&self, field: &str, p: [Real; 2]) -> Result<Vec2, ScenarioError> {
        if p.iter().all(|x| x.is_finite()) {
            Ok(vec2(p[0], p[1]))
        } else {
            Err(self.invalid(field, p, "must be finite"))
        }
    }

    /// A finite, ordered [lo, hi].
    fn range(&self, field: &str, r: [Real; 2]) -> Result<[Real; 2], ScenarioError> {
        if !r.iter().all(|x| x.is_finite()) {
            Err(self.invalid(field, r, "must be finite"))
        } else if r[0] > r[1] {
            Err(self.invalid(field, r, "inconsistent range: lo > hi"))
        } else {
            Ok(r)
        }
    }

    fn non_negative_range(&self, field: &str, r: [Real; 2]) -> Result<[Real; 2], ScenarioError> {
        let r = self.range(field, r)?;
        if r[0] < 0.0 { Err(self.invalid(field, r, "must not be negative")) } else { Ok(r) }
    }

    fn positive_range(&self, field: &str, r: [Real; 2]) -> Result<[Real; 2], ScenarioError> {
        let r = self.range(field, r)?;
        if r[0] <= 0.0 { Err(self.invalid(field, r, "must be positive")) } else { Ok(r) }
    }

    fn ranges(&self, r: HiddenRanges) -> Result<HiddenRanges, ScenarioError> {
        let f = |name: &str| format!("attackers.ranges.{name}");
        let checked = HiddenRanges {
            k_ad: self.non_negative_range(&f("k_ad"), r.k_ad)?,
            k_ap: self.non_negative_range(&f("k_ap"), r.k_ap)?,
            k_aa: self.non_negative_range(&f("k_aa"), r.k_aa)?,
            r_aa_safe: self.positive_range(&f("r_aa_safe"), r.r_aa_safe)?,
            r_aa_avo: self.positive_range(&f("r_aa_avo"), r.r_aa_avo)?,
            r_ad_safe: self.positive_range(&f("r_ad_safe"), r.r_ad_safe)?,
            r_ad_avo: self.positive_range(&f("r_ad_avo"), r.r_ad_avo)?,
        };
        if checked.r_aa_avo[1] < checked.r_aa_safe[1] + 0.5 {
            return Err(self.invalid(&f("r_aa_avo"), r.r_aa_avo, "hi must be at least r_aa_safe hi + 0.5 (r2 > r1)"));
        }
        if checked.r_ad_avo[0] <= PLATEAU_FACTOR * checked.r_ad_safe[1] {
            return Err(self.invalid(&f("r_ad_avo"), r.r_ad_avo, "lo must exceed 1.01 × r_ad_safe hi (r2 > r1)"));
        }
        Ok(checked)
    }

    fn fixed(&self, p: AttackerParams) -> Result<AttackerParams, ScenarioError> {
        let f = |name: &str| format!("attackers.fixed.{name}");
        self.non_negative(&f("k_ad"), p.k_ad)?;
        self.non_negative(&f("k_ap"), p.k_ap)?;
        self.non_negative(&f("k_aa"), p.k_aa)?;
        for (safe, avo, r1, r2) in
            [("r_aa_safe", "r_aa_avo", p.r_aa_safe, p.r_aa_avo), ("r_ad_safe", "r_ad_avo", p.r_ad_safe, p.r_ad_avo)]
        {
            self.positive(&f(safe), r1)?;
            if self.finite(&f(avo), r2)? <= PLATEAU_FACTOR * r1 {
                return Err(self.invalid(&f(avo), r2, &format!("must exceed 1.01 × {safe} (r2 > r1)")));
            }
        }
        Ok(p)
    }

    fn safe(&self, s: &SafeFile) -> Result<SafePlacement, ScenarioError> {
        let radius = self.positive("safe.radius", s.radius)?;
        if let Some(centre) = s.centre {
            if s.distance.is_some() || s.bearing_spread_deg.is_some() {
                return Err(self.invalid("safe.centre", centre, "give either centre or distance/bearing_spread_deg"));
            }
            return Ok(SafePlacement::Fixed(Disk { centre: self.point("safe.centre", centre)?, radius }));
        }
        let distance = self.non_negative_range("safe.distance", s.distance.unwrap_or([30.0, 40.0]))?;
        let spread = self.non_negative("safe.bearing_spread_deg", s.bearing_spread_deg.unwrap_or(20.0))?;
        Ok(SafePlacement::AlongBearing { distance, bearing_spread: spread.to_radians(), radius })
    }

    fn start(&self, s: &StartFile) -> Result<StartDistribution, ScenarioError> {
        let bearing = self.range("start.bearing_deg", s.bearing_deg)?;
        let opening = self.positive_range("start.opening_pi", s.opening_pi)?;
        if opening[1] >= 2.0 {
            return Err(self.invalid("start.opening_pi", s.opening_pi, "β must stay below 2π"));
        }
        if s.max_attempts == 0 {
            return Err(self.invalid("start.max_attempts", s.max_attempts, "must be at least 1"));
        }
        Ok(StartDistribution {
            bearing: [bearing[0].to_radians(), bearing[1].to_radians()],
            swarm_distance: self.non_negative_range("start.swarm_distance", s.swarm_distance)?,
            swarm_square_side: self.non_negative("start.swarm_square_side", s.swarm_square_side)?,
            swarm_shape: match s.swarm_shape {
                SwarmShapeFile::Square => SwarmShape::Square,
                SwarmShapeFile::Vee => SwarmShape::Vee {
                    spacing: self.positive("start.vee_spacing", s.vee_spacing)?,
                    half_angle: self.angle_below_right("start.vee_half_angle_deg", s.vee_half_angle_deg)?,
                    jitter: self.non_negative("start.vee_jitter", s.vee_jitter)?,
                },
            },
            front_distance: self.non_negative_range("start.front_distance", s.front_distance)?,
            behind_distance: self.non_negative_range("start.behind_distance", s.behind_distance)?,
            lateral: self.non_negative("start.lateral", s.lateral)?,
            heading_jitter: self.non_negative("start.heading_jitter_deg", s.heading_jitter_deg)?.to_radians(),
            chord: self.positive_range("start.chord", s.chord)?,
            opening: [opening[0] * std::f64::consts::PI, opening[1] * std::f64::consts::PI],
            slot_jitter: self.non_negative("start.slot_jitter", s.slot_jitter)?,
            defender_separation: self.non_negative("start.defender_separation", s.defender_separation)?,
            max_attempts: s.max_attempts,
            swarms: if s.swarms == 0 {
                return Err(self.invalid("start.swarms", s.swarms, "must be at least 1"));
            } else {
                s.swarms
            },
            swarm_separation: {
                let r = self.non_negative_range("start.swarm_separation_deg", s.swarm_separation_deg)?;
                [r[0].to_radians(), r[1].to_radians()]
            },
            swarm_delay: match s.swarm_delay_s {
                Some(delay) => Some(self.non_negative("start.swarm_delay_s", delay)?),
                None => None,
            },
        })
    }

    /// An angle in degrees strictly between 0 and 90, in radians.
    fn angle_below_right(&self, field: &str, degrees: Real) -> Result<Real, ScenarioError> {
        if self.positive(field, degrees)? < 90.0 {
            Ok(degrees.to_radians())
        } else {
            Err(self.invalid(field, degrees, "must lie below 90 degrees"))
        }
    }

    /// `[plant]` and `[lab]`: the plant model in simulation units (a lab's bounds converted
    /// from lab units) and the lab's scale; the unicycles' speeds must be the teams'
    /// `v_max`, which the guiding speed and the policy's state use.
    fn plant(
        &self,
        plant: Option<&PlantFile>,
        lab: Option<&LabFile>,
        defender_limits: &Limits,
        attacker_limits: &Limits,
    ) -> Result<(PlantModel, Option<LabScale>), ScenarioError> {
        let kind = plant.map_or(PlantKindFile::DoubleIntegrator, |p| p.kind);
        if kind == PlantKindFile::DoubleIntegrator {
            if lab.is_some() {
                return Err(self.invalid("lab", "[lab]", "a lab scene needs `[plant] kind = \"unicycle\"`"));
            }
            if plant.is_some_and(|p| p.defenders.is_some() || p.attackers.is_some()) {
                return Err(self.invalid(
                    "plant",
                    "bounds",
                    "unicycle bounds are for `kind = \"unicycle\"`; the double integrator uses [defenders] and \
                     [attackers]",
                ));
            }
            return Ok((PlantModel::DoubleIntegrator, None));
        }
        let p = plant.expect("a unicycle was asked for");
        let given = |field: &str, limits: Option<UnicycleLimits>| -> Result<UnicycleLimits, ScenarioError> {
            let l =
                limits.ok_or_else(|| self.invalid(field, "missing", "a unicycle plant needs v_max and omega_max"))?;
            self.positive(&format!("{field}.v_max"), l.v_max)?;
            self.positive(&format!("{field}.omega_max"), l.omega_max)?;
            Ok(l)
        };
        let mut defenders = given("plant.defenders", p.defenders)?;
        let mut attackers = given("plant.attackers", p.attackers)?;
        let scale = match lab {
            None => None,
            Some(l) => {
                let length = self.positive("lab.length_scale", l.length_scale)?;
                self.positive("lab.dt", l.dt)?;
                let scale = LabScale { length, speed: defenders.v_max / defender_limits.v_max };
                defenders = scale.unicycle_simulated(&defenders);
                attackers = scale.unicycle_simulated(&attackers);
                Some(scale)
            }
        };
        for (field, unicycle, team) in
            [("attackers.v_max", &attackers, attacker_limits), ("defenders.v_max", &defenders, defender_limits)]
        {
            if (unicycle.v_max - team.v_max).abs() > 1e-6 * team.v_max {
                return Err(self.invalid(
                    field,
                    team.v_max,
                    &format!(
                        "must be the unicycle's speed in simulation units, {:.7} (the plant's bound{})",
                        unicycle.v_max,
                        if scale.is_some() { " divided by the lab's speed scale" } else { "" }
                    ),
                ));
            }
        }
        Ok((PlantModel::Unicycle { defenders, attackers }, scale))
    }

    fn explicit(&self, e: &ExplicitFile, n: usize, m: usize) -> Result<ExplicitStart, ScenarioError> {
        if !e.formation.iter().all(|x| x.is_finite()) {
            return Err(self.invalid("start.explicit.formation", e.formation, "must be finite"));
        }
        let formation = Formation::from_array(e.formation);
        self.positive("start.explicit.formation[3] (ζ)", formation.chord)?;
        self.positive("start.explicit.formation[4] (β)", formation.opening)?;
        let defenders = self.robots("start.explicit.defenders", &e.defenders, n, "defenders.count")?;
        let attackers = self.robots("start.explicit.attackers", &e.attackers, m, "attackers.count")?;
        Ok(ExplicitStart { formation, defenders, attackers })
    }

    fn robots(
        &self,
        field: &str,
        rows: &[Vec<Real>],
        expected: usize,
        count_field: &str,
    ) -> Result<Vec<Robot>, ScenarioError> {
        if rows.len() != expected {
            return Err(self.invalid(
                field,
                rows.len(),
                &format!("needs one row per robot ({count_field} = {expected})"),
            ));
        }
        rows.iter()
            .enumerate()
            .map(|(i, row)| {
                let name = format!("{field}[{i}]");
                if !row.iter().all(|x| x.is_finite()) {
                    return Err(self.invalid(&name, row, "must be finite"));
                }
                match row.as_slice() {
                    [x, y] => Ok(Robot::at_rest(vec2(*x, *y))),
                    [x, y, vx, vy] => Ok(Robot { position: vec2(*x, *y), velocity: vec2(*vx, *vy) }),
                    _ => Err(self.invalid(&name, row, "a row is [x, y] or [x, y, vx, vy]")),
                }
            })
            .collect()
    }

    fn obstacle(&self, i: usize, o: &ObstacleFile) -> Result<ObstacleSpec, ScenarioError> {
        let f = |name: &str| format!("obstacles[{i}].{name}");
        let radius = self.positive(&f("radius"), o.radius)?;
        let needs = |present: bool, key: &str| {
            if present {
                Ok(())
            } else {
                Err(self.invalid(&f("placement"), o.placement, &format!("this placement needs `{key}`")))
            }
        };
        let forbids = |present: bool, key: &str| {
            if present { Err(self.invalid(&f(key), o.placement, "not used by this placement")) } else { Ok(()) }
        };
        let placement = match o.placement {
            PlacementFile::World => {
                needs(o.centre.is_some(), "centre")?;
                forbids(o.offset.is_some(), "offset")?;
                forbids(o.fraction.is_some() || o.clearance.is_some(), "fraction")?;
                ObstaclePlacement::World(self.point(&f("centre"), o.centre.unwrap_or_default())?)
            }
            PlacementFile::AttackFrame => {
                needs(o.offset.is_some(), "offset")?;
                forbids(o.centre.is_some(), "centre")?;
                forbids(o.fraction.is_some() || o.clearance.is_some(), "fraction")?;
                let p = self.point(&f("offset"), o.offset.unwrap_or_default())?;
                ObstaclePlacement::AttackFrame { along: p.x, across: p.y }
            }
            PlacementFile::BetweenSwarmAndSafe => {
                forbids(o.centre.is_some(), "centre")?;
                forbids(o.offset.is_some(), "offset")?;
                let fraction = self.non_negative_range(&f("fraction"), o.fraction.unwrap_or([0.4, 0.6]))?;
                if fraction[1] > 1.0 {
                    return Err(self.invalid(&f("fraction"), fraction, "must lie in [0, 1]"));
                }
                let clearance = self.non_negative(&f("clearance"), o.clearance.unwrap_or(1.0))?;
                ObstaclePlacement::BetweenSwarmAndSafe { fraction, clearance }
            }
        };
        Ok(ObstacleSpec { radius, placement })
    }

    fn model(&self, m: ModelParams) -> Result<ModelParams, ScenarioError> {
        if self.positive("model.dt", m.dt)? > MAX_DT {
            return Err(self.invalid(
                "model.dt",
                m.dt,
                "must be at most 1 s: the model is integrated in explicit steps (SPEC.md: 0.1 s), and a \
                 step of seconds throws the robots off the map",
            ));
        }
        self.positive("model.env_scale", m.env_scale)?;
        self.positive("model.barrier_threshold", m.barrier_threshold)?;
        self.positive("model.string_tolerance", m.string_tolerance)?;
        self.positive("model.barrier_coefficient", m.barrier_coefficient)?;
        self.positive("model.comm_radius", m.comm_radius)?;
        self.positive("model.slot_spacing", m.slot_spacing)?;
        self.positive("model.reference_swarm_radius", m.reference_swarm_radius)?;
        if m.trained_team_size < 3 {
            return Err(self.invalid(
                "model.trained_team_size",
                m.trained_team_size,
                "a team needs at least 3 defenders",
            ));
        }
        if m.defending_limit == 0 {
            return Err(self.invalid("model.defending_limit", m.defending_limit, "must be at least 1 step"));
        }
        if m.mission_limit < m.defending_limit {
            return Err(self.invalid("model.mission_limit", m.mission_limit, "must be at least model.defending_limit"));
        }
        self.non_negative("model.sensing.position_sigma_max", m.sensing.position_sigma_max)?;
        self.non_negative("model.sensing.velocity_sigma_max", m.sensing.velocity_sigma_max)?;
        self.non_negative("model.sensing.process_acceleration_sigma", m.sensing.process_acceleration_sigma)?;
        // w of the bottom anchor: 0 keeps SPEC.md §9's centroid, 1 the bottom the policy decided.
        if self.non_negative("model.transfer.bottom_anchor", m.transfer.bottom_anchor)? > 1.0 {
            return Err(self.invalid("model.transfer.bottom_anchor", m.transfer.bottom_anchor, "must be at most 1"));
        }
        let a = &m.action_bounds;
        self.positive("model.action_bounds.centroid_speed", a.centroid_speed)?;
        self.non_negative("model.action_bounds.heading_rate", a.heading_rate)?;
        self.non_negative("model.action_bounds.chord_rate", a.chord_rate)?;
        self.non_negative("model.action_bounds.opening_rate", a.opening_rate)?;
        let g = &m.guiding;
        // v_g = speed_factor · min(v_a, v_d): the loop cannot be guided faster than the slower side.
        if self.positive("model.guiding.speed_factor", g.speed_factor)? > 1.0 {
            return Err(self.invalid("model.guiding.speed_factor", g.speed_factor, "must be at most 1"));
        }
        self.positive("model.guiding.lookahead", g.lookahead)?;
        self.non_negative("model.guiding.loop_margin", g.loop_margin)?;
        self.non_negative("model.guiding.chord_slack", g.chord_slack)?;
        self.non_negative("model.guiding.reopen_margin_sigmas", g.reopen_margin_sigmas)?;
        let b = &m.formation_bounds;
        self.positive_range("model.formation_bounds.chord_min/chord_max", [b.chord_min, b.chord_max])?;
        self.positive_range("model.formation_bounds.opening_min/opening_max", [b.opening_min, b.opening_max])?;
        self.positive("model.formation_bounds.centroid_box", b.centroid_box)?;
        Ok(m)
    }
}
