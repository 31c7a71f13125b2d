//! What the pore-water tests share: the network's settings, a world of a packing, and the
//! independent geometry they check the stage against.

use sandquake::generated_scene;
use sandquake::packing::PackingState;
use sandquake::pore::PoreSettings;
use sandquake::scene::Scene;
use sandquake::world::World;
use sandquake::Vec2;

pub fn settings(k1: f64, k2: f64, k3: f64) -> PoreSettings {
    PoreSettings {
        bulk_modulus: 2.4e3,
        conductance: sandquake::case::Conductance::Paper { open: k1, contact: k2, frame: k3 },
        contact_gap: 2.0e-5,
        pore_gap: 5.0e-4,
        rebuild_interval: u64::MAX,
        rebuild_displacement: f64::INFINITY,
        flow_interval: 1,
        solver: sandquake::pore::PoreSolver::Explicit,
        ledger_gap_work: false,
        gradient_force: false,
    }
}

/// A world of `packing` as a scene of the generated spec (laminar walls) makes it: the roles
/// mapped to kinds by the scene itself.
pub fn world_of(packing: &PackingState) -> World {
    let scene = Scene::build(packing, None, generated_scene::spec(false)).unwrap();
    let (_, mut world, _) = scene.into_step();
    world.particles.velocity.fill(Vec2::zeros());
    world.particles.angular_velocity.fill(0.0);
    world
}

/// The angle at `o` of the triangle (o, x, y), rad, by the half-angle formula (2 atan2 of the
/// unit vectors' difference and sum: accurate at every angle), independent of the stage's
/// atan2(cross, dot).
pub fn exact_corner(o: Vec2, x: Vec2, y: Vec2) -> f64 {
    let (u, w) = ((x - o).normalize(), (y - o).normalize());
    2.0 * (u - w).norm().atan2((u + w).norm())
}

/// Convex hull (Andrew's monotone chain), counter-clockwise, collinear points dropped.
pub fn hull(points: &[Vec2]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len()).collect();
    idx.sort_by(|&a, &b| points[a].x.total_cmp(&points[b].x).then(points[a].y.total_cmp(&points[b].y)));
    let cross = |o: usize, a: usize, b: usize| (points[a] - points[o]).perp(&(points[b] - points[o]));
    let mut lower: Vec<usize> = Vec::new();
    for &i in &idx {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], i) <= 0.0 {
            lower.pop();
        }
        lower.push(i);
    }
    let mut upper: Vec<usize> = Vec::new();
    for &i in idx.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], i) <= 0.0 {
            upper.pop();
        }
        upper.push(i);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}
