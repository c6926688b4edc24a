//! Generated files committed under `assets/` must match what the generators produce now.

use std::path::Path;

#[test]
fn eta_lut_is_fresh() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets");
    if let Err(why) = ambient_core::lut_files::check_fresh(&dir, ambient_core::lut::LutSpec::default()) {
        panic!("assets/eta_lut.* are stale:\n{why}\nrun `cargo xtask lut` and commit");
    }
}
