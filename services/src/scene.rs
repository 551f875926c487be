//! The herding scene of one step in Foxglove's well-known `SceneUpdate`, so that a
//! recording or the live view opens in Foxglove's 3D panel without custom work: the
//! defenders (blue) and attackers (red) as spheres, the strings between adjacent defenders
//! (SPEC.md §6: within the effective barrier threshold; a closed loop is drawn thicker),
//! the formation's slots as a line through them, the protected area (red disc), the safe
//! area (green disc) and the obstacles (grey columns). Lengths are the simulation's metres
//! (frame `herd`, the plane z = 0).

use foxglove::messages::{
    Color, CylinderPrimitive, LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive,
    Timestamp, Vector3, line_primitive,
};
use herding::geometry::Disk;
use herding::math::{Vec2, vec2};
use herding::strings::Strings;
use herding::world::MissionContext;

use crate::messages::{DecisionMsg, WorldStateMsg};

/// The frame every entity is drawn in.
pub const FRAME: &str = "herd";
/// The spheres' diameter, m.
const ROBOT_DIAMETER: f64 = 0.8;
/// Discs are drawn this thin, m.
const DISC_HEIGHT: f64 = 0.05;

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

fn at(p: Vec2, z: f64) -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 { x: p.x, y: p.y, z }),
        orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
    })
}

fn point(p: Vec2) -> Point3 {
    Point3 { x: p.x, y: p.y, z: 0.0 }
}

fn spheres(positions: &[Vec2], color: Option<Color>) -> Vec<SpherePrimitive> {
    let size = Some(Vector3 { x: ROBOT_DIAMETER, y: ROBOT_DIAMETER, z: ROBOT_DIAMETER });
    positions.iter().map(|&p| SpherePrimitive { pose: at(p, ROBOT_DIAMETER / 2.0), size, color }).collect()
}

fn disc(area: &Disk, height: f64, color: Option<Color>) -> CylinderPrimitive {
    let d = 2.0 * area.radius;
    CylinderPrimitive {
        pose: at(area.centre, height / 2.0),
        size: Some(Vector3 { x: d, y: d, z: height }),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color,
    }
}

fn entity(id: &str, timestamp: Option<Timestamp>) -> SceneEntity {
    SceneEntity { timestamp, frame_id: FRAME.into(), id: id.into(), frame_locked: false, ..SceneEntity::default() }
}

fn line(kind: line_primitive::Type, points: Vec<Point3>, thickness: f64, color: Option<Color>) -> LinePrimitive {
    LinePrimitive {
        r#type: kind as i32,
        pose: at(vec2(0.0, 0.0), 0.0),
        thickness,
        scale_invariant: false,
        points,
        color,
        ..LinePrimitive::default()
    }
}

/// The scene of WorldState(k) with the defenders' decisions of step k (their slots; an
/// empty list draws none), stamped `timestamp`.
pub fn scene(
    world: &WorldStateMsg,
    decisions: &[DecisionMsg],
    ctx: &MissionContext,
    timestamp: Option<Timestamp>,
) -> SceneUpdate {
    let n = (world.defender_count as usize).min(world.defenders.len());
    let m = (world.attacker_count as usize).min(world.attackers.len());
    let position = |s: &crate::messages::RobotState| vec2(s.position[0], s.position[1]);
    let defenders: Vec<Vec2> = world.defenders[..n].iter().map(position).collect();
    let attackers: Vec<Vec2> = world.attackers[..m].iter().map(position).collect();

    let mut robots = entity("defenders", timestamp);
    robots.spheres = spheres(&defenders, rgba(0.12, 0.35, 0.85, 1.0));
    let mut swarm = entity("attackers", timestamp);
    swarm.spheres = spheres(&attackers, rgba(0.85, 0.15, 0.1, 1.0));

    let strings = Strings::of(&defenders, ctx.model.effective_barrier());
    let mut strung = entity("strings", timestamp);
    let segments: Vec<Point3> = strings.segments(&defenders).flat_map(|(a, b)| [point(a), point(b)]).collect();
    let thickness = if strings.closed_loop() { 0.25 } else { 0.1 };
    if !segments.is_empty() {
        strung.lines.push(line(line_primitive::Type::LineList, segments, thickness, rgba(0.15, 0.15, 0.15, 1.0)));
    }

    let mut slots = entity("slots", timestamp);
    let mut ordered: Vec<&DecisionMsg> = decisions.iter().collect();
    ordered.sort_by_key(|d| d.defender);
    let slot_points: Vec<Point3> = ordered.iter().map(|d| point(vec2(d.slot[0], d.slot[1]))).collect();
    if slot_points.len() >= 2 {
        slots.lines.push(line(line_primitive::Type::LineStrip, slot_points, 0.05, rgba(0.12, 0.35, 0.85, 0.5)));
    }

    let mut areas = entity("areas", timestamp);
    areas.cylinders.push(disc(&ctx.protected, DISC_HEIGHT, rgba(0.9, 0.2, 0.2, 0.3)));
    areas.cylinders.push(disc(&ctx.safe, DISC_HEIGHT, rgba(0.2, 0.7, 0.3, 0.3)));
    let mut obstacles = entity("obstacles", timestamp);
    obstacles.cylinders = ctx.obstacles.iter().map(|o| disc(o, 1.0, rgba(0.5, 0.5, 0.5, 0.8))).collect();

    SceneUpdate { deletions: vec![], entities: vec![robots, swarm, strung, slots, areas, obstacles] }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constellation::Constellation;
    use herding::dynamics::Robot;

    #[test]
    fn the_scene_holds_every_robot_the_strings_within_the_threshold_and_the_areas() {
        let c = Constellation::default_embedded();
        let mission = c.mission().unwrap();
        let ctx = &mission.context;
        let still = |x: f64, y: f64| Robot { position: vec2(x, y), velocity: vec2(0.0, 0.0) };
        let gap = ctx.model.effective_barrier() * 0.9;
        // Three defenders in a row (two strings; the closing pair is too far apart), one attacker.
        let world =
            WorldStateMsg::new(&[still(0.0, 0.0), still(gap, 0.0), still(2.0 * gap, 0.0)], &[still(30.0, 0.0)], 0);
        let decision = |i: u32| DecisionMsg { defender: i, slot: [i as f64, 1.0], ..DecisionMsg::default() };
        let scene = scene(&world, &[decision(1), decision(0)], ctx, None);
        let named = |id: &str| scene.entities.iter().find(|e| e.id == id).unwrap();
        assert_eq!(named("defenders").spheres.len(), 3);
        assert_eq!(named("attackers").spheres.len(), 1);
        assert_eq!(named("strings").lines[0].points.len(), 4, "two segments of two points");
        assert_eq!(named("slots").lines[0].points[0].x, 0.0, "slots in defender order");
        assert_eq!(named("areas").cylinders.len(), 2);
        assert_eq!(named("obstacles").cylinders.len(), ctx.obstacles.len());
    }
}
