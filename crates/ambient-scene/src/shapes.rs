//! Procedural meshes (Y up) for tests, benchmarks and the generated scenes.

use std::f32::consts::{PI, TAU};

use glam::{Vec2, Vec3};

use crate::scene::Scene;

/// A named part of a generated scene with its base colour (`None`: no material).
pub type Part = (&'static str, Mesh, Option<[f32; 4]>);

/// An indexed triangle mesh with per-vertex normals.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Positions.
    pub positions: Vec<Vec3>,
    /// Unit normals.
    pub normals: Vec<Vec3>,
    /// Counter-clockwise triangles.
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// Adds this mesh to `scene` as one instance with the given node/mesh/primitive ids.
    pub fn add_to(self, scene: &mut Scene, ids: (usize, usize, usize)) {
        scene.push_instance(ids, self.positions, Some(self.normals), None, self.triangles, [1.0; 4]);
    }

    /// Moves every vertex by `offset`.
    pub fn translated(mut self, offset: Vec3) -> Mesh {
        for p in &mut self.positions {
            *p += offset;
        }
        self
    }

    /// Appends `other`.
    pub fn append(&mut self, other: Mesh) {
        let base = self.positions.len() as u32;
        self.positions.extend(other.positions);
        self.normals.extend(other.normals);
        self.triangles.extend(other.triangles.into_iter().map(|t| t.map(|i| i + base)));
    }

    /// A grid of `nu × nv` quads over the parametric square, `f(u, v)` giving the point; normals from the
    /// mesh (area-weighted). `flip` reverses the winding.
    pub fn grid(nu: u32, nv: u32, flip: bool, f: impl Fn(f32, f32) -> Vec3) -> Mesh {
        let mut m = Mesh::default();
        for j in 0..=nv {
            for i in 0..=nu {
                m.positions.push(f(i as f32 / nu as f32, j as f32 / nv as f32));
            }
        }
        let idx = |i: u32, j: u32| j * (nu + 1) + i;
        for j in 0..nv {
            for i in 0..nu {
                let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
                if flip {
                    m.triangles.extend([[a, c, b], [a, d, c]]);
                } else {
                    m.triangles.extend([[a, b, c], [a, c, d]]);
                }
            }
        }
        // Collapsed rows (a sphere's poles) give triangles of zero area: leave them out.
        let p = &m.positions;
        m.triangles.retain(|t| {
            let [a, b, c] = t.map(|i| p[i as usize]);
            (b - a).cross(c - a).length_squared() > 0.0
        });
        m.normals = crate::scene::vertex_normals(&m.positions, &m.triangles);
        m
    }
}

/// A horizontal square of side `size` centred at `center`, facing +Y, with `n × n` quads.
pub fn plane(center: Vec3, size: f32, n: u32) -> Mesh {
    // u along +X, v along −Z: counter-clockwise seen from above.
    Mesh::grid(n, n, false, |u, v| center + Vec3::new((u - 0.5) * size, 0.0, (0.5 - v) * size))
}

/// A vertical rectangle in the plane `x = x0`, facing +X: `z ∈ [−w/2, w/2]`, `y ∈ [0, h]`.
pub fn wall(x0: f32, w: f32, h: f32, n: u32) -> Mesh {
    Mesh::grid(n, n, false, |u, v| Vec3::new(x0, u * h, (v - 0.5) * w))
}

/// A cylindrical well of radius `r` and depth `h` with its rim at `y = 0`: a bottom disc (vertex 0 is its
/// centre), the inner wall, and a ground ring out to radius `outer`. `segments` around the axis.
pub fn well(r: f32, h: f32, outer: f32, segments: u32, rings: u32) -> Mesh {
    let mut m = Mesh::default();
    // Bottom disc: centre, then `rings` circles.
    m.positions.push(Vec3::new(0.0, -h, 0.0));
    for k in 1..=rings {
        let rk = r * k as f32 / rings as f32;
        for s in 0..segments {
            let a = TAU * s as f32 / segments as f32;
            m.positions.push(Vec3::new(rk * a.cos(), -h, -rk * a.sin()));
        }
    }
    let ring = |k: u32, s: u32| 1 + (k - 1) * segments + s % segments;
    for s in 0..segments {
        m.triangles.push([0, ring(1, s), ring(1, s + 1)]);
    }
    for k in 1..rings {
        for s in 0..segments {
            let (a, b, c, d) = (ring(k, s), ring(k + 1, s), ring(k + 1, s + 1), ring(k, s + 1));
            m.triangles.extend([[a, b, c], [a, c, d]]);
        }
    }
    m.normals = vec![Vec3::Y; m.positions.len()];
    // Inner wall, facing the axis.
    let rows = (rings * 2).max(8);
    let mut wall = Mesh::grid(segments, rows, true, |u, v| {
        let a = TAU * u;
        Vec3::new(r * a.cos(), -h + v * h, -r * a.sin())
    });
    wall.normals = wall.positions.iter().map(|p| Vec3::new(-p.x, 0.0, -p.z).normalize()).collect();
    m.append(wall);
    // Ground ring at y = 0.
    let mut ground = Mesh::grid(segments, rings, true, |u, v| {
        let a = TAU * u;
        let rr = r + (outer - r) * v;
        Vec3::new(rr * a.cos(), 0.0, -rr * a.sin())
    });
    ground.normals = vec![Vec3::Y; ground.positions.len()];
    m.append(ground);
    m
}

/// The six faces of an axis-aligned box: outward normal `n` and in-face axes `u`, `v` with `u × v = n`.
fn box_faces() -> impl Iterator<Item = (Vec3, Vec3, Vec3)> {
    (0..3).flat_map(|axis| {
        [-1.0f32, 1.0].map(move |sign| {
            let n = Vec3::from_array(std::array::from_fn(|k| if k == axis { sign } else { 0.0 }));
            let u = Vec3::from_array(std::array::from_fn(|k| if k == (axis + 1) % 3 { 1.0 } else { 0.0 }));
            (n, u, n.cross(u))
        })
    })
}

/// An axis-aligned box with flat faces (each face its own four vertices), facing outwards.
pub fn cuboid(center: Vec3, half: Vec3) -> Mesh {
    grid_box(center, half, 1)
}

/// An axis-aligned box whose six faces are `n × n` grids (flat normals, outward winding): finely
/// enough tessellated for per-vertex data to show contact shadows along its edges.
pub fn grid_box(center: Vec3, half: Vec3, n: u32) -> Mesh {
    let mut m = Mesh::default();
    for (nrm, u, v) in box_faces() {
        let mut face =
            Mesh::grid(n, n, false, |a, b| center + half * (nrm + (2.0 * a - 1.0) * u + (2.0 * b - 1.0) * v));
        face.normals = vec![nrm; face.positions.len()];
        m.append(face);
    }
    m
}

/// A hemispherical bowl resting on `y = 0`: inner surface of radius `r` facing the centre, outer
/// surface of radius `r + thickness`, and the flat rim between them at the centre's height.
pub fn bowl(r: f32, thickness: f32, segments: u32, stacks: u32) -> Mesh {
    let ro = r + thickness;
    let c = Vec3::new(0.0, ro, 0.0);
    let point = |rad: f32, u: f32, v: f32| {
        let (theta, phi) = (0.5 * PI * v, TAU * u);
        c + rad * Vec3::new(theta.sin() * phi.cos(), -theta.cos(), -theta.sin() * phi.sin())
    };
    let mut inner = Mesh::grid(segments, stacks, true, |u, v| point(r, u, v));
    inner.normals = inner.positions.iter().map(|p| (c - *p).normalize()).collect();
    let mut outer = Mesh::grid(segments, stacks, false, |u, v| point(ro, u, v));
    outer.normals = outer.positions.iter().map(|p| (*p - c).normalize()).collect();
    let mut rim = Mesh::grid(segments, 2, true, |u, v| point(r + v * thickness, u, 1.0));
    rim.normals = vec![Vec3::Y; rim.positions.len()];
    inner.append(outer);
    inner.append(rim);
    inner
}

/// A UV sphere with exact radial normals.
pub fn sphere(center: Vec3, radius: f32, segments: u32, stacks: u32) -> Mesh {
    let mut m = Mesh::grid(segments, stacks, false, |u, v| {
        let (theta, phi) = (PI * v, TAU * u);
        center + radius * Vec3::new(theta.sin() * phi.cos(), -theta.cos(), -theta.sin() * phi.sin())
    });
    m.normals = m.positions.iter().map(|p| (*p - center).normalize()).collect();
    m
}

/// A (p, q) torus knot tube: `tubular × radial` quads, knot radius `r_knot`, tube radius `r_tube`.
pub fn torus_knot(p: u32, q: u32, r_knot: f32, r_tube: f32, tubular: u32, radial: u32) -> Mesh {
    let curve = |t: f32| {
        let (p, q) = (p as f32, q as f32);
        let rr = r_knot * (2.0 + (q * t).cos()) / 3.0;
        Vec3::new(rr * (p * t).cos(), r_knot * (q * t).sin() / 3.0, rr * (p * t).sin())
    };
    let mut m = Mesh::grid(tubular, radial, true, |u, v| {
        let t = TAU * u;
        let c = curve(t);
        let tangent = (curve(t + 1e-3) - curve(t - 1e-3)).normalize();
        let n = (curve(t + 1e-3) + curve(t - 1e-3) - 2.0 * c).normalize_or(Vec3::Y);
        let b = tangent.cross(n).normalize();
        let n = b.cross(tangent);
        let a = TAU * v;
        let d = Vec2::from_angle(a);
        c + r_tube * (d.x * n + d.y * b)
    });
    // The grid's seams (u = 1 ≡ u = 0, v = 1 ≡ v = 0) are duplicated vertices: normals from the tube.
    m.normals = (0..=radial)
        .flat_map(|j| (0..=tubular).map(move |i| (i, j)))
        .map(|(i, j)| {
            let t = TAU * i as f32 / tubular as f32;
            let p = m.positions[(j * (tubular + 1) + i) as usize];
            (p - curve(t)).normalize()
        })
        .collect();
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_face_the_way_their_normals_say() {
        for (k, m) in [
            cuboid(Vec3::ONE, Vec3::new(1.0, 2.0, 3.0)),
            plane(Vec3::ZERO, 2.0, 4),
            wall(0.0, 2.0, 1.0, 3),
            well(1.0, 1.0, 2.0, 16, 3),
            sphere(Vec3::ZERO, 1.0, 16, 8),
            torus_knot(2, 3, 1.0, 0.2, 64, 8),
        ]
        .into_iter()
        .enumerate()
        {
            let mut agree = 0;
            for t in &m.triangles {
                let [a, b, c] = t.map(|i| m.positions[i as usize]);
                let g = (b - a).cross(c - a);
                if g.length() < 1e-6 {
                    continue;
                }
                let n = m.normals[t[0] as usize] + m.normals[t[1] as usize] + m.normals[t[2] as usize];
                agree += (g.dot(n) > 0.0) as usize;
                assert!(g.dot(n) > 0.0, "shape {k}: winding disagrees with normals at {a} {b} {c}: g {g} n {n}");
            }
            assert!(agree > 0);
        }
    }
}
