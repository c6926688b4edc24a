//! The suns of an environment map (docs/design.md §7): small regions far brighter than the sky
//! around them that hold a large share of the map's light (a sky's sun, a studio's soft boxes). Sixteen SH coefficients of per-vertex
//! transfer draw the shadow such a source casts blurred over tens of degrees; split off as a
//! directional light, it is shadowed per pixel instead (the renderer's shadow map), and the SH
//! transfer keeps the rest of the sky, which is smooth.
//!
//! [`split`] finds it on a box-filtered copy [`SEARCH_HEIGHT`] rows high (0.35° a texel, the
//! power of a sun smaller than a texel kept in the texel): the brightest texel; the sky's level
//! around it (the per-channel median of the ring [`CAP_DEG`]–2·[`CAP_DEG`] from it); the sun the
//! texels within [`CAP_DEG`] brighter than [`THRESHOLD`] × that level, each counted by what it
//! holds above the level; not a sun where the ring holds as much past the threshold (a bright
//! region the cap cuts through). The split keeps every texel's sum: the sun's excess plus the rest is
//! the map.

use glam::DVec3;

use crate::environment::{Environment, Rgb, row_solid_angle, texel_direction};

/// The height of the copy the sun is looked for in.
pub const SEARCH_HEIGHT: u32 = 512;
/// The largest angular radius of a sun, in degrees: a brighter region wider than this is sky
/// (a window, a bright cloud), which the SH transfer carries.
pub const CAP_DEG: f64 = 8.0;
/// A texel is the sun's where its luminance is past this multiple of the surrounding sky's.
pub const THRESHOLD: f64 = 8.0;
/// A sun is split off only where it holds at least this share of the map's power (its
/// irradiance at normal incidence over the map's `∫ Y dω`): below it, the shadow it casts is
/// faint and the split would add a shadow pass for little. At 2 % more is split (Blender's sunset,
/// the built-in sky's soft sun) and `lambert` gained 0.3–2.6 dB against Cycles, but each split sun
/// costs a lookup per fragment: the built-in sky's frame went from 0.9 to 1.7 of the lit baseline
/// (docs/design.md §7).
pub const MIN_SHARE: f64 = 0.05;

/// A map's sun: a directional light of the map's own frame (unrotated).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sun {
    /// The unit direction towards it (the luminance-weighted centroid of its excess).
    pub direction: DVec3,
    /// `∫ (L − L_sky) dω` over its texels, per channel: its irradiance at normal incidence.
    pub power: Rgb,
    /// The angular radius (radians) of a uniform disc of the same spread: `√(2·E[θ²])`.
    pub radius: f64,
    /// Its share of the map's power (luminance).
    pub share: f64,
}

/// The most suns split off one map (a studio's soft boxes, a room's lamps and window): each is
/// shadowed by a shadow map of its own.
pub const MAX_SUNS: usize = 4;

/// A map split into its suns and the rest.
#[derive(Clone, Debug, PartialEq)]
pub struct Split {
    /// The suns, brightest first (at least one, at most [`MAX_SUNS`]).
    pub suns: Vec<Sun>,
    /// The map without them, at most [`SEARCH_HEIGHT`] rows high.
    pub rest: Environment,
}

fn luminance(t: Rgb) -> f64 {
    0.2126 * f64::from(t[0]) + 0.7152 * f64::from(t[1]) + 0.0722 * f64::from(t[2])
}

/// The map's suns and the rest, or `None` where it has none worth a shadow (no compact region
/// [`THRESHOLD`] times brighter than the sky around it that holds [`MIN_SHARE`] of the power):
/// the sun found first is taken out, and the rest searched again, up to [`MAX_SUNS`] times.
pub fn split(env: &Environment) -> Option<Split> {
    let mut rest = env.downsampled(SEARCH_HEIGHT);
    let (w, h) = (rest.width(), rest.height());
    let omega: Vec<f64> = (0..h).map(|j| row_solid_angle(j, h)).collect();
    let total: f64 = rest.texels().iter().enumerate().map(|(k, &t)| luminance(t) * omega[k / w as usize]).sum();
    if total <= 0.0 {
        return None;
    }
    let mut suns = Vec::new();
    while suns.len() < MAX_SUNS {
        let Some((sun, texels)) = one_sun(&rest, &omega, total) else { break };
        suns.push(sun);
        rest = Environment::new(&env.name, w, h, texels).ok()?.0;
    }
    (!suns.is_empty()).then_some(Split { suns, rest })
}

/// The brightest sun of `copy` (texel solid angles `omega` by row) holding [`MIN_SHARE`] of the
/// whole map's power `total`, and the texels without it.
fn one_sun(copy: &Environment, omega: &[f64], total: f64) -> Option<(Sun, Vec<Rgb>)> {
    let (w, h) = (copy.width(), copy.height());
    let texels = copy.texels();
    let peak = (0..texels.len()).max_by(|&a, &b| luminance(texels[a]).total_cmp(&luminance(texels[b])))?;
    let dir = |k: usize| texel_direction(k as u32 % w, k as u32 / w, w, h);
    let centre = dir(peak);
    let (cap, ring) = (CAP_DEG.to_radians().cos(), (2.0 * CAP_DEG).to_radians().cos());
    // The sky's level around the sun: the per-channel median of the ring.
    let mut around: [Vec<f32>; 3] = Default::default();
    let (mut inside, mut outside) = (Vec::new(), Vec::new());
    for (k, texel) in texels.iter().enumerate() {
        let c = dir(k).dot(centre);
        if c >= cap {
            inside.push(k);
        } else if c >= ring {
            outside.push(k);
            for (ch, list) in around.iter_mut().enumerate() {
                list.push(texel[ch]);
            }
        }
    }
    let sky: Rgb = around.map(|mut list| {
        list.sort_by(f32::total_cmp);
        list.get(list.len() / 2).copied().unwrap_or(0.0)
    });
    let level = luminance(sky).max(total / (4.0 * std::f64::consts::PI) * 1e-3);
    let mut rest = copy.texels().to_vec();
    let (mut power, mut weighted, mut sum_y) = ([0.0f64; 3], DVec3::ZERO, 0.0);
    let mut sun_texels = Vec::new();
    for &k in &inside {
        if luminance(texels[k]) <= THRESHOLD * level {
            continue;
        }
        let o = omega[k / w as usize];
        let excess: Rgb = std::array::from_fn(|ch| (texels[k][ch] - sky[ch]).max(0.0));
        for ch in 0..3 {
            power[ch] += f64::from(excess[ch]) * o;
            rest[k][ch] -= excess[ch];
        }
        let y = luminance(excess) * o;
        weighted += dir(k) * y;
        sum_y += y;
        sun_texels.push((k, y));
    }
    let share = luminance(power.map(|p| p as f32)) / total;
    // Compact: the ring holds less past the threshold than the cap (a bright region the cap cuts
    // through is sky). A sun seen through foliage keeps a bright ring (Blender's forest: 0.56 of
    // its sun), and is split all the same: its shadow is sharper than the SH transfer draws it.
    let spill: f64 = outside
        .iter()
        .filter(|&&k| luminance(texels[k]) > THRESHOLD * level)
        .map(|&k| (luminance(texels[k]) - luminance(sky)) * omega[k / w as usize])
        .sum();
    if sum_y <= 0.0 || share < MIN_SHARE || spill > sum_y {
        return None;
    }
    let direction = weighted.normalize();
    let spread: f64 =
        sun_texels.iter().map(|&(k, y)| y * dir(k).dot(direction).clamp(-1.0, 1.0).acos().powi(2)).sum::<f64>() / sum_y;
    let sun = Sun { direction, power: power.map(|p| p as f32), radius: (2.0 * spread).sqrt(), share };
    Some((sun, rest))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sky of radiance `sky` with a disc of radius `radius` around `towards` at `sun` more.
    fn sky_with_disc(sky: f32, sun: f32, towards: DVec3, radius: f64) -> Environment {
        Environment::from_fn("disc", 1024, |d| {
            let r = if d.dot(towards) >= radius.cos() { sky + sun } else { sky };
            [r, r * 0.9, r * 0.8]
        })
    }

    #[test]
    fn a_disc_sun_is_found_with_its_direction_power_and_size() {
        let towards = DVec3::new(0.3, 0.6, -0.5).normalize();
        let radius = 1.5f64.to_radians();
        let (sky, bright) = (0.5f32, 4000.0f32);
        let env = sky_with_disc(sky, bright, towards, radius);
        let split = split(&env).expect("a sun");
        assert_eq!(split.suns.len(), 1, "one disc, one sun: {:?}", split.suns);
        let sun = split.suns[0];
        // The disc's excess power: 2π(1 − cos r) × 4000, per channel scaled as the texels are.
        let expected = std::f64::consts::TAU * (1.0 - radius.cos()) * f64::from(bright);
        let angle = sun.direction.dot(towards).clamp(-1.0, 1.0).acos().to_degrees();
        // The search copy's texels are 0.35° wide: the centroid is within a tenth of one.
        assert!(angle < 0.05, "direction off by {angle}°");
        for (ch, scale) in [1.0, 0.9, 0.8].into_iter().enumerate() {
            let got = f64::from(sun.power[ch]);
            // The disc's edge on a 1024-row map, box-filtered: within 1 %.
            assert!((got / (expected * scale) - 1.0).abs() < 0.01, "channel {ch}: {got} against {}", expected * scale);
        }
        // The disc's radius back within a search texel (0.35°).
        assert!((sun.radius - radius).abs() < 0.35f64.to_radians(), "radius {}", sun.radius.to_degrees());
        // The rest is the sky: every texel within 1 % of 0.5 (its red channel).
        let worst = split.rest.texels().iter().map(|t| (t[0] - sky).abs()).fold(0.0f32, f32::max);
        assert!(worst < 0.005, "rest off by {worst}");
    }

    #[test]
    fn the_split_keeps_the_maps_power() {
        let env = sky_with_disc(0.2, 900.0, DVec3::new(-0.2, 0.3, 0.9).normalize(), 0.8f64.to_radians());
        let split = split(&env).expect("a sun");
        let rest = split.rest.mean();
        let whole = env.mean();
        for ch in 0..3 {
            let suns: f64 = split.suns.iter().map(|s| f64::from(s.power[ch])).sum();
            let sum = f64::from(rest[ch]) * 4.0 * std::f64::consts::PI + suns;
            let want = f64::from(whole[ch]) * 4.0 * std::f64::consts::PI;
            assert!((sum / want - 1.0).abs() < 1e-4, "channel {ch}: {sum} against {want}");
        }
    }

    #[test]
    fn two_suns_are_both_found_brightest_first() {
        let (a, b) = (DVec3::new(0.6, 0.5, 0.2).normalize(), DVec3::new(-0.4, 0.3, -0.8).normalize());
        let radius = 1f64.to_radians();
        let env = Environment::from_fn("two", 1024, |d| {
            let r = 0.3
                + if d.dot(a) >= radius.cos() { 3000.0 } else { 0.0 }
                + if d.dot(b) >= radius.cos() { 1500.0 } else { 0.0 };
            [r, r, r]
        });
        let split = split(&env).expect("suns");
        assert_eq!(split.suns.len(), 2, "{:?}", split.suns);
        for (sun, towards) in split.suns.iter().zip([a, b]) {
            let angle = sun.direction.dot(towards).clamp(-1.0, 1.0).acos().to_degrees();
            assert!(angle < 0.05, "direction off by {angle}°");
        }
        // Their powers in the ratio of the discs' radiances, within what each disc's edge on the
        // 1024-row grid adds or takes (1 % each, the first test's bound).
        let ratio = f64::from(split.suns[0].power[0] / split.suns[1].power[0]);
        assert!((ratio - 2.0).abs() < 0.04, "power ratio {ratio}");
    }

    #[test]
    fn smooth_or_faint_maps_have_no_sun() {
        // A gradient sky: no compact bright region.
        let smooth = Environment::from_fn("smooth", 256, |d| {
            let r = 1.0 + 0.8 * d.y as f32;
            [r, r, r]
        });
        assert!(split(&smooth).is_none());
        // A disc 8× the sky but holding under 5 % of the power.
        let faint = sky_with_disc(1.0, 20.0, DVec3::Y, 0.5f64.to_radians());
        assert!(split(&faint).is_none());
        // A bright region wider than the cap (a 20° window) is sky, not a sun.
        let window = sky_with_disc(0.1, 50.0, DVec3::X, 20f64.to_radians());
        assert!(split(&window).is_none());
    }
}
