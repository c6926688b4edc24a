//! `ambient bake` end to end: the CSV against an independent Monte Carlo reference, the cache
//! (reuse, corrupt, stale, --no-cache), --stats, --out, and clear errors.

#![allow(clippy::unwrap_used)] // Test helpers, like the tests, fail loudly on unexpected errors.

use std::path::Path;
use std::process::Command;

use ambient_scene::gltf_write::GltfBuilder;
use ambient_scene::shapes;
use glam::{DVec3, Vec3};

const HEADER: &str = "node,mesh,primitive,vertex,px,py,pz,nx,ny,nz,v_u,v_c,bx,by,bz,cos_alpha,c1x,c1y,c1z,c1_cos,c2x,c2y,c2z,c2_cos,mix,\
     sh0,sh1,sh2,sh3,sh4,sh5,sh6,sh7,sh8,sh9,sh10,sh11,sh12,sh13,sh14,sh15,sh16,sh17,sh18,sh19,sh20,sh21,sh22,sh23,sh24";

/// The transfer's coefficients per row.
const SH: usize = ambient_core::sh::COEFFICIENTS;

fn ambient(cache: &Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ambient"))
        .args(args)
        .env("AMBIENT_CACHE_DIR", cache)
        .env("RUST_LOG", "info")
        .output()
        .expect("run ambient")
}

fn text(o: &std::process::Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// A 4 × 4 floor (two triangles) with a unit cube standing on it.
fn scene_meshes() -> (shapes::Mesh, shapes::Mesh) {
    (shapes::plane(Vec3::ZERO, 4.0, 1), shapes::cuboid(Vec3::new(0.0, 0.5, 0.0), Vec3::splat(0.5)))
}

fn write_scene(dir: &Path) -> std::path::PathBuf {
    let (floor, cube) = scene_meshes();
    let mut b = GltfBuilder::default();
    b.add_mesh(&floor, "floor", None);
    b.add_mesh(&cube, "cube", None);
    let path = dir.join("cube on floor.glb");
    std::fs::write(&path, b.to_glb()).unwrap();
    path
}

struct Row {
    node: usize,
    p: DVec3,
    n: DVec3,
    v_u: f64,
    v_c: f64,
    b: DVec3,
    cos_alpha: f64,
    caps: [(DVec3, f64); 2],
    mix: f64,
    blocked_sh: [f64; SH],
}

fn parse_csv(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(HEADER));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 25 + SH, "{l}");
            let x = |i: usize| f[i].parse::<f64>().unwrap();
            Row {
                node: f[0].parse().unwrap(),
                p: DVec3::new(x(4), x(5), x(6)),
                n: DVec3::new(x(7), x(8), x(9)),
                v_u: x(10),
                v_c: x(11),
                b: DVec3::new(x(12), x(13), x(14)),
                cos_alpha: x(15),
                caps: [0, 4].map(|k| (DVec3::new(x(16 + k), x(17 + k), x(18 + k)), x(19 + k))),
                mix: x(24),
                blocked_sh: std::array::from_fn(|k| x(25 + k)),
            }
        })
        .collect()
}

/// Möller–Trumbore in f64: the distance to `tri` along the ray, if hit beyond `tmin`.
fn hit(o: DVec3, d: DVec3, tri: [DVec3; 3], tmin: f64) -> bool {
    let (e1, e2) = (tri[1] - tri[0], tri[2] - tri[0]);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-15 {
        return false;
    }
    let s = o - tri[0];
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    let t = e2.dot(q) / det;
    u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > tmin
}

/// Independent estimate at `p` with normal `n`: iid uniform hemisphere rays, brute force against
/// the original (unsubdivided) triangles. Returns (V_u, se, V_c, se) and the blocked transfer
/// `B_lm = (1/π) ∫_blocked (N·ω) Y_lm dω` with its standard errors (estimator `2 (N·ω) Y_lm(ω)` per
/// blocked uniform ray).
#[allow(clippy::type_complexity)]
fn reference(
    p: DVec3,
    n: DVec3,
    tris: &[[DVec3; 3]],
    rays: usize,
    rng: &mut fastrand::Rng,
) -> ((f64, f64, f64, f64), ([f64; SH], [f64; SH])) {
    let (mut su, mut sc, mut sc2) = (0.0, 0.0, 0.0);
    let (mut sb, mut sb2) = ([0.0f64; SH], [0.0f64; SH]);
    for _ in 0..rays {
        // Uniform direction on the sphere by rejection, folded into the upper hemisphere.
        let d = loop {
            let v = DVec3::new(rng.f64() * 2.0 - 1.0, rng.f64() * 2.0 - 1.0, rng.f64() * 2.0 - 1.0);
            let l = v.length_squared();
            if l > 1e-6 && l <= 1.0 {
                break v / l.sqrt();
            }
        };
        let d = if d.dot(n) < 0.0 { -d } else { d };
        if !tris.iter().any(|t| hit(p, d, *t, 1e-9)) {
            su += 1.0;
            // V_c = (1/π) ∫ cos · 1 dω = E_uniform[2 cos · 1].
            let c = 2.0 * d.dot(n);
            sc += c;
            sc2 += c * c;
        } else {
            for (k, y) in ambient_core::sh::basis(d).into_iter().enumerate() {
                let e = 2.0 * d.dot(n) * y;
                sb[k] += e;
                sb2[k] += e * e;
            }
        }
    }
    let r = rays as f64;
    let vu = su / r;
    let vc = sc / r;
    let b = sb.map(|v| v / r);
    let se_b = std::array::from_fn(|k| ((sb2[k] / r - b[k] * b[k]) / r).max(0.0).sqrt());
    ((vu, (vu * (1.0 - vu) / r).sqrt(), vc, ((sc2 / r - vc * vc) / r).sqrt()), (b, se_b))
}

#[test]
fn csv_agrees_with_an_independent_monte_carlo_reference_without_bias() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(dir.path());
    let csv = dir.path().join("bake.csv");
    let o = ambient(
        &dir.path().join("cache"),
        &["bake", scene.to_str().unwrap(), "--rays", "1024", "--max-edge", "0.25", "--csv", csv.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", text(&o));
    let rows = parse_csv(&csv);
    let (floor, cube) = scene_meshes();
    let mut tris = Vec::new();
    for m in [&floor, &cube] {
        tris.extend(m.triangles.iter().map(|t| t.map(|i| m.positions[i as usize].as_dvec3())));
    }
    // Vertices on a face at the contact of floor and cube lie on another surface's plane, where the
    // bake's offset convention and this reference's `t > 0` rule differ by design: compare elsewhere.
    let near_contact = |p: DVec3| {
        let outside = (p.x.abs() - 0.5).max(p.z.abs() - 0.5);
        (p.y < 0.01 && outside.abs() < 0.01) || (p.y < 0.01 && outside < 0.0 && p.y > -1.0)
    };
    let candidates: Vec<&Row> = rows.iter().filter(|r| !near_contact(r.p)).collect();
    assert!(candidates.len() > 300, "{} candidate vertices", candidates.len());
    let step = candidates.len() / 80;
    let mut rng = fastrand::Rng::with_seed(11);
    let (mut du, mut dc) = (Vec::new(), Vec::new());
    let mut db: Vec<Vec<f64>> = vec![Vec::new(); SH];
    let mut occluded = 0;
    for r in candidates.iter().step_by(step) {
        let ((vu, se_u, vc, se_c), (b, se_b)) = reference(r.p, r.n, &tris, 20_000, &mut rng);
        // The bake's own standard error under iid sampling, 512 rays per estimator.
        let se_bu = (r.v_u * (1.0 - r.v_u) / 512.0).sqrt();
        let se_bc = (r.v_c * (1.0 - r.v_c) / 512.0).sqrt();
        let tol = |a: f64, b: f64| 4.0 * (a * a + b * b).sqrt() + 1e-3;
        assert!((r.v_u - vu).abs() <= tol(se_u, se_bu), "V_u at {}: bake {} vs reference {vu} ± {se_u}", r.p, r.v_u);
        assert!((r.v_c - vc).abs() <= tol(se_c, se_bc), "V_c at {}: bake {} vs reference {vc} ± {se_c}", r.p, r.v_c);
        assert!((r.cos_alpha - (1.0 - r.v_u)).abs() < 1e-6);
        assert!((r.b.length() - 1.0).abs() < 1e-5 && r.b.dot(r.n) > 0.0, "bent normal {} at {}", r.b, r.p);
        // The caps: unit axes in the hemisphere (means of unblocked or blocked directions), cos
        // apertures and the mix in range; the first family's cap 1 is the cone, its cap 2 has
        // the blocked set's solid angle (cos α_o = V_u), both pooled with the like neighbours'
        // (bent normals within 18°, V_u within 0.1: ambient_bake::specular_pool::pool), so the two
        // apertures still sum to 1.
        for (axis, cos_a) in r.caps {
            assert!((axis.length() - 1.0).abs() < 1e-5 && axis.dot(r.n) >= -1e-5, "cap axis {axis} at {}", r.p);
            assert!((0.0..=1.0).contains(&cos_a), "cap aperture {cos_a} at {}", r.p);
        }
        assert!((0.0..=2.0).contains(&r.mix), "mix {} at {}", r.mix, r.p);
        if r.mix < 1.0 {
            assert!(r.caps[0].0.dot(r.b) >= 0.95 - 1e-5 && (r.caps[0].1 - r.cos_alpha).abs() <= 0.1 + 1e-5);
            assert!((r.caps[1].1 - r.v_u).abs() <= 0.1 + 1e-5, "occluder aperture at {}", r.p);
            assert!((r.caps[0].1 + r.caps[1].1 - 1.0).abs() < 1e-5, "apertures at {}", r.p);
        }
        // The transfer: the bake's 1024 rays have about √(20000/1024) ≈ 4.4× the reference's
        // standard error (the same per-ray spread or less: the bake's cosine half samples where
        // the cosine weights), so each coefficient within 4 combined standard errors.
        for k in 0..SH {
            let se = se_b[k] * (1.0f64 + 20_000.0 / 1024.0).sqrt();
            let d = r.blocked_sh[k] - b[k];
            assert!(
                d.abs() <= 4.0 * se + 1e-3,
                "B_{k} at {}: bake {} vs reference {} ± {}",
                r.p,
                r.blocked_sh[k],
                b[k],
                se_b[k]
            );
            db[k].push(d);
        }
        du.push(r.v_u - vu);
        dc.push(r.v_c - vc);
        occluded += (vu < 0.95) as usize;
    }
    assert!(occluded > 10, "only {occluded} checked vertices see the cube: the comparison would be vacuous");
    let names: Vec<String> = (0..SH).map(|k| format!("B_{k}")).collect();
    let transfer = names.iter().zip(&db).map(|(n, d)| (n.as_str(), d));
    for (name, d) in [("V_u", &du), ("V_c", &dc)].into_iter().chain(transfer) {
        let n = d.len() as f64;
        let mean = d.iter().sum::<f64>() / n;
        let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        eprintln!("{name}: {} vertices, mean bake − reference {mean:+.2e}, sd {sd:.2e}", d.len());
        assert!(mean.abs() <= 4.0 * sd / n.sqrt() + 2e-4, "{name} biased: mean difference {mean}, sd {sd}");
    }
    // Every vertex of every instance is listed, in instance order (floor node 0, then cube node 1).
    assert!(rows.windows(2).all(|w| w[0].node <= w[1].node));
}

#[test]
fn cache_is_reused_and_damaged_or_stale_caches_are_rebaked() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let scene = write_scene(dir.path());
    let s = scene.to_str().unwrap();
    let (csv1, csv2, out) = (dir.path().join("1.csv"), dir.path().join("2.csv"), dir.path().join("x.bake"));
    let first = ambient(
        &cache,
        // One bake, one cache entry: refinement (which caches each pass) is tested on its own.
        &[
            "bake",
            s,
            "--rays",
            "8",
            "--refine",
            "off",
            "--csv",
            csv1.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--stats",
        ],
    );
    assert!(first.status.success(), "{}", text(&first));
    let t = text(&first);
    for want in ["vertices", "triangles", "bvh build", "rays cast", "Mrays/s", "mean V_u", "mean V_c", "V_c 0.9-1.0"] {
        assert!(t.contains(want), "--stats lacks {want:?}:\n{t}");
    }
    assert!(out.exists());
    let entries: Vec<_> = std::fs::read_dir(&cache).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(entries.len(), 1, "one cache entry");
    let second = ambient(&cache, &["bake", s, "--rays", "8", "--refine", "off", "--csv", csv2.to_str().unwrap()]);
    assert!(text(&second).contains("reused the cached bake"), "{}", text(&second));
    assert_eq!(std::fs::read(&csv1).unwrap(), std::fs::read(&csv2).unwrap());
    // Truncated cache: warned about and rebaked, with the same result.
    let bytes = std::fs::read(&entries[0]).unwrap();
    std::fs::write(&entries[0], &bytes[..bytes.len() / 2]).unwrap();
    let third = ambient(&cache, &["bake", s, "--rays", "8", "--refine", "off", "--csv", csv2.to_str().unwrap()]);
    let t = text(&third);
    assert!(third.status.success() && t.contains("corrupt") && t.contains("baked"), "{t}");
    assert_eq!(std::fs::read(&csv1).unwrap(), std::fs::read(&csv2).unwrap());
    // A bit flip in the data.
    let mut flipped = std::fs::read(&entries[0]).unwrap();
    flipped[60] ^= 4;
    std::fs::write(&entries[0], &flipped).unwrap();
    let t = text(&ambient(&cache, &["bake", s, "--rays", "8", "--refine", "off"]));
    assert!(t.contains("checksum"), "{t}");
    // Other settings: a different key, so a fresh bake (not a reuse).
    let t = text(&ambient(&cache, &["bake", s, "--rays", "16", "--refine", "off"]));
    assert!(!t.contains("reused") && t.contains("baked"), "{t}");
    // --no-cache bakes even though the cache holds this bake.
    let t = text(&ambient(&cache, &["bake", s, "--rays", "16", "--refine", "off", "--no-cache"]));
    assert!(!t.contains("reused") && t.contains("baked"), "{t}");
    // A cache entry of another scene under this key's name is stale, not reused.
    let other = dir.path().join("other.glb");
    let mut b = GltfBuilder::default();
    b.add_mesh(&shapes::plane(Vec3::ZERO, 1.0, 1), "p", None);
    std::fs::write(&other, b.to_glb()).unwrap();
    let o = ambient(&cache, &["bake", other.to_str().unwrap(), "--rays", "8", "--refine", "off"]);
    assert!(o.status.success(), "{}", text(&o));
    let newest = std::fs::read_dir(&cache)
        .unwrap()
        .map(|e| e.unwrap().path())
        .max_by_key(|p| std::fs::metadata(p).unwrap().modified().unwrap())
        .unwrap();
    std::fs::copy(&entries[0], &newest).unwrap();
    let t = text(&ambient(&cache, &["bake", other.to_str().unwrap(), "--rays", "8", "--refine", "off"]));
    assert!(t.contains("stale"), "{t}");
}

#[test]
fn bad_input_gives_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let o = ambient(&cache, &["bake", "no/such/scene.glb"]);
    assert_eq!(o.status.code(), Some(1));
    let t = text(&o);
    assert!(t.contains("error: no/such/scene.glb: cannot read"), "{t}");
    assert!(!t.contains("panicked"), "{t}");
    let bad = dir.path().join("bad.gltf");
    std::fs::write(&bad, b"{\"asset\": ").unwrap();
    let t = text(&ambient(&cache, &["bake", bad.to_str().unwrap()]));
    assert!(t.contains("bad.gltf: malformed glTF JSON"), "{t}");
    let scene = write_scene(dir.path());
    for (flag, value, says) in [("--rays", "1", "rays"), ("--max-edge", "0", "max edge"), ("--offset", "nan", "offset")]
    {
        let o = ambient(&cache, &["bake", scene.to_str().unwrap(), flag, value]);
        assert_eq!(o.status.code(), Some(1), "{flag} {value}");
        assert!(text(&o).contains(says), "{flag} {value}: {}", text(&o));
    }
}

/// A real scanned mesh (the Stanford bunny, tests/data/bunny.glb, see bunny_to_glb.py) loads and bakes.
#[test]
fn scanned_bunny_bakes() {
    let dir = tempfile::tempdir().unwrap();
    let bunny = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/bunny.glb");
    let csv = dir.path().join("bunny.csv");
    let o = ambient(
        &dir.path().join("cache"),
        // The scan's own vertices, row for row (refinement adds its own rows; tested elsewhere).
        &["bake", bunny.to_str().unwrap(), "--rays", "8", "--refine", "off", "--csv", csv.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", text(&o));
    let rows = parse_csv(&csv);
    assert_eq!(rows.len(), 1839);
    assert!(rows.iter().all(|r| (0.0..=1.0).contains(&r.v_u) && (0.0..=1.0).contains(&r.v_c)));
    // Generated normals point outwards: most of a closed scan sees most of the sky.
    let mean_vc = rows.iter().map(|r| r.v_c).sum::<f64>() / rows.len() as f64;
    assert!(mean_vc > 0.8, "mean V_c {mean_vc}: normals inwards?");
}

/// Without a file argument the embedded default scene is baked; its platform shows the airliner's
/// shadow under the fuselage.
#[test]
fn default_scene_bakes_without_a_file() {
    let dir = tempfile::tempdir().unwrap();
    // The CSV's folder is created if missing.
    let csv = dir.path().join("new folder").join("default.csv");
    let o = ambient(&dir.path().join("cache"), &["bake", "--rays", "64", "--csv", csv.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let rows = parse_csv(&csv);
    // The platform's top (node 0, y = 0.12) under the fuselage sees it block part of the sky; its
    // corner, far from the aircraft, sees nearly all of it.
    let platform = |x: (f64, f64), z: (f64, f64)| {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| r.node == 0 && r.p.y > 0.11)
            .filter(|r| r.p.x > x.0 && r.p.x < x.1 && r.p.z.abs() > z.0 && r.p.z.abs() < z.1)
            .map(|r| r.v_c)
            .collect();
        assert!(!v.is_empty());
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (under, corner) = (platform((0.6, 1.2), (0.0, 0.1)), platform((2.3, 2.55), (2.1, 2.35)));
    assert!(under < 0.8 && corner > 0.97, "V_c under the fuselage {under}, at the platform's corner {corner}");
}

/// `--npz`: NumPy itself reads the archive (an independent reader: `numpy.load`), with the ten
/// arrays of the documented dtypes and shapes holding exactly the CSV's values, row for row.
#[test]
fn npz_is_read_by_numpy_and_equals_the_csv() {
    let has_numpy = Command::new("python3").args(["-c", "import numpy"]).status().is_ok_and(|s| s.success());
    if !has_numpy {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true but python3 has no numpy (.ci/setup installs it)"
        );
        eprintln!("\n!!!!!!!! SKIPPING: python3 with numpy is needed !!!!!!!!\n");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let scene = write_scene(dir.path());
    let (csv, npz) = (dir.path().join("b.csv"), dir.path().join("b.npz"));
    let o = ambient(
        &cache,
        &[
            "bake",
            scene.to_str().unwrap(),
            "--rays",
            "16",
            "--csv",
            csv.to_str().unwrap(),
            "--npz",
            npz.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let script = r#"
import sys, csv, numpy as np
z = np.load(sys.argv[1])
want = {"position": ("<f4", 2), "normal": ("<f4", 2), "bent": ("<f4", 2), "v_u": ("<f4", 1), "v_c": ("<f4", 1),
        "cos_alpha": ("<f4", 1), "cap1": ("<f4", 2), "cap2": ("<f4", 2), "mix": ("<f4", 1), "blocked_sh": ("<f4", 2), "node": ("<u4", 1), "mesh": ("<u4", 1), "primitive": ("<u4", 1), "vertex": ("<u4", 1)}
assert sorted(z.files) == sorted(want), z.files
rows = list(csv.DictReader(open(sys.argv[2])))
for k, (dtype, dims) in want.items():
    assert z[k].dtype.str == dtype and z[k].ndim == dims and z[k].shape[0] == len(rows), (k, z[k].dtype, z[k].shape)
cols = {"position": ("px", "py", "pz"), "normal": ("nx", "ny", "nz"), "bent": ("bx", "by", "bz"),
        "cap1": ("c1x", "c1y", "c1z", "c1_cos"), "cap2": ("c2x", "c2y", "c2z", "c2_cos"),
        "blocked_sh": tuple(f"sh{k}" for k in range(25)), "v_u": ("v_u",), "v_c": ("v_c",),
        "cos_alpha": ("cos_alpha",), "mix": ("mix",)}
# Each CSV column as an array (the text parsed to float32 as the CSV's reader would), against the
# archive's column, value for value.
for k, names in cols.items():
    for j, c in enumerate(names):
        text = np.array([r[c] for r in rows], dtype=np.float32)
        got = z[k] if z[k].ndim == 1 else z[k][:, j]
        bad = np.flatnonzero(text != got)
        assert bad.size == 0, (k, c, bad[:5])
for k in ("node", "mesh", "primitive", "vertex"):
    assert (np.array([int(r[k]) for r in rows]) == z[k].astype(np.int64)).all(), k
print(len(rows), "rows equal")
"#;
    let o =
        Command::new("python3").args(["-c", script, npz.to_str().unwrap(), csv.to_str().unwrap()]).output().unwrap();
    assert!(
        o.status.success(),
        "numpy check failed: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    eprintln!("{}", String::from_utf8_lossy(&o.stdout));
}

/// An output on the input's path (under another spelling too), or two outputs on one path, is
/// refused before any work, naming both, and no file changes.
#[test]
fn outputs_that_would_replace_the_input_or_each_other_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(dir.path());
    let before = std::fs::read(&scene).unwrap();
    let dotted = dir.path().join(".").join(scene.file_name().unwrap());
    for same in [scene.to_str().unwrap(), dotted.to_str().unwrap()] {
        for flag in ["--csv", "--out", "--gltf-out", "--npz"] {
            let o = ambient(dir.path(), &["bake", scene.to_str().unwrap(), "--rays", "8", flag, same]);
            assert!(!o.status.success(), "{flag} {same}: {}", text(&o));
            assert!(text(&o).contains("that is the input scene"), "{flag} {same}: {}", text(&o));
            assert_eq!(std::fs::read(&scene).unwrap(), before, "{flag} {same} changed the scene");
        }
    }
    let both = dir.path().join("both.out");
    let b = both.to_str().unwrap();
    let o = ambient(dir.path(), &["bake", scene.to_str().unwrap(), "--rays", "8", "--csv", b, "--npz", b]);
    assert!(!o.status.success() && text(&o).contains("name the same file"), "{}", text(&o));
    assert!(!both.exists(), "a refused bake wrote {}", both.display());
    // `--gltf-out X.gltf` writes X.bin beside it.
    let (gltf, bin) = (dir.path().join("x.gltf"), dir.path().join("x.bin"));
    let o = ambient(
        dir.path(),
        &[
            "bake",
            scene.to_str().unwrap(),
            "--rays",
            "8",
            "--gltf-out",
            gltf.to_str().unwrap(),
            "--csv",
            bin.to_str().unwrap(),
        ],
    );
    assert!(!o.status.success() && text(&o).contains("name the same file"), "{}", text(&o));
    assert!(!gltf.exists() && !bin.exists());
}

/// Outputs are all or nothing: where one cannot be written (`--gltf-out` names a folder), no other
/// is — not the CSV given before it, not the `.bin` beside the `.gltf` (which kept its old bytes) —
/// and no "wrote" is said; where all can, all are.
#[test]
fn a_bake_whose_outputs_cannot_all_be_written_writes_none() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(dir.path());
    let (csv, npz, gltf, bin) =
        (dir.path().join("a.csv"), dir.path().join("a.npz"), dir.path().join("x.gltf"), dir.path().join("x.bin"));
    std::fs::create_dir(&gltf).unwrap();
    std::fs::write(&bin, b"old").unwrap();
    let args = |g: &Path| {
        [
            "bake",
            scene.to_str().unwrap(),
            "--rays",
            "8",
            "--csv",
            csv.to_str().unwrap(),
            "--npz",
            npz.to_str().unwrap(),
            "--gltf-out",
            g.to_str().unwrap(),
        ]
        .map(str::to_owned)
    };
    let a = args(&gltf);
    let o = ambient(dir.path(), &a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!o.status.success() && !text(&o).contains("wrote"), "{}", text(&o));
    assert!(!csv.exists() && !npz.exists(), "an output was written though another failed");
    assert_eq!(std::fs::read(&bin).unwrap(), b"old", "x.bin was replaced beside a failed x.gltf");
    let good = dir.path().join("y.gltf");
    let a = args(&good);
    let o = ambient(dir.path(), &a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", text(&o));
    for p in [&csv, &npz, &good, &good.with_extension("bin")] {
        assert!(p.is_file() && text(&o).contains(&format!("wrote {}", p.display())), "{}: {}", p.display(), text(&o));
    }
}
