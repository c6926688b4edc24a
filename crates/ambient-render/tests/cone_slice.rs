//! The cone table's slice at one exponent (`ConeSlice::texels`, what the renderer samples) against
//! `ambient_core`'s own emulation of the 3D table's trilinear filter (`ConeLut::sample`, exact
//! weights) at every texel centre of the slice: the two agree up to the slice's one extra rounding
//! to f16, at most half an f16 ulp of values in `[0, 1]` (2⁻¹² ≈ 2.4·10⁻⁴).

use ambient_core::lut::Filter;
use ambient_render::default_lut;
use ambient_render::lut_texture::ConeSlice;
use half::f16;

#[test]
fn the_slice_is_the_trilinear_filter_along_n() {
    let lut = default_lut::load_all().expect("the embedded tables load").cone;
    let s = lut.spec;
    let mut worst = 0.0f64;
    // Layer centres, between layers, the ends and beyond the table's range (clamped).
    for n in [0.0f32, 0.5, 1.0, 7.3, 8.0, 32.0, 99.0, 100.0, 512.0, 1024.0, 5000.0] {
        let texels = ConeSlice::texels(&lut.values, s, n);
        assert_eq!(texels.len(), (s.width * s.height) as usize);
        for i in 0..s.height {
            for j in 0..s.width {
                let (d, alpha) = (s.column_d(j), s.row_alpha(i));
                let want = lut.sample(d + alpha, alpha, f64::from(n).min(s.n_max), Filter::Exact);
                let got = f64::from(f16::from_bits(texels[(i * s.width + j) as usize]).to_f32());
                worst = worst.max((got - want).abs());
            }
        }
    }
    eprintln!("worst slice deviation {worst:.2e}");
    assert!(worst <= 2.5e-4, "{worst}");
}
