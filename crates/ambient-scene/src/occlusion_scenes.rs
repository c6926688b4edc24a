//! The specular-occlusion scenes (docs/verification.md, "Specular occlusion"): configurations where
//! the unblocked set of a surface point is not one cap — sky on several sides, two openings, a band
//! — made to break a single cone, and a few where one cap is right. All solids are closed
//! (single-sided materials cull their back faces), on the common 8 × 8 floor.

use std::f32::consts::PI;

use glam::Vec3;

use crate::shapes::{self, Mesh, Part, grid_box};

fn floor() -> Mesh {
    shapes::plane(Vec3::ZERO, 8.0, 128)
}

fn parts(solids: Vec<(&'static str, Mesh)>) -> Vec<Part> {
    std::iter::once(("floor", floor(), None)).chain(solids.into_iter().map(|(n, m)| (n, m, None))).collect()
}

/// A 1.6 × 0.1 × 1.6 slab hovering 0.6 above the floor: under it, sky on every side.
pub fn canopy() -> Vec<Part> {
    parts(vec![("canopy", grid_box(Vec3::new(0.0, 0.65, 0.0), Vec3::new(0.8, 0.05, 0.8), 24))])
}

/// Two walls 1.2 high and 3 long, 0.6 apart: between them the sky is a band.
pub fn slot() -> Vec<Part> {
    let wall = |x: f32| grid_box(Vec3::new(x, 0.6, 0.0), Vec3::new(0.05, 0.6, 1.5), 32);
    parts(vec![("wall-a", wall(-0.35)), ("wall-b", wall(0.35))])
}

/// Two walls 1.2 high meeting at a right angle.
pub fn corner() -> Vec<Part> {
    let a = grid_box(Vec3::new(-0.05, 0.6, 0.95), Vec3::new(0.05, 0.6, 1.05), 32);
    let b = grid_box(Vec3::new(0.95, 0.6, -0.05), Vec3::new(0.95, 0.6, 0.05), 32);
    parts(vec![("wall-a", a), ("wall-b", b)])
}

/// A closed 2 × 1 × 2 room whose roof has two 0.5 × 0.5 skylights: inside, the sky is two caps.
pub fn openings() -> Vec<Part> {
    let (h, t) = (1.0, 0.1);
    let wall = |c: Vec3, half: Vec3| grid_box(c, half, 24);
    let mut room = wall(Vec3::new(-1.0 - t / 2.0, h / 2.0, 0.0), Vec3::new(t / 2.0, h / 2.0, 1.0 + t));
    room.append(wall(Vec3::new(1.0 + t / 2.0, h / 2.0, 0.0), Vec3::new(t / 2.0, h / 2.0, 1.0 + t)));
    room.append(wall(Vec3::new(0.0, h / 2.0, -1.0 - t / 2.0), Vec3::new(1.0, h / 2.0, t / 2.0)));
    room.append(wall(Vec3::new(0.0, h / 2.0, 1.0 + t / 2.0), Vec3::new(1.0, h / 2.0, t / 2.0)));
    // The roof: two strips along x and three blocks between the skylights at x = ±0.5.
    let y = h + t / 2.0;
    let mut roof = wall(Vec3::new(0.0, y, -0.625 - t / 2.0), Vec3::new(1.0 + t, t / 2.0, 0.375 + t / 2.0));
    roof.append(wall(Vec3::new(0.0, y, 0.625 + t / 2.0), Vec3::new(1.0 + t, t / 2.0, 0.375 + t / 2.0)));
    for (x, half) in [(-0.875 - t / 2.0, 0.125 + t / 2.0), (0.0, 0.25), (0.875 + t / 2.0, 0.125 + t / 2.0)] {
        roof.append(wall(Vec3::new(x, y, 0.0), Vec3::new(half, t / 2.0, 0.25)));
    }
    parts(vec![("room", room), ("roof", roof)])
}

/// A partial ring: 270° of a wall (radius 0.8 to 0.9, 0.8 high) around the origin, open towards +x.
pub fn ring() -> Vec<Part> {
    let (r0, r1, h) = (0.8f32, 0.9f32, 0.8f32);
    let (a0, a1) = (PI / 4.0, 2.0 * PI - PI / 4.0);
    let at = |r: f32, a: f32, y: f32| Vec3::new(r * a.cos(), y, -r * a.sin());
    let ang = |u: f32| a0 + (a1 - a0) * u;
    let (seg, rows) = (96, 24);
    let mut m = outward(Mesh::grid(seg, rows, false, |u, v| at(r1, ang(u), h * v)), |p| Vec3::new(p.x, 0.0, p.z));
    m.append(outward(Mesh::grid(seg, rows, false, |u, v| at(r0, ang(u), h * v)), |p| -Vec3::new(p.x, 0.0, p.z)));
    m.append(outward(Mesh::grid(seg, 2, false, |u, v| at(r0 + (r1 - r0) * v, ang(u), h)), |_| Vec3::Y));
    for (a, side) in [(a0, -1.0f32), (a1, 1.0)] {
        let tangent = Vec3::new(-a.sin(), 0.0, -a.cos()) * side;
        m.append(outward(Mesh::grid(2, rows, false, |u, v| at(r0 + (r1 - r0) * u, a, h * v)), move |_| tangent));
    }
    parts(vec![("ring", m)])
}

/// A cave mouth: a tunnel 0.8 wide, 0.6 high and 1.5 deep, closed at the back, open towards +z.
pub fn cave() -> Vec<Part> {
    let mut m = grid_box(Vec3::new(-0.45, 0.35, -0.75), Vec3::new(0.05, 0.35, 0.75), 24);
    m.append(grid_box(Vec3::new(0.45, 0.35, -0.75), Vec3::new(0.05, 0.35, 0.75), 24));
    m.append(grid_box(Vec3::new(0.0, 0.75, -0.8), Vec3::new(0.5, 0.05, 0.8), 24));
    m.append(grid_box(Vec3::new(0.0, 0.35, -1.55), Vec3::new(0.5, 0.35, 0.05), 16));
    parts(vec![("cave", m)])
}

/// Six steps, each 0.2 high and 0.3 deep, 2 wide, rising towards −z.
pub fn stairs() -> Vec<Part> {
    let mut m = Mesh::default();
    for k in 0..6 {
        let top = 0.2 * (k as f32 + 1.0);
        let z = -0.3 * k as f32 - 0.15;
        m.append(grid_box(Vec3::new(0.0, top / 2.0, z), Vec3::new(1.0, top / 2.0, 0.15), 16));
    }
    parts(vec![("stairs", m)])
}

/// `m` with its winding reversed where its first triangle faces against `out(centroid)`; normals
/// recomputed from the winding.
fn outward(mut m: Mesh, out: impl Fn(Vec3) -> Vec3) -> Mesh {
    if let Some(t) = m.triangles.first() {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        if (b - a).cross(c - a).dot(out((a + b + c) / 3.0)) < 0.0 {
            for t in &mut m.triangles {
                t.swap(1, 2);
            }
        }
    }
    m.normals = crate::scene::vertex_normals(&m.positions, &m.triangles);
    m
}
