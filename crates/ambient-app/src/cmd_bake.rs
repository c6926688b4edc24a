//! `ambient bake`: load a glTF scene, bake the per-vertex unblocked-cone data, write it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ambient_bake::bake::{BakeSettings, ValidSettings, histogram};
use ambient_bake::cache::{self, CacheOutcome};
use ambient_bake::gltf_export::{self, ColorMode};
use ambient_bake::{Bake, LoadOptions, Scene};
use anyhow::Context;

/// The bake options, shared by every subcommand that bakes.
#[derive(clap::Args, Clone, Debug)]
pub struct BakeArgs {
    /// Rays per vertex: half cosine-distributed (for V_c), half uniform (for V_u); both feed the bent normal.
    #[arg(long, default_value_t = BakeSettings::default().rays)]
    pub rays: u32,
    /// Ignore occluders farther than this (scene units). Default: unlimited.
    #[arg(long, value_name = "D")]
    pub max_distance: Option<f32>,
    /// Lift ray origins by this along the normal (scene units). Default: 1e-4 of the scene's bounding diagonal.
    #[arg(long, value_name = "E")]
    pub offset: Option<f32>,
    /// Subdivide triangles before baking until no edge is longer than this (scene units).
    #[arg(long, value_name = "L")]
    pub max_edge: Option<f32>,
    /// Bake afresh even when the cache holds this bake (the new bake still replaces the cached one).
    #[arg(long)]
    pub no_cache: bool,
    /// Bake even when the file carries a bake of its own (written by `ambient bake --gltf-out`),
    /// which render, view, figure3 and compare otherwise use as it is.
    #[arg(long)]
    pub rebake: bool,
    /// Adaptive refinement: `auto` splits the edges whose end vertices' V_c or V_u differ by more
    /// than 0.1, and long edges whose midpoint differs that much from its ends (down to 0.5 % of
    /// the scene's diagonal, 10 passes, at most 3× the vertices or 100 000 more), and bakes the
    /// new vertices; `off` bakes the mesh as it is.
    #[arg(long, value_enum, default_value_t = RefineMode::Auto)]
    pub refine: RefineMode,
    /// Read a glTF file's external URIs even where they leave its folder (absolute paths, `..`,
    /// symbolic links). Unsafe for files from untrusted sources: their URIs could name any file.
    #[arg(long)]
    pub allow_outside_uris: bool,
}

/// `--refine`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RefineMode {
    /// Refine where the visibility changes faster than the mesh's vertices.
    Auto,
    /// Bake the mesh as it is.
    Off,
}

impl BakeArgs {
    /// The refinement these options ask for.
    pub fn refine(&self) -> Option<ambient_bake::refine::Refine> {
        (self.refine == RefineMode::Auto).then(ambient_bake::refine::Refine::default)
    }

    /// How far the scene's URIs may reach.
    pub fn load_options(&self) -> LoadOptions {
        LoadOptions { allow_outside_uris: self.allow_outside_uris }
    }

    /// The settings these options describe, checked: the one place the CLI's bake options are validated.
    pub fn settings(&self) -> anyhow::Result<ValidSettings> {
        let s = BakeSettings {
            rays: self.rays,
            max_distance: self.max_distance,
            offset: self.offset,
            max_edge: self.max_edge,
        };
        Ok(s.validate()?)
    }
}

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
    /// Write the bake as a NumPy archive (numpy.load): position, normal, v_u, v_c, bent,
    /// cos_alpha, cap1, cap2, mix, node, mesh, primitive, vertex, in the CSV's row order.
    #[arg(long, value_name = "FILE")]
    npz: Option<PathBuf>,
    /// Print counts, timings, ray throughput and the distributions of V_u and V_c.
    #[arg(long)]
    stats: bool,
}

/// Loads `path` (`None`: the embedded default scene) and subdivides it as the settings ask.
pub fn load_scene(path: Option<&Path>, settings: &ValidSettings, options: LoadOptions) -> anyhow::Result<Scene> {
    let scene = match path {
        Some(p) => ambient_bake::load_with(p, options)?,
        None => ambient_bake::scenes::default_scene()?,
    };
    match settings.max_edge {
        Some(l) => ambient_bake::subdivide(&scene, l).map_err(|e| anyhow::anyhow!("{}: {e}", scene.source)),
        None => Ok(scene),
    }
}

/// The bake `scene` carries in its file, unless `--rebake`; else [`bake_fresh`]. A note says when
/// the stored bake was made with other settings than the ones given. Returns the scene the bake
/// belongs to (refined by [`bake_fresh`]; a stored bake is used as it is).
pub fn bake_scene(scene: Scene, args: &BakeArgs) -> anyhow::Result<(Scene, Bake)> {
    if let (Some(stored), false) = (&scene.stored_bake, args.rebake) {
        let given = args.settings()?;
        let recorded = stored.settings.as_ref();
        let differs = recorded.is_none_or(|s| {
            s["rays"].as_u64() != Some(u64::from(given.rays))
                || s["max_distance"].as_f64().map(|d| d as f32) != given.max_distance
                || given.offset.is_some_and(|o| s["offset"].as_f64().map(|d| d as f32) != Some(o))
        });
        if differs {
            log::info!(
                "{}: using the bake stored in the file (made with {}); --rebake bakes with the settings given",
                scene.source,
                recorded.map_or_else(|| "unrecorded settings".to_owned(), |s| s.to_string())
            );
        } else {
            log::info!("{}: using the bake stored in the file", scene.source);
        }
        let stats = ambient_bake::BakeStats {
            vertices: stored.vertices.len(),
            triangles: scene.triangles.len(),
            ..Default::default()
        };
        let bake = Bake { vertices: stored.vertices.clone(), stats };
        return Ok((scene, bake));
    }
    bake_fresh(scene, args)
}

/// Bakes `scene` through the cache (unless `no_cache`) with a terminal progress bar, then refines
/// it as `--refine` asks; returns the (refined) scene and its bake.
pub fn bake_fresh(scene: Scene, args: &BakeArgs) -> anyhow::Result<(Scene, Bake)> {
    let settings = args.settings()?;
    let bar = indicatif::ProgressBar::new(scene.vertex_count() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("baking {bar:40} {pos}/{len} vertices, {per_sec}, ETA {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let progress = |done: usize, _total: usize| {
        bar.set_position(done as u64);
        true
    };
    // --no-cache bakes afresh but still leaves the result in the cache for the next run.
    let dir = cache::cache_dir();
    let (scene, bake, outcome) = match args.refine() {
        Some(r) => {
            let (scene, bake, outcome, stats) =
                ambient_bake::refine::bake_refined(scene, &settings, &r, dir.as_deref(), !args.no_cache, &progress)?;
            if stats.passes > 0 {
                log::info!(
                    "refined {} → {} vertices in {} passes ({} baked now, the rest cached)",
                    stats.vertices_before,
                    stats.vertices_after,
                    stats.passes,
                    stats.baked
                );
            }
            (scene, bake, outcome)
        }
        None => {
            let (bake, outcome) = cache::bake_cached(&scene, &settings, dir.as_deref(), !args.no_cache, &progress)?;
            (scene, bake, outcome)
        }
    };
    bar.finish_and_clear();
    match outcome {
        CacheOutcome::Hit(path) => log::info!("reused the cached bake {}", path.display()),
        CacheOutcome::Baked { reason, stored } => {
            log::info!(
                "baked {} vertices with {} rays each in {:.2} s ({:.2} Mrays/s)",
                bake.stats.vertices,
                settings.rays,
                bake.stats.trace.as_secs_f64(),
                bake.stats.mrays_per_s()
            );
            match (reason, &stored) {
                (Some(r), Some(_)) => log::warn!("the cached bake was not usable and was replaced: {r}"),
                (Some(r), None) => log::warn!("the cached bake was not usable (and could not be replaced): {r}"),
                _ => {}
            }
            if let Some(p) = stored {
                log::debug!("cached as {}", p.display());
            }
        }
    }
    Ok((scene, bake))
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let settings = args.bake.settings()?;
    check_destinations(args)?;
    let scene = load_scene(args.scene.as_deref(), &settings, args.bake.load_options())?;
    // `bake` always bakes: that is what it is for.
    let (scene, bake) = bake_fresh(scene, &args.bake)?;
    if let Some(out) = &args.out {
        let k = cache::key(&scene, &settings);
        cache::write(out, k, settings.rays, &bake.vertices)?;
        status!("wrote {}", out.display());
    }
    if let Some(csv) = &args.csv {
        write_csv(csv, &scene, &bake).with_context(|| format!("writing {}", csv.display()))?;
        status!("wrote {}", csv.display());
    }
    if let Some(out) = &args.gltf_out {
        let color = match args.gltf_color {
            GltfColor::VC => ColorMode::VC,
            GltfColor::VU => ColorMode::VU,
            GltfColor::None => ColorMode::None,
        };
        let options = args.bake.load_options();
        let warnings = match args.scene.as_deref() {
            Some(input) => gltf_export::export(input, options, &scene, &bake, &settings, out, color)?,
            None => gltf_export::export_bytes(
                std::path::Path::new("default scene (airliner)"),
                ambient_bake::scenes::DEFAULT_GLB,
                None,
                options,
                &scene,
                &bake,
                &settings,
                out,
                color,
            )?,
        };
        for w in warnings {
            log::warn!("{}: {w}", out.display());
        }
        status!("wrote {}", out.display());
    }
    if let Some(npz) = &args.npz {
        crate::npz::write(npz, &scene, &bake).with_context(|| format!("writing {}", npz.display()))?;
        status!("wrote {}", npz.display());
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

/// The CSV header (the column order is part of the interface).
pub const CSV_HEADER: &str =
    "node,mesh,primitive,vertex,px,py,pz,nx,ny,nz,v_u,v_c,bx,by,bz,cos_alpha,c1x,c1y,c1z,c1_cos,c2x,c2y,c2z,c2_cos,mix";

fn write_csv(path: &Path, scene: &Scene, bake: &Bake) -> anyhow::Result<()> {
    Ok(ambient_core::atomic::write_with(path, |w| write_rows(w, scene, bake))?)
}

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
