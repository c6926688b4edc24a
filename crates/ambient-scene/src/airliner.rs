//! The paper's Fig. 3 subject: a four-engine wide-body airliner in a Boeing 747's proportions,
//! standing on its landing gear on a platform. Procedural and deterministic; written by
//! `cargo xtask scenes` as `assets/scenes/airliner.glb`, the embedded default scene.
//!
//! Proportions ([`Airliner::default`]) are the 747-400's, in metres scaled so that the fuselage is
//! 4 units long (1 unit = 17.7 m): length 70.7 m, fuselage diameter 6.5 m, semi-span 32.2 m, leading
//! edge swept 40°, dihedral 7°, root and tip chords 16 m and 4 m, engines at 37 % and 66 % of the
//! semi-span on pylons under the wing, tailplane semi-span 11 m, fin 10.5 m high, the upper deck's
//! hump over the front third of the fuselage, belly 3 m above the ground. Axes: Y up, the nose
//! towards +X, the right wing towards +Z.
//!
//! Every part is a closed (or, at the wing and tail roots, buried) surface whose winding is made to
//! face outwards by its signed volume, with smooth normals from the mesh.

use std::f32::consts::{PI, TAU};

use glam::Vec3;

use crate::shapes::{self, Mesh};

/// The airliner's dimensions (scene units; the fuselage runs from `x = length/2` to `−length/2`).
#[derive(Clone, Copy, Debug)]
pub struct Airliner {
    /// Fuselage length.
    pub length: f32,
    /// Fuselage radius.
    pub radius: f32,
    /// Height of the ground (the platform's top) the wheels stand on.
    pub ground: f32,
    /// Height of the fuselage's underside above the ground.
    pub belly: f32,
    /// Wing semi-span, from the fuselage axis.
    pub semi_span: f32,
    /// Wing chord at the axis and at the tip.
    pub chords: (f32, f32),
    /// Leading-edge sweep (radians).
    pub sweep: f32,
    /// Dihedral (radians).
    pub dihedral: f32,
    /// Where the wing's root leading edge meets the axis, as a fraction of the length from the nose.
    pub wing_at: f32,
    /// Engine positions as fractions of the semi-span.
    pub engines: [f32; 2],
    /// Nacelle length and radius.
    pub nacelle: (f32, f32),
}

impl Default for Airliner {
    fn default() -> Self {
        let m = 4.0 / 70.7; // units per metre
        Airliner {
            length: 4.0,
            radius: 3.25 * m,
            ground: 0.12,
            belly: 3.0 * m,
            semi_span: 32.2 * m,
            chords: (16.0 * m, 4.0 * m),
            sweep: 40f32.to_radians(),
            dihedral: 7f32.to_radians(),
            wing_at: 0.40,
            engines: [0.37, 0.66],
            nacelle: (7.0 * m, 1.3 * m),
        }
    }
}

/// White fuselage, grey wings and nacelles, a blue fin, dark gear, a light platform (linear RGBA).
pub const WHITE: [f32; 4] = [0.86, 0.86, 0.84, 1.0];
/// Wings, tailplane.
pub const GREY: [f32; 4] = [0.50, 0.52, 0.55, 1.0];
/// Nacelles and pylons.
pub const NACELLE_GREY: [f32; 4] = [0.62, 0.62, 0.64, 1.0];
/// The fin.
pub const FIN_BLUE: [f32; 4] = [0.06, 0.16, 0.50, 1.0];
/// Landing gear.
pub const GEAR: [f32; 4] = [0.12, 0.12, 0.12, 1.0];
/// The platform.
pub const PLATFORM: [f32; 4] = [0.55, 0.50, 0.45, 1.0];

fn smoothstep(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Flips the winding where the signed volume says the mesh faces inwards, and recomputes normals.
fn outward(mut m: Mesh) -> Mesh {
    let volume: f32 = m
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            a.dot(b.cross(c))
        })
        .sum();
    if volume < 0.0 {
        for t in &mut m.triangles {
            t.swap(1, 2);
        }
    }
    m.normals = crate::scene::vertex_normals(&m.positions, &m.triangles);
    m
}

/// A body of revolution about the X axis: at `u ∈ [0, 1]` the section is centred at `(x(u), y(u))`
/// with half-height/half-width from `section(u, φ)` (φ = 0 on top); the seam lies underneath.
fn revolve(nu: u32, nv: u32, centre: impl Fn(f32) -> (f32, f32), section: impl Fn(f32, f32) -> (f32, f32)) -> Mesh {
    outward(Mesh::grid(nu, nv, false, |u, v| {
        let (x, y) = centre(u);
        let phi = PI + TAU * v;
        let (dy, dz) = section(u, phi);
        Vec3::new(x, y + dy, dz)
    }))
}

/// A tapered, swept lifting surface with a symmetric NACA-00xx section of thickness ratio `t`:
/// leading edge from `root` along `span_dir` × `span` (swept back by `sweep` towards −X), `up` the
/// section's thickness direction; the tip closes to zero thickness.
#[allow(clippy::too_many_arguments)]
fn wing(
    root: Vec3,
    span_dir: Vec3,
    up: Vec3,
    span: f32,
    chords: (f32, f32),
    sweep: f32,
    t: f32,
    (ns, nc): (u32, u32),
) -> Mesh {
    let naca =
        |x: f32| 5.0 * t * (0.2969 * x.sqrt() - 0.1260 * x - 0.3516 * x * x + 0.2843 * x.powi(3) - 0.1036 * x.powi(4));
    outward(Mesh::grid(ns, nc, false, |s, v| {
        let chord = chords.0 + (chords.1 - chords.0) * s;
        let le = root + span_dir * (span * s) - Vec3::X * (span * s * sweep.tan());
        // Upper surface from the trailing edge to the leading edge, then the lower one back.
        let (xc, side) = if v < 0.5 {
            (0.5 * (1.0 + (TAU * v).cos()), 1.0)
        } else {
            (0.5 * (1.0 - (PI * (2.0 * v - 1.0)).cos()), -1.0)
        };
        let tip = ((1.0 - s) / 0.03).clamp(0.0, 1.0).sqrt();
        le - Vec3::X * (xc * chord) + up * (side * naca(xc) * chord * tip)
    }))
}

/// A closed cylinder of `radius` from `a` to `b`.
fn cylinder(a: Vec3, b: Vec3, radius: f32, segments: u32) -> Mesh {
    let axis = (b - a).normalize();
    let (t, s) = axis.any_orthonormal_pair();
    let len = (b - a).length();
    // The caps are the grid's first and last rows collapsed onto the axis.
    outward(Mesh::grid(5, segments, false, |u, v| {
        let (along, r) = match (u * 5.0).round() as u32 {
            0 => (0.0, 0.0),
            1 | 2 => (0.0, radius),
            3 | 4 => (len, radius),
            _ => (len, 0.0),
        };
        let phi = TAU * v;
        a + axis * along + (t * phi.cos() + s * phi.sin()) * r
    }))
}

/// A box from its centre and half extents.
fn block(centre: Vec3, half: Vec3) -> Mesh {
    shapes::cuboid(centre, half)
}

impl Airliner {
    /// The fuselage's centre line `(x, y)` at `u` (0 nose, 1 tail).
    fn centre(&self, u: f32) -> (f32, f32) {
        let y = self.ground + self.belly + self.radius;
        let sweep_up = self.radius * 0.9 * smoothstep(0.70, 1.0, u).powf(1.3);
        (0.5 * self.length - u * self.length, y + sweep_up)
    }

    /// The fuselage's radius at `u`: an elliptic nose, a tapering tail cone closed at the end.
    fn radius_at(&self, u: f32) -> f32 {
        let r = self.radius;
        if u < 0.10 {
            r * (1.0 - (1.0 - u / 0.10).powi(2)).max(0.0).sqrt()
        } else if u < 0.68 {
            r
        } else if u < 0.995 {
            r * (1.0 - 0.82 * ((u - 0.68) / 0.315).powf(1.4))
        } else {
            0.0
        }
    }

    /// The height of the fuselage's top at `u` (where the fin stands).
    fn top(&self, u: f32) -> f32 {
        self.centre(u).1 + self.radius_at(u)
    }

    /// The named parts with their colours.
    pub fn parts(&self) -> Vec<(&'static str, Mesh, [f32; 4])> {
        let mut parts = Vec::new();
        // Fuselage with the upper deck: the section's top rises over the front third.
        let hump = |u: f32| 0.42 * self.radius * smoothstep(0.05, 0.14, u) * (1.0 - smoothstep(0.30, 0.42, u));
        let fuselage = revolve(
            160,
            48,
            |u| self.centre(u),
            |u, phi| {
                let r = self.radius_at(u);
                let c = phi.cos();
                (r * c + hump(u) * c.max(0.0).powi(2) * (r / self.radius), r * phi.sin())
            },
        );
        parts.push(("fuselage", fuselage, WHITE));
        // Wings: low on the fuselage, swept, with dihedral.
        let (_, yc) = self.centre(self.wing_at);
        let root = Vec3::new(0.5 * self.length - self.wing_at * self.length, yc - 0.55 * self.radius, 0.0);
        let mut wings = Mesh::default();
        let mut nacelles = Mesh::default();
        let mut gear = Mesh::default();
        for side in [1.0f32, -1.0] {
            let span_dir = Vec3::new(0.0, self.dihedral.sin(), side * self.dihedral.cos());
            let up = Vec3::new(0.0, self.dihedral.cos(), -side * self.dihedral.sin());
            wings.append(wing(
                root,
                span_dir,
                up,
                self.semi_span / self.dihedral.cos(),
                self.chords,
                self.sweep,
                0.11,
                (64, 40),
            ));
            // Engines on pylons under the wing, their intakes ahead of the leading edge.
            for &e in &self.engines {
                let s = self.semi_span * e / self.dihedral.cos();
                let le = root + span_dir * s - Vec3::X * (s * self.sweep.tan());
                let (len, r) = self.nacelle;
                let chord = self.chords.0 + (self.chords.1 - self.chords.0) * e;
                let wing_bottom = le.y - 0.04 * chord;
                let centre = Vec3::new(le.x + 0.55 * len, wing_bottom - 0.6 * r - r, le.z);
                let pod = revolve(
                    32,
                    24,
                    |u| (centre.x - u * len, centre.y),
                    |u, phi| {
                        let rr = if u < 0.02 {
                            0.0
                        } else if u < 0.12 {
                            r * (0.80 + 0.20 * ((u - 0.02) / 0.10).sqrt())
                        } else if u < 0.98 {
                            r * (1.0 - 0.38 * smoothstep(0.55, 0.98, u))
                        } else {
                            0.0
                        };
                        (rr * phi.cos(), rr * phi.sin())
                    },
                );
                nacelles.append(pod.translated(Vec3::new(0.0, 0.0, centre.z)));
                let pylon_h = wing_bottom - (centre.y + 0.8 * r);
                nacelles.append(block(
                    Vec3::new(centre.x - 0.45 * len, centre.y + 0.8 * r + 0.5 * pylon_h + 0.01, centre.z),
                    Vec3::new(0.40 * len, 0.5 * pylon_h + 0.02, 0.012),
                ));
            }
        }
        parts.push(("wings", wings, GREY));
        parts.push(("nacelles", nacelles, NACELLE_GREY));
        // Tailplane and fin.
        let tail_u = 0.855;
        let (tx, ty) = self.centre(tail_u);
        let mut tail = Mesh::default();
        for side in [1.0f32, -1.0] {
            let span_dir = Vec3::new(0.0, self.dihedral.sin(), side * self.dihedral.cos());
            let up = Vec3::new(0.0, self.dihedral.cos(), -side * self.dihedral.sin());
            tail.append(wing(Vec3::new(tx, ty, 0.0), span_dir, up, 0.62, (0.50, 0.16), 0.70, 0.10, (24, 24)));
        }
        parts.push(("tailplane", tail, GREY));
        let fin_u = 0.80;
        let fin_root = Vec3::new(self.centre(fin_u).0, self.top(fin_u) - 0.05, 0.0);
        let fin = wing(fin_root, Vec3::Y, Vec3::Z, 0.62, (0.78, 0.24), 0.80, 0.10, (24, 24));
        parts.push(("fin", fin, FIN_BLUE));
        // Landing gear: a nose gear and four main gears (two under the wings, two under the body),
        // struts down to pairs of wheels on the ground.
        let wheel_r = 0.045;
        let x = |u: f32| 0.5 * self.length - u * self.length;
        for (gx, gz, top) in [
            (x(0.12), 0.0, self.ground + self.belly + 0.3 * self.radius),
            (x(0.50), 0.30, root.y + 0.30 * self.dihedral.tan()),
            (x(0.50), -0.30, root.y + 0.30 * self.dihedral.tan()),
            (x(0.55), 0.10, self.ground + self.belly + 0.5 * self.radius),
            (x(0.55), -0.10, self.ground + self.belly + 0.5 * self.radius),
        ] {
            let axle = self.ground + wheel_r;
            gear.append(block(Vec3::new(gx, 0.5 * (axle + top), gz), Vec3::new(0.012, 0.5 * (top - axle), 0.012)));
            for dz in [-1.0f32, 1.0] {
                let c = Vec3::new(gx, axle, gz + dz * 0.035);
                gear.append(cylinder(c - Vec3::Z * 0.014, c + Vec3::Z * 0.014, wheel_r, 20));
            }
        }
        parts.push(("gear", gear, GEAR));
        parts
    }
}

/// The platform: a slab `2·half` wide and `height` high standing on `y = 0`, its top a grid of
/// `n × n` quads (fine enough for the contact shadows of wheels and nacelles), its sides one quad
/// high; no bottom (nothing can see it).
pub fn platform(half: (f32, f32), height: f32, n: u32) -> Mesh {
    let (hx, hz) = half;
    let mut m = Mesh::grid(n, n, true, |u, v| Vec3::new(-hx + 2.0 * hx * u, height, -hz + 2.0 * hz * v));
    m.normals = vec![Vec3::Y; m.positions.len()];
    let corners = [Vec3::new(hx, 0.0, hz), Vec3::new(hx, 0.0, -hz), Vec3::new(-hx, 0.0, -hz), Vec3::new(-hx, 0.0, hz)];
    for k in 0..4 {
        let (a, b) = (corners[k], corners[(k + 1) % 4]);
        let mut side = Mesh::grid(n, 1, true, |u, v| a + (b - a) * u + Vec3::Y * (height * v));
        let outward = (a + b).with_y(0.0);
        let normal =
            if outward.x.abs() > outward.z.abs() { Vec3::X * outward.x.signum() } else { Vec3::Z * outward.z.signum() };
        if side.triangles.first().is_some_and(|t| {
            let [p, q, r] = t.map(|i| side.positions[i as usize]);
            (q - p).cross(r - p).dot(normal) < 0.0
        }) {
            for t in &mut side.triangles {
                t.swap(1, 2);
            }
        }
        side.normals = vec![normal; side.positions.len()];
        m.append(side);
    }
    m
}

/// The airliner scene's parts: the platform (5.2 × 0.12 × 4.8) and the aircraft standing on it.
pub fn scene_parts() -> Vec<shapes::Part> {
    let plane = Airliner::default();
    let mut parts = vec![("platform", platform((2.6, 2.4), plane.ground, 112), Some(PLATFORM))];
    parts.extend(plane.parts().into_iter().map(|(n, m, c)| (n, m, Some(c))));
    parts
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The platform's faces point the way their normals say.
    #[test]
    fn platform_faces_outwards() {
        let m = platform((2.0, 1.0), 0.1, 8);
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            assert!((b - a).cross(c - a).dot(m.normals[t[0] as usize]) > 0.0, "{a} {b} {c}");
        }
    }

    /// Every part is closed where it should be (the signed volume is positive and about what its
    /// dimensions say), and the aircraft stands on the platform: the wheels touch it, nothing else
    /// reaches below it.
    #[test]
    fn parts_are_outward_and_the_aircraft_stands_on_its_wheels() {
        let a = Airliner::default();
        let parts = a.parts();
        let volume = |m: &Mesh| -> f32 {
            m.triangles
                .iter()
                .map(|t| {
                    let [p, q, r] = t.map(|i| m.positions[i as usize]);
                    p.dot(q.cross(r)) / 6.0
                })
                .sum()
        };
        let fuselage = &parts[0].1;
        let cylinder = PI * a.radius * a.radius * a.length;
        let v = volume(fuselage);
        assert!(v > 0.6 * cylinder && v < 1.2 * cylinder, "fuselage volume {v} vs cylinder {cylinder}");
        for (name, m, _) in &parts {
            assert!(volume(m) > 0.0, "{name} faces inwards");
            let low = m.positions.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
            if *name == "gear" {
                assert!((low - a.ground).abs() < 1e-3, "the wheels stand at {low}, not on the platform");
            } else {
                assert!(low > a.ground + 0.02, "{name} reaches down to {low}");
            }
        }
        // Wingspan about 64.4 m at 4/70.7 units per metre.
        let wings = &parts[1].1;
        let span = wings.positions.iter().map(|p| p.z).fold(f32::NEG_INFINITY, f32::max) * 2.0;
        assert!((span - 64.4 * 4.0 / 70.7).abs() < 0.05, "span {span}");
    }
}
