//! Bounded Voronoi cells of a few sites (notes/baselines.md §2.2, "Geometry"): each cell
//! is the bounding box clipped by the bisector half-planes of the other sites, and every
//! edge remembers which site's bisector made it, so that the edge a pursuer shares with
//! the attacker's cell is found by its label.
//!
//! ```text
//! cell(a) = box ∩ { q : (q − (p_a + p_b)/2) · (p_b − p_a) <= 0 }   for every other site b
//! ```
//! O(n²) per cell; with n <= 12 sites no crate is needed.

use herding::geometry::distance_point_segment;
use herding::math::{Real, Vec2, vec2};

/// What made an edge of a cell: the bounding box, or the bisector with site `b`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EdgeSource {
    /// A side of the bounding box.
    Bound,
    /// The bisector between the cell's site and site `b` (index into the sites).
    Site(usize),
}

/// A convex cell: vertices in counter-clockwise order, `sources[k]` the source of the
/// edge from `vertices[k]` to `vertices[k + 1]` (cyclically).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Cell {
    /// The vertices, counter-clockwise.
    pub vertices: Vec<Vec2>,
    /// The source of each edge (same length as `vertices`).
    pub sources: Vec<EdgeSource>,
}

/// An edge of a cell as a segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Edge {
    /// One end.
    pub from: Vec2,
    /// The other end.
    pub to: Vec2,
}

impl Edge {
    /// The midpoint.
    pub fn midpoint(&self) -> Vec2 {
        (self.from + self.to) / 2.0
    }

    /// The length, m.
    pub fn length(&self) -> Real {
        (self.to - self.from).norm()
    }
}

impl Cell {
    /// The axis-aligned box `[min, max]` as a cell.
    pub fn bounding_box(min: Vec2, max: Vec2) -> Self {
        Self { vertices: vec![min, vec2(max.x, min.y), max, vec2(min.x, max.y)], sources: vec![EdgeSource::Bound; 4] }
    }

    /// The Voronoi cell of `sites[site]` inside `bound`.
    pub fn of(sites: &[Vec2], site: usize, bound: &Cell) -> Self {
        let p = sites[site];
        let mut cell = bound.clone();
        for (b, &q) in sites.iter().enumerate() {
            if b == site || (q - p).norm_squared() == 0.0 {
                continue;
            }
            cell = cell.clipped(p, q, b);
            if cell.vertices.is_empty() {
                break;
            }
        }
        cell
    }

    /// This cell cut by the half-plane of points nearer `p` than `q` (Sutherland–Hodgman
    /// on one line); the new edge along the bisector gets the label `Site(label)`.
    fn clipped(&self, p: Vec2, q: Vec2, label: usize) -> Self {
        let normal = q - p;
        let middle = (p + q) / 2.0;
        let side = |v: Vec2| (v - middle).dot(&normal); // <= 0 inside
        let n = self.vertices.len();
        let mut out = Cell::default();
        for k in 0..n {
            let (a, b) = (self.vertices[k], self.vertices[(k + 1) % n]);
            let (sa, sb) = (side(a), side(b));
            if sa <= 0.0 {
                out.vertices.push(a);
                // The edge from a keeps its source (if it leaves, the part up to the
                // crossing is what remains of it).
                out.sources.push(self.sources[k]);
            }
            if (sa <= 0.0) != (sb <= 0.0) {
                let t = sa / (sa - sb);
                let crossing = a + (b - a) * t;
                out.vertices.push(crossing);
                // Leaving: the edge from the crossing runs along the bisector.
                // Entering: the edge from the crossing continues the old edge.
                out.sources.push(if sa <= 0.0 { EdgeSource::Site(label) } else { self.sources[k] });
            }
        }
        out.remove_duplicates();
        out
    }

    /// Drops vertices that repeat the previous one (a clip through a vertex).
    fn remove_duplicates(&mut self) {
        let mut k = 0;
        while self.vertices.len() > 1 && k < self.vertices.len() {
            let next = (k + 1) % self.vertices.len();
            if (self.vertices[k] - self.vertices[next]).norm() < 1e-12 {
                self.vertices.remove(k);
                self.sources.remove(k);
            } else {
                k += 1;
            }
        }
    }

    /// The edges of the cell with their sources.
    pub fn edges(&self) -> impl Iterator<Item = (Edge, EdgeSource)> + '_ {
        let n = self.vertices.len();
        (0..n).map(move |k| (Edge { from: self.vertices[k], to: self.vertices[(k + 1) % n] }, self.sources[k]))
    }

    /// The edge shared with site `b` (the longest, should rounding split it), if any.
    pub fn shared_edge(&self, b: usize) -> Option<Edge> {
        self.edges()
            .filter(|(e, s)| *s == EdgeSource::Site(b) && e.length() > 1e-9)
            .map(|(e, _)| e)
            .max_by(|x, y| x.length().total_cmp(&y.length()))
    }

    /// The area, m².
    pub fn area(&self) -> Real {
        let n = self.vertices.len();
        (0..n)
            .map(|k| {
                let (a, b) = (self.vertices[k], self.vertices[(k + 1) % n]);
                a.x * b.y - a.y * b.x
            })
            .sum::<Real>()
            / 2.0
    }

    /// Whether `q` lies in the (closed) cell.
    pub fn contains(&self, q: Vec2) -> bool {
        let n = self.vertices.len();
        n >= 3
            && (0..n).all(|k| {
                let (a, b) = (self.vertices[k], self.vertices[(k + 1) % n]);
                (b - a).perp(&(q - a)) >= -1e-12
            })
    }

    /// The point of the cell nearest `q` (`q` itself when inside).
    pub fn nearest_point(&self, q: Vec2) -> Vec2 {
        if self.contains(q) || self.vertices.is_empty() {
            return q;
        }
        self.edges()
            .map(|(e, _)| distance_point_segment(q, e.from, e.to))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map_or(q, |(_, nearest)| nearest)
    }
}

/// The box around `points` grown by `margin` on every side.
pub fn bounding_box_around(points: impl IntoIterator<Item = Vec2>, margin: Real) -> Cell {
    let mut min = vec2(Real::INFINITY, Real::INFINITY);
    let mut max = vec2(Real::NEG_INFINITY, Real::NEG_INFINITY);
    for p in points {
        min = min.inf(&p);
        max = max.sup(&p);
    }
    Cell::bounding_box(min - vec2(margin, margin), max + vec2(margin, margin))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Cell {
        Cell::bounding_box(vec2(-10.0, -10.0), vec2(10.0, 10.0))
    }

    #[test]
    fn two_sites_split_the_box_along_their_bisector() {
        let sites = [vec2(-2.0, 0.0), vec2(2.0, 0.0)];
        let left = Cell::of(&sites, 0, &square());
        assert!((left.area() - 200.0).abs() < 1e-9, "half of 400: {}", left.area());
        let edge = left.shared_edge(1).expect("they share the bisector");
        assert!((edge.midpoint() - vec2(0.0, 0.0)).norm() < 1e-9);
        assert!((edge.length() - 20.0).abs() < 1e-9);
        assert!(left.shared_edge(0).is_none());
        assert!(left.contains(vec2(-5.0, 3.0)) && !left.contains(vec2(1.0, 0.0)));
    }

    #[test]
    fn a_site_ringed_by_four_has_a_diamond_cell_sharing_an_edge_with_each() {
        let sites = [vec2(0.0, 0.0), vec2(2.0, 0.0), vec2(0.0, 2.0), vec2(-2.0, 0.0), vec2(0.0, -2.0)];
        let cell = Cell::of(&sites, 0, &square());
        assert!((cell.area() - 4.0).abs() < 1e-9, "a 2 x 2 square: {}", cell.area());
        for (b, site) in sites.iter().enumerate().skip(1) {
            let edge = cell.shared_edge(b).expect("each neighbour shares an edge");
            assert!((edge.length() - 2.0).abs() < 1e-9);
            assert!((edge.midpoint() - site / 2.0).norm() < 1e-9);
        }
        assert!(cell.sources.iter().all(|s| *s != EdgeSource::Bound));
    }

    #[test]
    fn the_nearest_point_of_a_cell_to_an_outside_point_lies_on_its_boundary() {
        let sites = [vec2(0.0, 0.0), vec2(4.0, 0.0)];
        let cell = Cell::of(&sites, 0, &square());
        assert_eq!(cell.nearest_point(vec2(-1.0, 1.0)), vec2(-1.0, 1.0), "inside");
        assert!((cell.nearest_point(vec2(6.0, 1.0)) - vec2(2.0, 1.0)).norm() < 1e-9);
    }

    #[test]
    fn cells_of_all_sites_tile_the_box() {
        let sites = [vec2(1.0, 2.0), vec2(-3.0, 4.0), vec2(5.0, -1.0), vec2(0.0, -6.0), vec2(-7.0, -2.0)];
        let total: Real = (0..sites.len()).map(|i| Cell::of(&sites, i, &square()).area()).sum();
        assert!((total - 400.0).abs() < 1e-6, "{total}");
    }
}
