//! Every shader parses and validates with naga (no adapter needed).

use crate::engine::gpu::layout::all_shader_sources;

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

/// Each WGSL file and the Rust files it mirrors.
const TWINS: &[(&str, &[&str])] = &[
    ("kernel.wgsl", &["src/engine/gpu/mod.rs"]),
    (
        "lane.wgsl",
        &["src/engine/lane.rs", "src/engine/gpu/pack.rs"],
    ),
    ("vec4.wgsl", &["src/model/vec4.rs"]),
    ("maneuver.wgsl", &["src/model/maneuver.rs"]),
    ("tire.wgsl", &["src/model/tire.rs"]),
    ("brake.wgsl", &["src/model/brake.rs"]),
    ("road.wgsl", &["src/model/road.rs"]),
    ("dynamics.wgsl", &["src/engine/dynamics.rs"]),
    ("exponential.wgsl", &["src/engine/exponential.rs"]),
    (
        "integrator.wgsl",
        &["src/engine/cpu.rs", "src/engine/batch.rs"],
    ),
    (
        "record.wgsl",
        &["src/engine/gpu/pack.rs", "src/engine/gpu/layout.rs"],
    ),
    ("comfort.wgsl", &["src/engine/comfort.rs"]),
];

/// WGSL functions with no Rust function of the same name, and why.
const GPU_ONLY: &[(&str, &str)] = &[
    (
        "integrate",
        "the entry point: GpuBackend::integrate_wave dispatches it",
    ),
    ("lf", "reads a packed f32 word of the lane buffer"),
    (
        "axle_pair",
        "reads a packed (front, rear) pair as fl, fr, rl, rr",
    ),
    ("load_lane", "reads what pack_lane wrote"),
    (
        "all_finite4",
        "finite by exponent bits (WGSL may assume no NaN)",
    ),
    (
        "all_finite3",
        "finite by exponent bits (WGSL may assume no NaN)",
    ),
    ("atan_f32", "f32 minimax atan (Rust: Cephes atan in f64)"),
    (
        "sin_mf",
        "f32 sine over the Magic Formula's range (Rust: Cephes sin)",
    ),
    (
        "horner9",
        "the f32 series of phi123's small-argument branch",
    ),
    (
        "phi1_series",
        "phi123's series branch, one function per phi",
    ),
    (
        "phi2_series",
        "phi123's series branch, one function per phi",
    ),
    (
        "phi3_series",
        "phi123's series branch, one function per phi",
    ),
    (
        "advance_mechanical",
        "the compensated f32 form of step's explicit stages",
    ),
    ("compensated_add4", "Kahan addition of f32 states"),
    ("compensated_add3", "Kahan addition of f32 states"),
    ("load_rates", "record I/O (layout::record)"),
    ("store_rates", "record I/O (layout::record)"),
    (
        "mechanical",
        "the mechanical part of a state, as record I/O needs it",
    ),
    ("load_state", "record I/O (layout::record)"),
    ("store_state", "record I/O (layout::record)"),
    (
        "record_trace",
        "trace rows (read back by GpuBackend::read_traces)",
    ),
];

fn wgsl_functions(text: &str) -> Vec<String> {
    text.lines()
        .filter_map(|l| l.strip_prefix("fn "))
        .map(|rest| {
            rest.chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect()
        })
        .collect()
}

fn has_rust_fn(text: &str, name: &str) -> bool {
    text.match_indices(&format!("fn {name}")).any(|(i, m)| {
        let next = text[i + m.len()..].chars().next();
        matches!(next, Some('(') | Some('<'))
    })
}

#[test]
fn every_wgsl_function_has_a_rust_twin_of_the_same_name() {
    use crate::engine::gpu::layout::SHADER_FILES;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut on_disk: Vec<String> = std::fs::read_dir(root.join("shaders"))
        .expect("shaders/")
        .map(|e| e.expect("entry").file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".wgsl"))
        .collect();
    on_disk.sort();
    let mut joined: Vec<String> = SHADER_FILES.iter().map(|(n, _)| n.to_string()).collect();
    joined.sort();
    assert_eq!(
        on_disk, joined,
        "every file of shaders/ is joined into the kernel"
    );
    let mut twins: Vec<String> = TWINS.iter().map(|(n, _)| n.to_string()).collect();
    twins.sort();
    assert_eq!(on_disk, twins, "every file of shaders/ names its Rust twin");

    let mut missing = Vec::new();
    let mut gpu_only_seen = Vec::new();
    for (file, rust) in TWINS {
        let wgsl = std::fs::read_to_string(root.join("shaders").join(file)).expect("wgsl");
        let rust_text: String = rust
            .iter()
            .map(|r| std::fs::read_to_string(root.join(r)).unwrap_or_else(|e| panic!("{r}: {e}")))
            .collect();
        for f in wgsl_functions(&wgsl) {
            if GPU_ONLY.iter().any(|(g, _)| *g == f) {
                gpu_only_seen.push(f);
            } else if !has_rust_fn(&rust_text, &f) {
                missing.push(format!("{file}: fn {f} has no twin in {}", rust.join(", ")));
            }
        }
    }
    assert!(missing.is_empty(), "{}", missing.join("\n"));
    let stale: Vec<&str> = GPU_ONLY
        .iter()
        .map(|(g, _)| *g)
        .filter(|g| !gpu_only_seen.iter().any(|s| s == g))
        .collect();
    assert!(
        stale.is_empty(),
        "GPU-only entries no shader defines: {stale:?}"
    );
}
