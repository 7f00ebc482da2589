//! Every shader parses and validates with naga (no adapter needed).

use isdlab::engine::gpu::layout::all_shader_sources;

#[test]
fn every_shader_parses_and_validates_with_naga() {
    let sources = all_shader_sources();
    assert!(!sources.is_empty());
    for (name, source) in sources {
        let module = naga::front::wgsl::parse_str(&source)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&source)));
        let mut validator = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        );
        validator
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&source)));
        assert!(
            module.entry_points.iter().any(|e| e.name == "integrate"),
            "{name}: no entry point 'integrate'"
        );
    }
}
