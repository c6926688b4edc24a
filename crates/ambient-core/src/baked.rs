//! The bake → renderer contract: what the bake stores for each vertex and the renderer reads. Both
//! sides use this one type — the bake writes it, the cache stores its bytes, the renderer uploads it
//! field by field — so a change of the layout is a compile error on both sides, not a silent
//! reinterpretation of positional floats.

/// The baked data of one vertex (docs/design.md §1, §5, §7). `#[repr(C)]` and plain `f32`s:
/// forty floats, the cache file's record.
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct BakedVertex {
    /// Unoccluded solid-angle fraction `|Π| / 2π`.
    pub v_u: f32,
    /// Cosine-weighted visibility `(1/π) ∫_Π (N·L) dω`.
    pub v_c: f32,
    /// Bent normal (unit, world space).
    pub bent: [f32; 3],
    /// Aperture of the unblocked cone, `cos α = 1 − V_u`.
    pub cos_alpha: f32,
    /// The two-cap specular model's caps (`ambient_core::caps`), each `(axis (unit, world space),
    /// cos aperture)`, fitted at bake time.
    pub caps: [[f32; 4]; 2],
    /// The two-cap model's mix `s ∈ [0, 2]`, which sets the caps' weights
    /// ([`crate::caps::weights`]).
    pub mix: f32,
    /// The blocked light's transfer in the 25 SH functions (bands 0–4) of [`crate::sh`] (world axes):
    /// `B_lm = (1/π) ∫_{H(N)∖Π} (N·ω) Y_lm(ω) dω`, zero where nothing is blocked. Under an
    /// environment with coefficients `L_lm` the blocked irradiance is `π Σ B_lm L_lm`; the PRT
    /// transfer of the unblocked light is `A_l Y_lm(N)/π − B_lm`.
    pub blocked_sh: [f32; crate::sh::COEFFICIENTS],
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Forty tightly packed floats in the order the cache file documents.
    #[test]
    fn layout_is_forty_floats_in_order() {
        use std::mem::offset_of;
        assert_eq!(std::mem::size_of::<BakedVertex>(), 160);
        assert_eq!(
            [
                offset_of!(BakedVertex, v_u),
                offset_of!(BakedVertex, v_c),
                offset_of!(BakedVertex, bent),
                offset_of!(BakedVertex, cos_alpha),
                offset_of!(BakedVertex, caps),
                offset_of!(BakedVertex, mix),
                offset_of!(BakedVertex, blocked_sh)
            ],
            [0, 4, 8, 20, 24, 56, 60]
        );
    }
}
