//! `ambient bake`: load a glTF scene, bake the per-vertex unblocked-cone data, write it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ambient_bake::Bake;
use ambient_bake::bake::histogram;
use ambient_bake::cache;
use ambient_core::atomic::Batch;
use ambient_scene::Scene;
use ambient_scene::gltf_export::{self, ColorMode};
use ambient_scene::stored::RecordedSettings;
use anyhow::Context;

use crate::options::BakeArgs;
use crate::pipeline;

/// The colour `--gltf-out` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum GltfColor {
    /// V_c as grey.
    #[value(name = "v-c")]
    VC,
    /// V_u as grey.
    #[value(name = "v-u")]
    VU,
    /// No colour attribute.
    None,
}

/// The vertices `--gltf-out` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum GltfGeometry {
    /// The file's own vertices only: the bake of those refinement or --max-edge added is left out.
    Original,
    /// The vertices refinement and --max-edge added too, every attribute interpolated: the file
    /// renders as the bake did.
    Refined,
}

/// Bake the per-vertex unblocked-cone data of a glTF scene.
#[derive(clap::Args)]
pub struct Args {
    /// The scene: a .gltf or .glb file. Default: the embedded scene (assets/scenes/airliner.glb).
    scene: Option<PathBuf>,
    #[command(flatten)]
    bake: BakeArgs,
    /// Write the bake (binary, see docs/bake.md) to this file.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Write one CSV row per vertex to this file.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Write the input scene with the bake as vertex attributes (_AMBIENT_VU, _AMBIENT_VC,
    /// _AMBIENT_BENT, _AMBIENT_COS_ALPHA, _AMBIENT_CAP1, _AMBIENT_CAP2, _AMBIENT_CAPS_MIX) and a
    /// grey colour, as OUT.glb or OUT.gltf (+ OUT.bin).
    #[arg(long, value_name = "OUT")]
    gltf_out: Option<PathBuf>,
    /// The colour written with --gltf-out: COLOR_0 (or the next free COLOR_n) as V_c or V_u grey.
    #[arg(long, value_enum, default_value_t = GltfColor::VC)]
    gltf_color: GltfColor,
    /// The vertices written with --gltf-out: the refined mesh (what --refine and --max-edge added,
    /// every attribute interpolated; skinned primitives keep their own) or the file's own.
    #[arg(long, value_enum, default_value_t = GltfGeometry::Refined)]
    gltf_geometry: GltfGeometry,
    /// Write the bake as a NumPy archive (numpy.load): position, normal, v_u, v_c, bent,
    /// cos_alpha, cap1, cap2, mix, node, mesh, primitive, vertex, in the CSV's row order.
    #[arg(long, value_name = "FILE")]
    npz: Option<PathBuf>,
    /// Print counts, timings, ray throughput and the distributions of V_u and V_c.
    #[arg(long)]
    stats: bool,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    // `bake` always bakes (never the file's own stored bake): that is what it is for.
    let request = args.bake.request(false)?;
    let settings = request.settings;
    check_destinations(args)?;
    let scene = pipeline::load_scene(args.scene.as_deref(), &settings, args.bake.load_options())?;
    let (scene, bake) = pipeline::bake(scene, &request)?;
    // Every output staged first, then all written together: a command whose outputs cannot all be
    // written changes none of them.
    let mut batch = Batch::default();
    if let Some(out) = &args.out {
        let k = cache::key(&scene, &settings);
        batch.add(out, &cache::encode(k, settings.rays, &bake.vertices))?;
    }
    if let Some(csv) = &args.csv {
        batch.add_with(csv, |w| write_rows(w, &scene, &bake))?;
    }
    if let Some(out) = &args.gltf_out {
        stage_gltf(args, &scene, &bake, out, &mut batch)?;
    }
    if let Some(npz) = &args.npz {
        let bytes = crate::npz::archive(&scene, &bake).with_context(|| format!("writing {}", npz.display()))?;
        batch.add(npz, &bytes)?;
    }
    for path in batch.commit()? {
        status!("wrote {}", path.display());
    }
    if args.stats {
        print!("{}", stats(&scene, &bake));
    }
    Ok(())
}

/// Refuses, before any work, outputs that would replace the input scene or each other: a bake that
/// names one file twice keeps only the last write while saying it wrote each. `--gltf-out X.gltf`
/// also writes `X.bin`, which counts as an output of its own.
fn check_destinations(args: &Args) -> anyhow::Result<()> {
    let glb = |p: &Path| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    let bin = args.gltf_out.as_deref().filter(|p| !glb(p)).map(|p| p.with_extension("bin"));
    let outputs = [
        ("--out", args.out.as_deref()),
        ("--csv", args.csv.as_deref()),
        ("--gltf-out", args.gltf_out.as_deref()),
        ("--gltf-out's buffer", bin.as_deref()),
        ("--npz", args.npz.as_deref()),
    ];
    let input = args.scene.as_deref().map(|i| (i, resolved(i)));
    let mut seen: Vec<(&str, &Path, std::path::PathBuf)> = Vec::new();
    for (flag, path) in outputs.into_iter().filter_map(|(f, p)| p.map(|p| (f, p))) {
        let r = resolved(path);
        if let Some((i, _)) = input.as_ref().filter(|(_, ri)| *ri == r) {
            anyhow::bail!(
                "{flag} {}: that is the input scene {}; write the output to another file",
                path.display(),
                i.display()
            );
        }
        if let Some((other, o, _)) = seen.iter().find(|(_, _, s)| *s == r) {
            anyhow::bail!(
                "{flag} {} and {other} {} name the same file; give each output a file of its own",
                path.display(),
                o.display()
            );
        }
        ambient_core::atomic::check_destination(path).map_err(|e| anyhow::anyhow!("{flag}: {e}"))?;
        seen.push((flag, path, r));
    }
    Ok(())
}

/// `path` with its folder's links and `.`/`..` resolved (the file itself too, where it exists), so
/// that two spellings of one file compare equal.
fn resolved(path: &Path) -> std::path::PathBuf {
    if let Ok(c) = std::fs::canonicalize(path) {
        return c;
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    match (std::fs::canonicalize(parent), path.file_name()) {
        (Ok(dir), Some(name)) => dir.join(name),
        _ => path.to_owned(),
    }
}

/// Stages `--gltf-out`: the input scene's file (or the embedded scene) with the bake.
fn stage_gltf(args: &Args, scene: &Scene, bake: &Bake, out: &Path, batch: &mut Batch) -> anyhow::Result<()> {
    let settings = args.bake.settings()?;
    let color = match args.gltf_color {
        GltfColor::VC => ColorMode::VC,
        GltfColor::VU => ColorMode::VU,
        GltfColor::None => ColorMode::None,
    };
    let options = args.bake.load_options();
    let what = gltf_export::BakeToWrite {
        scene,
        vertices: &bake.vertices,
        settings: RecordedSettings::of(&settings, scene),
        color,
        geometry: match args.gltf_geometry {
            GltfGeometry::Original => gltf_export::Geometry::Original,
            GltfGeometry::Refined => gltf_export::Geometry::Refined,
        },
    };
    let warnings = match args.scene.as_deref() {
        Some(input) => gltf_export::export(input, options, &what, out, batch)?,
        None => {
            let source = gltf_export::Source {
                name: Path::new("default scene (airliner)"),
                bytes: ambient_scene::scenes::DEFAULT_GLB,
                base: None,
                options,
            };
            gltf_export::export_bytes(&source, &what, out, batch)?
        }
    };
    for w in warnings {
        log::warn!("{}: {w}", out.display());
    }
    Ok(())
}

/// The CSV header (the column order is part of the interface).
pub const CSV_HEADER: &str = "node,mesh,primitive,vertex,px,py,pz,nx,ny,nz,v_u,v_c,bx,by,bz,cos_alpha,c1x,c1y,c1z,c1_cos,c2x,c2y,c2z,c2_cos,mix,sh0,sh1,sh2,sh3,sh4,sh5,sh6,sh7,sh8,sh9,sh10,sh11,sh12,sh13,sh14,sh15,sh16,sh17,sh18,sh19,sh20,sh21,sh22,sh23,sh24";

fn write_rows(w: &mut dyn std::io::Write, scene: &Scene, bake: &Bake) -> std::io::Result<()> {
    writeln!(w, "{CSV_HEADER}")?;
    let mut line = String::new();
    for inst in &scene.instances {
        for k in 0..inst.vertex_count {
            let i = (inst.first_vertex + k) as usize;
            let (p, n, b) = (scene.positions[i], scene.normals[i], &bake.vertices[i]);
            line.clear();
            // `{}` on f32 prints the shortest text that reads back to the same value.
            let _ = write!(
                line,
                "{},{},{},{k},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                inst.node,
                inst.mesh,
                inst.primitive,
                p.x,
                p.y,
                p.z,
                n.x,
                n.y,
                n.z,
                b.v_u,
                b.v_c,
                b.bent[0],
                b.bent[1],
                b.bent[2],
                b.cos_alpha,
                b.caps[0][0],
                b.caps[0][1],
                b.caps[0][2],
                b.caps[0][3],
                b.caps[1][0],
                b.caps[1][1],
                b.caps[1][2],
                b.caps[1][3],
                b.mix
            );
            for c in b.blocked_sh {
                let _ = write!(line, ",{c}");
            }
            writeln!(w, "{line}")?;
        }
    }
    Ok(())
}

fn stats(scene: &Scene, bake: &Bake) -> String {
    let s = &bake.stats;
    let mut out = String::new();
    let _ = writeln!(out, "vertices      {}", scene.vertex_count());
    let _ = writeln!(out, "triangles     {}", scene.triangles.len());
    if s.rays == 0 {
        let _ = writeln!(out, "bvh build     - (bake read from the cache)");
        let _ = writeln!(out, "rays cast     0");
    } else {
        let _ = writeln!(out, "bvh build     {:.3} s", s.bvh_build.as_secs_f64());
        if !s.fit_tables.is_zero() {
            let _ = writeln!(out, "fit tables    {:.3} s (alongside the BVH build)", s.fit_tables.as_secs_f64());
        }
        let _ = writeln!(out, "rays cast     {}", s.rays);
        let _ = writeln!(out, "trace time    {:.3} s", s.trace.as_secs_f64());
        let _ = writeln!(out, "throughput    {:.2} Mrays/s", s.mrays_per_s());
    }
    for (name, values) in [
        ("V_u", bake.vertices.iter().map(|v| v.v_u).collect::<Vec<_>>()),
        ("V_c", bake.vertices.iter().map(|v| v.v_c).collect::<Vec<_>>()),
    ] {
        let mean = values.iter().map(|&v| f64::from(v)).sum::<f64>() / values.len().max(1) as f64;
        let _ = writeln!(out, "mean {name}      {mean:.4}");
        let h = histogram(values.iter().copied(), 10);
        let peak = h.iter().copied().max().unwrap_or(1).max(1);
        for (b, count) in h.iter().enumerate() {
            let bar = "#".repeat((count * 40).div_ceil(peak));
            let _ = writeln!(out, "  {name} {:.1}-{:.1} {count:>9} {bar}", b as f64 / 10.0, (b + 1) as f64 / 10.0);
        }
    }
    out
}
