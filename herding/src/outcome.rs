//! Breach, surrounded and delivered (SPEC.md §6). OWNER: helper H1.

use crate::geometry::Disk;
use crate::math::Vec2;
use crate::strings::Strings;

/// Any attacker with |p_j − p_p| <= ρ_p.
pub fn breached(attackers: &[Vec2], protected: &Disk) -> bool {
    let _ = (attackers, protected);
    todo!("H1")
}

/// Closed loop, and every attacker inside the polygon of the defenders in index order.
pub fn surrounded(defenders: &[Vec2], strings: &Strings, attackers: &[Vec2]) -> bool {
    let _ = (defenders, strings, attackers);
    todo!("H1")
}

/// Surrounded and the swarm centre within ρ_s of p_s.
pub fn delivered(is_surrounded: bool, swarm_centre: Vec2, safe: &Disk) -> bool {
    let _ = (is_surrounded, swarm_centre, safe);
    todo!("H1")
}
