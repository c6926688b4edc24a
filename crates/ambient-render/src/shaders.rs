//! The WGSL sources in `shaders/`, composed into modules (WGSL has no `#include`).

/// `shaders/eta_lut.wgsl`: the LUT params struct and sampling functions.
pub const ETA_LUT: &str = include_str!("../../../shaders/eta_lut.wgsl");
/// `shaders/eta_lut_probe.wgsl`: the compute shader of the GPU LUT test.
pub const ETA_LUT_PROBE: &str = include_str!("../../../shaders/eta_lut_probe.wgsl");

/// `shaders/cone_lut.wgsl`: the cone table's params struct and sampling functions.
pub const CONE_LUT: &str = include_str!("../../../shaders/cone_lut.wgsl");
/// `shaders/cone_probe.wgsl`: the compute shader of the GPU cone test.
pub const CONE_PROBE: &str = include_str!("../../../shaders/cone_probe.wgsl");

/// `shaders/models.wgsl`: the reflection models as pure functions.
pub const MODELS: &str = include_str!("../../../shaders/models.wgsl");
/// `shaders/ambient.wgsl`: the scene renderer's bindings and entry points.
pub const AMBIENT: &str = include_str!("../../../shaders/ambient.wgsl");

/// The scene renderer's module: the generated model ids, [`ETA_LUT`], [`CONE_LUT`], [`MODELS`],
/// [`AMBIENT`].
pub fn ambient_source() -> String {
    ambient_source_reading(crate::varyings::ALL)
}

/// [`ambient_source`] with a fragment entry point `fs_main` that reads only the locations `reads`
/// (bit `k`: location `k`; [`crate::varyings::fragment_entry`]).
pub fn ambient_source_reading(reads: u8) -> String {
    compose(&[
        &ambient_core::models::Model::wgsl_constants(),
        ETA_LUT,
        CONE_LUT,
        MODELS,
        AMBIENT,
        &crate::varyings::layout_source(),
        &crate::varyings::fragment_entry(reads),
    ])
}

/// The cone probe module: the model ids, [`ETA_LUT`], [`CONE_LUT`], [`MODELS`], [`CONE_PROBE`].
pub fn cone_probe_source() -> String {
    compose(&[&ambient_core::models::Model::wgsl_constants(), ETA_LUT, CONE_LUT, MODELS, CONE_PROBE])
}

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
        validate("ambient.wgsl", &ambient_source());
        validate("cone_probe.wgsl", &cone_probe_source());
    }

    /// Size and member offsets of a WGSL struct.
    fn wgsl_layout(module: &naga::Module, name: &str) -> (usize, Vec<(String, usize)>) {
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).expect("layout");
        let (handle, ty) =
            module.types.iter().find(|(_, t)| t.name.as_deref() == Some(name)).unwrap_or_else(|| panic!("{name}"));
        let naga::TypeInner::Struct { members, .. } = &ty.inner else { panic!("{name} is not a struct") };
        let members = members.iter().map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize)).collect();
        (layouter[handle].size as usize, members)
    }

    /// The Rust `Globals` and the WGSL struct have the same size and field offsets.
    #[test]
    fn globals_layout_matches_wgsl() {
        let module = validate("ambient.wgsl", &ambient_source());
        let (size, members) = wgsl_layout(&module, "Globals");
        assert_eq!(size, std::mem::size_of::<crate::renderer::Globals>());
        let expected: Vec<(String, usize)> =
            crate::renderer::Globals::FIELD_OFFSETS.iter().map(|(n, o)| ((*n).to_owned(), *o)).collect();
        assert_eq!(members, expected);
    }

    /// The Rust `SurfaceParams` (group 1) and the WGSL struct have the same size and field offsets.
    #[test]
    fn surface_params_layout_matches_wgsl() {
        let module = validate("ambient.wgsl", &ambient_source());
        let (size, members) = wgsl_layout(&module, "SurfaceParams");
        assert_eq!(size, std::mem::size_of::<crate::surfaces::SurfaceParams>());
        let expected: Vec<(String, usize)> =
            crate::surfaces::SurfaceParams::FIELD_OFFSETS.iter().map(|(n, o)| ((*n).to_owned(), *o)).collect();
        assert_eq!(members, expected);
    }

    /// The vertex buffer layout built from `GpuVertex` feeds the shader's `VertexIn` locations with
    /// matching types, and every model id the Rust side knows has a case in the shader's switch.
    #[test]
    fn vertex_layout_and_model_cases_match_wgsl() {
        let module = validate("ambient.wgsl", &ambient_source());
        let ep = module.entry_points.iter().find(|e| e.name == "vs_main").expect("vs_main");
        let mut inputs: Vec<(u32, String)> = Vec::new();
        for arg in &ep.function.arguments {
            let naga::TypeInner::Struct { members, .. } = &module.types[arg.ty].inner else { continue };
            for m in members {
                if let Some(naga::Binding::Location { location, .. }) = m.binding {
                    let width = match module.types[m.ty].inner {
                        naga::TypeInner::Vector { size, .. } => size as u32,
                        naga::TypeInner::Scalar(_) => 1,
                        _ => 0,
                    };
                    // wgpu names a one-component float `Float32`.
                    inputs.push((location, if width == 1 { "Float32".to_owned() } else { format!("Float32x{width}") }));
                }
            }
        }
        inputs.sort();
        let mut attrs: Vec<(u32, String)> = crate::renderer::GpuVertex::ATTRIBUTES
            .iter()
            .map(|a| (a.shader_location, format!("{:?}", a.format)))
            .collect();
        attrs.sort();
        assert_eq!(inputs, attrs);
        for m in ambient_core::models::Model::ALL {
            assert!(MODELS.contains(&format!("case {}:", m.wgsl_name())), "no case for {m} in models.wgsl");
        }
    }

    /// The material has one set of names: WGSL's `Material` has exactly the fields of
    /// `ambient_core::models::Material`, in order (the destructuring below fails to compile when a
    /// Rust field is added, renamed or removed), and the uniform block carries them under the same names.
    #[test]
    fn material_has_one_name_in_rust_and_wgsl() {
        let ambient_core::models::Material { i_a: _, k_a: _, k_d: _, k_s: _, n: _ } =
            ambient_core::models::Material::default();
        let rust = ["i_a", "k_a", "k_d", "k_s", "n"];
        let module = validate("ambient.wgsl", &ambient_source());
        let (_, members) = wgsl_layout(&module, "Material");
        assert_eq!(members.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(), rust);
        let (_, globals) = wgsl_layout(&module, "Globals");
        for name in rust {
            assert!(globals.iter().any(|(n, _)| n == name), "Globals has no {name}");
        }
    }

    /// The Rust `ConeLutParams` and the WGSL struct have the same size and field offsets.
    #[test]
    fn cone_lut_params_layout_matches_wgsl() {
        let module = validate("cone_probe.wgsl", &cone_probe_source());
        let (size, members) = wgsl_layout(&module, "ConeLutParams");
        assert_eq!(size, std::mem::size_of::<crate::lut_texture::ConeLutParams>());
        let expected: Vec<(String, usize)> =
            crate::lut_texture::ConeLutParams::FIELD_OFFSETS.iter().map(|(n, o)| ((*n).to_owned(), *o)).collect();
        assert_eq!(members, expected);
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
