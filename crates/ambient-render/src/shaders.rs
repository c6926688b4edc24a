//! The WGSL sources in `shaders/`, composed into modules (WGSL has no `#include`).

/// `shaders/eta_lut.wgsl`: the LUT params struct and sampling functions.
pub const ETA_LUT: &str = include_str!("../../../shaders/eta_lut.wgsl");
/// `shaders/eta_lut_probe.wgsl`: the compute shader of the GPU LUT test.
pub const ETA_LUT_PROBE: &str = include_str!("../../../shaders/eta_lut_probe.wgsl");

/// Concatenate WGSL parts, in order, into one module source.
pub fn compose(parts: &[&str]) -> String {
    parts.join("\n")
}

/// The LUT probe module: [`ETA_LUT`] + [`ETA_LUT_PROBE`].
pub fn eta_lut_probe_source() -> String {
    compose(&[ETA_LUT, ETA_LUT_PROBE])
}

#[cfg(test)]
mod tests {
    use super::*;
    use wgpu::naga;

    fn validate(name: &str, source: &str) -> naga::Module {
        let module =
            naga::front::wgsl::parse_str(source).unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {e:?}"));
        module
    }

    /// Every shader parses and validates with naga; no GPU needed.
    #[test]
    fn shaders_validate() {
        validate("eta_lut.wgsl", ETA_LUT);
        validate("eta_lut.wgsl + eta_lut_probe.wgsl", &eta_lut_probe_source());
    }

    /// The Rust `EtaLutParams` and the WGSL struct have the same size and field offsets.
    #[test]
    fn eta_lut_params_layout_matches_wgsl() {
        let module = validate("eta_lut.wgsl", ETA_LUT);
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).expect("layout");
        let (handle, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some("EtaLutParams"))
            .expect("EtaLutParams in eta_lut.wgsl");
        let naga::TypeInner::Struct { members, span } = &ty.inner else { panic!("not a struct") };
        assert_eq!(*span as usize, std::mem::size_of::<crate::lut_texture::EtaLutParams>());
        assert_eq!(layouter[handle].size as usize, std::mem::size_of::<crate::lut_texture::EtaLutParams>());
        let offsets: Vec<(String, u32)> =
            members.iter().map(|m| (m.name.clone().unwrap_or_default(), m.offset)).collect();
        let expected = crate::lut_texture::EtaLutParams::FIELD_OFFSETS;
        assert_eq!(offsets.len(), expected.len());
        for ((name, off), (ename, eoff)) in offsets.iter().zip(expected) {
            assert_eq!((name.as_str(), *off as usize), (ename, eoff));
        }
    }
}
