//! Everything the host and the WGSL kernel must agree on, written once
//! here and emitted into the shader as a prelude (`vehicle_shader_source`):
//!
//! * the model-constants uniform (`ModelUniform`) and the per-submission
//!   uniform (`ChunkUniform`): Rust structs whose WGSL declarations are
//!   generated from the same field list, their layout checked at compile
//!   time;
//! * word offsets into the per-lane buffer (`lane`, `net`) and the
//!   per-lane record (`record`);
//! * state indices, manoeuvre codes, divergence limits, gravity;
//! * the network code of one network order (`network_wgsl`): the
//!   kernel is specialised per order, so every network loop is straight-line
//!   code over `vec4` registers (one component per corner) with no array
//!   indexed at run time.

use crate::engine::comfort::{RUN_WORDS, SEAT_COEFFICIENTS, SEAT_WORDS};
use crate::engine::metrics::{PEAK_METRIC_COUNT, SUM_METRIC_COUNT};
use crate::engine::state::{NET_MAX, N_DERIV, N_STATE};

/// WGSL name and alignment of a uniform field's Rust type.
pub(crate) trait WgslType {
    const NAME: &'static str;
    const ALIGN: usize;
}

impl WgslType for f32 {
    const NAME: &'static str = "f32";
    const ALIGN: usize = 4;
}

impl WgslType for u32 {
    const NAME: &'static str = "u32";
    const ALIGN: usize = 4;
}

/// A `vec4<f32>`: here always the four corners fl, fr, rl, rr.
pub(crate) type Vec4 = [f32; 4];

impl WgslType for Vec4 {
    const NAME: &'static str = "vec4<f32>";
    const ALIGN: usize = 16;
}

/// The seat filters' coefficients, four to a `vec4<f32>`.
pub(crate) type SeatCoefficients = [Vec4; SEAT_COEFFICIENTS / 4];

const _: () = assert!(SEAT_COEFFICIENTS.is_multiple_of(4) && SEAT_COEFFICIENTS / 4 == 91);

impl WgslType for SeatCoefficients {
    const NAME: &'static str = "array<vec4<f32>, 91>";
    const ALIGN: usize = 16;
}

/// Declares a `#[repr(C)]` struct and generates its WGSL twin from the same
/// field list; offsets and size are checked against WGSL's layout rules at
/// compile time.
macro_rules! wgsl_struct {
    ($(#[doc = $sdoc:literal])* $svis:vis struct $name:ident { $($(#[doc = $doc:literal])* pub $field:ident : $ty:ty,)* }) => {
        $(#[doc = $sdoc])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
        $svis struct $name {
            $($(#[doc = $doc])* pub $field: $ty,)*
        }

        impl Default for $name {
            /// Every field zero.
            fn default() -> $name {
                bytemuck::Zeroable::zeroed()
            }
        }

        impl $name {
            /// The WGSL declaration of this struct.
            pub(crate) fn wgsl() -> String {
                let mut s = format!("struct {} {{\n", stringify!($name));
                $(s.push_str(&format!("    {}: {},\n", stringify!($field), <$ty as WgslType>::NAME));)*
                s.push_str("}\n");
                s
            }
        }

        const _: () = {
            $(assert!(std::mem::offset_of!($name, $field) % <$ty as WgslType>::ALIGN == 0);)*
            assert!(std::mem::size_of::<$name>() % 16 == 0);
        };
    };
}

wgsl_struct! {
    /// Model constants shared by every lane of a batch (uniform buffer).
    /// Per-corner quantities are `vec4` (fl, fr, rl, rr); units as in
    /// [`crate::model::vehicle::VehicleParams`] and
    /// `crate::model::tire::TireParams`.
    pub(crate) struct ModelUniform {
        /// Corner x forward of the CG, m.
        pub corner_x: Vec4,
        /// Corner y left of the CG, m.
        pub corner_y: Vec4,
        /// Static tire loads, N.
        pub static_load: Vec4,
        /// Full brake torque per wheel, N·m.
        pub brake_torque: Vec4,
        /// Geometric load transfer per corner, N per m/s² of a_x, a_y.
        pub load_transfer_x: Vec4,
        pub load_transfer_y: Vec4,
        /// Step, s.
        pub dt: f32,
        pub total_mass: f32,
        /// Reciprocals of constants the kernel divides by (a product is
        /// several times cheaper than a division).
        pub inv_total_mass: f32,
        pub inv_yaw_inertia: f32,
        pub inv_wheel_inertia: f32,
        pub inv_brake_spin_threshold: f32,
        pub sprung_mass: f32,
        pub h1: f32,
        pub h2: f32,
        pub h3: f32,
        pub yaw_inertia: f32,
        pub wheel_inertia: f32,
        pub wheel_radius: f32,
        pub tire_stiffness: f32,
        /// Anti-roll bar rates k_1/w_f², k_2/w_r², N/m.
        pub bar_rate_front: f32,
        pub bar_rate_rear: f32,
        pub brake_spin_threshold: f32,
        pub fx_b: f32,
        pub fx_c: f32,
        pub fx_e: f32,
        pub fx_mu: f32,
        pub fy_b: f32,
        pub fy_c: f32,
        pub fy_e: f32,
        pub fy_mu: f32,
        pub mz_b: f32,
        pub mz_c: f32,
        pub mz_e: f32,
        pub mz_mu: f32,
        pub tire_low_speed: f32,
        /// One of the `MANEUVER_*` codes.
        pub maneuver: u32,
        pub maneuver_start: f32,
        /// rad
        pub steer: f32,
        pub steer_ramp: f32,
        /// rad/s
        pub steer_rate: f32,
        pub fishhook_hold1: f32,
        pub fishhook_hold2: f32,
        pub brake_ramp: f32,
        /// Road sample spacing, m, and its reciprocal.
        pub road_spacing: f32,
        pub inv_road_spacing: f32,
        /// The number 1.0, read at run time: multiplying by it keeps a
        /// reassociating shader compiler from folding compensated sums away.
        pub one: f32,
        /// 1 when the geometric load transfer is on (uniform branch).
        pub geometric_transfer: u32,
        /// 1 on the time frame: the wheels read the road at
        /// road_start + road_speed·t (m), not at the travelled distance.
        pub road_time_frame: u32,
        pub road_start: f32,
        pub road_speed: f32,
        pub pad0: f32,
        pub pad1: f32,
        pub pad2: f32,
        /// The comfort metrics' seat point, m from the CG (x, y, z), and the
        /// running RMS's shape (w: 256 × samples per block + blocks).
        pub seat: Vec4,
        /// The seat filters' coefficients
        /// ([`crate::engine::comfort::SeatWeightings::kernel_coefficients`]).
        pub comfort: SeatCoefficients,
    }
}

wgsl_struct! {
    /// What one submission does (uniform buffer).
    pub(crate) struct ChunkUniform {
        /// First step (sample index) of this submission.
        pub first_step: u32,
        /// Steps in this submission.
        pub n_steps: u32,
        /// Steps of the whole run (samples are 0..=total_steps).
        pub total_steps: u32,
        pub lane_count: u32,
        /// Trace every this many steps (0: no lane is traced).
        pub trace_every: u32,
        pub trace_rows: u32,
        /// Lanes per row of the 2-D dispatch grid.
        pub lanes_per_row: u32,
        /// First sample inside the metrics' window.
        pub metrics_first_sample: u32,
    }
}

/// Declares a module of word offsets and, from the same list, their WGSL
/// names (`prefix` + name) for the prelude.
macro_rules! word_layout {
    ($(#[doc = $mdoc:literal])* $mvis:vis mod $m:ident ($prefix:literal) {
        $($(#[doc = $doc:literal])* $cvis:vis const $name:ident = $value:expr;)*
    }) => {
        $(#[doc = $mdoc])*
        $mvis mod $m {
            #[allow(unused_imports)]
            use super::*;
            $($(#[doc = $doc])* $cvis const $name: usize = $value;)*
            /// Every offset with its WGSL name.
            pub(crate) const WGSL: &[(&str, usize)] = &[$((concat!($prefix, stringify!($name)), $name)),*];
        }
    };
}

word_layout! {
    /// One corner network in the per-lane buffer (f32 words): the ETDRK4
    /// coefficients of [`crate::engine::lane::CornerNetwork`], padded to
    /// [`NET_MAX`] states.
    pub(crate) mod net ("NT_") {
        pub(crate) const INERTANCE = 0;
        pub(crate) const DAMPING = 1;
        pub(crate) const STIFFNESS = 2;
        pub(crate) const ORDER = 3;
        pub(crate) const OUTPUT = 4;
        pub(crate) const EXP_FULL = OUTPUT + NET_MAX;
        pub(crate) const EXP_HALF = EXP_FULL + NET_MAX * NET_MAX;
        pub(crate) const P_HALF_B = EXP_HALF + NET_MAX * NET_MAX;
        pub(crate) const W1_B = P_HALF_B + NET_MAX;
        pub(crate) const W2_B = W1_B + NET_MAX;
        pub(crate) const W4_B = W2_B + NET_MAX;
        pub(crate) const STRIDE = W4_B + NET_MAX;
    }
}

word_layout! {
    /// One lane in the per-lane buffer, as u32 words: integers as such,
    /// floats as their bits. Axle pairs are (front, rear); both corners of
    /// an axle share them.
    pub(crate) mod lane ("L_") {
        /// First row of the lane's road in the road texture (u32).
        pub(crate) const ROAD_OFFSET = 0;
        /// Stations of the road (u32).
        pub(crate) const ROAD_LEN = 1;
        /// Trace slot (u32; [`NO_TRACE`] for none).
        pub(crate) const TRACE_SLOT = 2;
        /// Network order the lane was packed for (u32).
        pub(crate) const ORDER = 3;
        /// M⁻¹ of the body coupling, row-major 3×3.
        pub(crate) const MASS_INVERSE = 4;
        /// Axle pairs of the body coupling.
        pub(crate) const STRUT_SHARE = MASS_INVERSE + 9;
        pub(crate) const TIRE_SHARE = STRUT_SHARE + 2;
        pub(crate) const WHEEL_MASS_INVERSE = TIRE_SHARE + 2;
        /// Front network, then rear network.
        pub(crate) const NETS = WHEEL_MASS_INVERSE + 2;
        pub(crate) const STRIDE = NETS + 2 * net::STRIDE;
    }
}

/// The trace slot of an untraced lane.
pub(crate) const NO_TRACE: u32 = u32::MAX;

word_layout! {
    /// One lane's mutable record (f32 words), kept on the GPU between
    /// submissions.
    pub(crate) mod record ("R_") {
        /// The state vector (layout of [`crate::engine::state`]).
        pub(crate) const X = 0;
        /// Compensation (lost low-order part) of each explicitly integrated
        /// state (mechanical and wheel spin): f32 states advance by a
        /// compensated sum, so slowly varying large states (distance, speed,
        /// wheel spin) do not drift by rounding over thousands of steps.
        pub(crate) const COMP_X = N_STATE;
        /// Kahan sums of squares of the RMS metrics, then of fourth
        /// powers of the doses, in
        /// [`crate::engine::metrics::METRIC_NAMES`] order.
        pub(crate) const SUMS = COMP_X + N_DERIV;
        /// Their compensations.
        pub(crate) const COMPS = SUMS + SUM_METRIC_COUNT;
        /// The peak metrics, in their order.
        pub(crate) const PEAKS = COMPS + SUM_METRIC_COUNT;
        /// 1.0 once the lane has diverged.
        pub(crate) const DIVERGED = PEAKS + PEAK_METRIC_COUNT;
        /// Step at which it diverged (an integer-valued f32).
        pub(crate) const DIVERGED_STEP = DIVERGED + 1;
        /// Samples accumulated (an integer-valued f32): the kernel counts the
        /// steps it really ran, so a driver that cuts a loop short is caught.
        pub(crate) const SAMPLES = DIVERGED_STEP + 1;
        /// The seat's weighting filters: their states, then the last
        /// sample of each axis ([`crate::engine::comfort::SEAT_WORDS`]).
        pub(crate) const SEAT = SAMPLES + 1;
        /// The running RMS of a_wz: the block's and the window's sums of
        /// squares, then the ring of block sums
        /// ([`crate::engine::comfort::RUN_WORDS`]).
        pub(crate) const RUN = SEAT + SEAT_WORDS;
        pub(crate) const STRIDE = RUN + RUN_WORDS;
    }
}

/// What a binding of the kernel holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum BindingKind {
    /// A uniform buffer of the named struct.
    Uniform(&'static str),
    /// A read-only storage buffer of the named element type.
    ReadOnly(&'static str),
    /// A read-write storage buffer of the named element type.
    ReadWrite(&'static str),
    /// An unfilterable 2-D f32 texture.
    Texture,
}

/// One resource of the kernel: its WGSL name, binding number and kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Binding {
    pub name: &'static str,
    pub number: u32,
    pub kind: BindingKind,
}

impl Binding {
    /// The WGSL declaration (group 0).
    pub(crate) fn wgsl(&self) -> String {
        let (space, ty) = match self.kind {
            BindingKind::Uniform(t) => ("<uniform>".to_string(), t.to_string()),
            BindingKind::ReadOnly(t) => ("<storage, read>".into(), format!("array<{t}>")),
            BindingKind::ReadWrite(t) => ("<storage, read_write>".into(), format!("array<{t}>")),
            BindingKind::Texture => (String::new(), "texture_2d<f32>".into()),
        };
        format!(
            "@group(0) @binding({}) var{space} {}: {ty};\n",
            self.number, self.name
        )
    }

    /// The bind-group layout entry (compute stage).
    pub(crate) fn layout_entry(&self) -> wgpu::BindGroupLayoutEntry {
        let buffer = |ty| wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        };
        let storage = |read_only| buffer(wgpu::BufferBindingType::Storage { read_only });
        wgpu::BindGroupLayoutEntry {
            binding: self.number,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: match self.kind {
                BindingKind::Uniform(_) => buffer(wgpu::BufferBindingType::Uniform),
                BindingKind::ReadOnly(_) => storage(true),
                BindingKind::ReadWrite(_) => storage(false),
                BindingKind::Texture => wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
            },
            count: None,
        }
    }
}

/// Declares the binding numbers ([`binding`]) and [`BINDINGS`] from one list.
macro_rules! bindings {
    ($($(#[doc = $doc:literal])* $konst:ident = $number:literal: $name:literal $kind:expr;)*) => {
        /// Binding numbers of the kernel's resources (group 0).
        pub(crate) mod binding {
            $($(#[doc = $doc])* pub const $konst: u32 = $number;)*
        }

        /// Every resource of the kernel, in binding order.
        pub(crate) const BINDINGS: &[Binding] = &[$(Binding { name: $name, number: $number, kind: $kind }),*];
    };
}

bindings! {
    /// What this submission does.
    CHUNK = 0: "chunk" BindingKind::Uniform("ChunkUniform");
    /// The model constants of the batch.
    MODEL = 1: "model" BindingKind::Uniform("ModelUniform");
    /// Each lane's words (`lane`).
    LANES = 2: "lanes" BindingKind::ReadOnly("u32");
    /// Road samples, one texel per station along the path with both tracks:
    /// (left, right, next left − left, next right − right); a road of N
    /// stations fills rows lane_road_offset … of `ROAD_TEXTURE_WIDTH`
    /// texels. The two wheels of an axle stand at the same station, so one
    /// fetch serves both. A texture, not a storage buffer: a storage load
    /// whose address differs per lane costs a bounds-checked scalar load
    /// per lane and component on lavapipe, a texel fetch one vector gather.
    ROAD = 3: "road" BindingKind::Texture;
    /// Each lane's record (`record`).
    RECORDS = 4: "records" BindingKind::ReadWrite("f32");
    /// Traced lanes' state rows.
    TRACE = 5: "trace" BindingKind::ReadWrite("f32");
}

/// The bind-group layout of [`BINDINGS`].
pub(crate) fn bind_group_layout_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    BINDINGS.iter().map(Binding::layout_entry).collect()
}

/// Workgroup size of the integration kernel on a hardware GPU (two warps,
/// one wavefront).
pub(crate) const WORKGROUP_SIZE_GPU: u32 = 64;

/// Workgroup size on a CPU adapter (lavapipe): two of its 8-wide SIMD
/// batches. A CPU adapter hands whole workgroups to its threads, so small
/// workgroups balance small batches (an NSGA-II generation of 200 lanes is
/// 13 workgroups of 16, not 4 of 64, on 2 threads).
pub(crate) const WORKGROUP_SIZE_CPU: u32 = 16;

/// Stations per row of the road texture (a power of two; WebGPU
/// guarantees 2-D textures of 8192).
pub(crate) const ROAD_TEXTURE_WIDTH: u32 = 4096;

/// Code of a manoeuvre kind in the shader: its index in
/// [`crate::model::maneuver::ManeuverKind::ALL`].
pub(crate) fn maneuver_code(kind: crate::model::maneuver::ManeuverKind) -> u32 {
    crate::model::maneuver::ManeuverKind::ALL
        .iter()
        .position(|k| *k == kind)
        .unwrap_or(0) as u32
}

/// WGSL constant declarations shared by every pipeline.
pub(crate) fn wgsl_prelude() -> String {
    use crate::engine::state as st;
    let mut s = String::from("// Generated by the host from src/engine/gpu/layout.rs.\n");
    let mut c = |name: &str, v: usize| s.push_str(&format!("const {name}: u32 = {v}u;\n"));
    c("N_STATE", N_STATE);
    c("N_DERIV", N_DERIV);
    c("NET_MAX", NET_MAX);
    c("S_NET", st::NET);
    c("ROAD_TEXTURE_WIDTH", ROAD_TEXTURE_WIDTH as usize);
    for (name, v) in net::WGSL.iter().chain(lane::WGSL).chain(record::WGSL) {
        c(name, *v);
    }
    s.push_str(&format!("const NO_TRACE: u32 = {NO_TRACE}u;\n"));
    for kind in crate::model::maneuver::ManeuverKind::ALL {
        s.push_str(&format!(
            "const MANEUVER_{}: u32 = {}u;\n",
            kind.name().to_uppercase().replace('-', "_"),
            maneuver_code(kind)
        ));
    }
    let f = |v: f64| format!("{v:?}");
    s.push_str(&format!(
        "const GRAVITY: f32 = {};\nconst SECANT_KAPPA_MIN: f32 = {};\n",
        f(crate::model::vehicle::GRAVITY),
        f(crate::model::tire::SECANT_KAPPA_MIN)
    ));
    {
        use crate::engine::batch::divergence as d;
        s.push_str(&format!(
            "const DIVERGED_ANGLE: f32 = {};\nconst DIVERGED_HEIGHT: f32 = {};\nconst DIVERGED_SPEED: f32 = {};\n",
            f(d::ANGLE_RAD),
            f(d::HEIGHT_M),
            f(d::SPEED_MPS)
        ));
    }
    s.push_str(&ModelUniform::wgsl());
    s.push_str(&ChunkUniform::wgsl());
    for b in BINDINGS {
        s.push_str(&b.wgsl());
    }
    s
}

// The layouts must not overlap: checked when compiling.
const _: () = assert!(net::STRIDE == 4 + 5 * NET_MAX + 2 * NET_MAX * NET_MAX);
const _: () = assert!(lane::STRIDE == lane::NETS + 2 * net::STRIDE);
const _: () = assert!(
    record::STRIDE
        == N_STATE
            + N_DERIV
            + 2 * SUM_METRIC_COUNT
            + PEAK_METRIC_COUNT
            + 3
            + SEAT_WORDS
            + RUN_WORDS
);

/// The network code of one order `n` (0 ≤ n ≤ [`NET_MAX`]): the state
/// struct (one `vec4` per internal state, one component per corner), the
/// per-lane coefficients and the three network functions of
/// [`crate::engine::lane::CornerNetwork`] (`force`, `stage`, `advance`),
/// written out as straight-line code.
pub(crate) fn network_wgsl(n: usize) -> String {
    assert!(n <= NET_MAX, "network order {n} > {NET_MAX}");
    let mut s = format!(
        "// Network code for order {n} (generated by src/engine/gpu/layout.rs).\nconst NET_ORDER: u32 = {n}u;\n"
    );
    // State.
    s.push_str("struct NetState {\n");
    if n == 0 {
        s.push_str("    unused: f32,\n");
    }
    for j in 0..n {
        s.push_str(&format!("    x{j}: vec4<f32>,\n"));
    }
    s.push_str("}\n");
    // Coefficients, one vec4 (fl, fr, rl, rr) each.
    let mut fields: Vec<(String, usize)> = vec![
        ("inertance".into(), net::INERTANCE),
        ("damping".into(), net::DAMPING),
        ("stiffness".into(), net::STIFFNESS),
    ];
    for r in 0..n {
        fields.push((format!("output{r}"), net::OUTPUT + r));
        fields.push((format!("p_half_b{r}"), net::P_HALF_B + r));
        fields.push((format!("w1_b{r}"), net::W1_B + r));
        fields.push((format!("w2_b{r}"), net::W2_B + r));
        fields.push((format!("w4_b{r}"), net::W4_B + r));
        for c in 0..n {
            fields.push((format!("exp_full{r}{c}"), net::EXP_FULL + r * NET_MAX + c));
            fields.push((format!("exp_half{r}{c}"), net::EXP_HALF + r * NET_MAX + c));
        }
    }
    s.push_str("struct NetCoefficients {\n");
    for (name, _) in &fields {
        s.push_str(&format!("    {name}: vec4<f32>,\n"));
    }
    s.push_str("}\n");
    s.push_str("var<private> net: NetCoefficients;\n\n");
    // Loader: front block, then rear block of the lane.
    s.push_str("// Reads this lane's network coefficients (front pair fl, fr; rear pair rl, rr).\nfn load_network(lb: u32) {\n");
    for (name, off) in &fields {
        s.push_str(&format!(
            "    net.{name} = axle_pair(lb + L_NETS + {off}u, NT_STRIDE);\n"
        ));
    }
    s.push_str("}\n\n");
    let zero = "NetState(0.0)";
    // force
    s.push_str("// d·Δv + k0·Δx + cᵀx per corner.\nfn network_force(x: NetState, strut_velocity: vec4<f32>, strut_displacement: vec4<f32>) -> vec4<f32> {\n    return net.damping * strut_velocity + net.stiffness * strut_displacement");
    for j in 0..n {
        s.push_str(&format!(" + net.output{j} * x.x{j}"));
    }
    s.push_str(";\n}\n\n");
    // stage and advance: one matrix-vector product per internal state r,
    // `first(r)` plus Σ_c matrix[r][c] · arg.x_c.
    let products = |first: &dyn Fn(usize) -> String, matrix: &str, arg: &str| -> String {
        if n == 0 {
            return format!("    return {zero};\n}}\n\n");
        }
        let mut body = String::from("    return NetState(\n");
        for r in 0..n {
            body.push_str(&format!("        {}", first(r)));
            for c in 0..n {
                body.push_str(&format!(" + net.{matrix}{r}{c} * {arg}.x{c}"));
            }
            body.push_str(",\n");
        }
        body.push_str("    );\n}\n\n");
        body
    };
    s.push_str("// e^{A h/2} base + (h/2) φ1(A h/2) b · input\nfn network_stage(base: NetState, input: vec4<f32>) -> NetState {\n");
    s.push_str(&products(
        &|r| format!("net.p_half_b{r} * input"),
        "exp_half",
        "base",
    ));
    s.push_str("// e^{A h} x + h [w1 b v1 + w2 b (v2 + v3) + w4 b v4]\nfn network_advance(x: NetState, v1: vec4<f32>, v23: vec4<f32>, v4: vec4<f32>) -> NetState {\n");
    s.push_str(&products(
        &|r| format!("net.w1_b{r} * v1 + net.w2_b{r} * v23 + net.w4_b{r} * v4"),
        "exp_full",
        "x",
    ));
    // Finite check.
    s.push_str("fn network_is_finite(x: NetState) -> bool {\n    return true");
    for j in 0..n {
        s.push_str(&format!(" && all_finite4(x.x{j})"));
    }
    s.push_str(";\n}\n\n");
    // State I/O in the State layout: corner i, state j at S_NET + i·NET_MAX + j.
    s.push_str("fn load_network_state(rb: u32) -> NetState {\n");
    if n == 0 {
        s.push_str(&format!("    return {zero};\n}}\n\n"));
    } else {
        s.push_str("    let o = rb + R_X + S_NET;\n    return NetState(\n");
        for j in 0..n {
            s.push_str(&format!("        vec4<f32>(records[o + {j}u], records[o + NET_MAX + {j}u], records[o + 2u * NET_MAX + {j}u], records[o + 3u * NET_MAX + {j}u]),\n"));
        }
        s.push_str("    );\n}\n\n");
    }
    // Stores into `records` (at a lane's record) and into `trace` (at a
    // trace row): the same words, two buffers.
    for (name, buffer, base) in [
        (
            "store_network_state(rb: u32, x: NetState)",
            "records",
            "rb + R_X + S_NET",
        ),
        (
            "trace_network_state(base: u32, x: NetState)",
            "trace",
            "base + S_NET",
        ),
    ] {
        s.push_str(&format!("fn {name} {{\n"));
        if n > 0 {
            s.push_str(&format!("    let o = {base};\n"));
        }
        for j in 0..n {
            for (i, comp) in ["x", "y", "z", "w"].iter().enumerate() {
                s.push_str(&format!(
                    "    {buffer}[o + {i}u * NET_MAX + {j}u] = x.x{j}.{comp};\n"
                ));
            }
        }
        s.push_str("}\n\n");
    }
    s
}

/// What a pipeline is specialised for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) struct Variant {
    /// Network order (internal states per corner), 0 ≤ order ≤ [`NET_MAX`].
    pub order: usize,
    /// Whether the kernel records state histories. Untraced pipelines
    /// carry no trace code at all: a store the lanes skip still costs a
    /// masked store per lane on a CPU adapter.
    pub traced: bool,
    /// Invocations per workgroup.
    pub workgroup_size: u32,
}

/// Declares [`SHADER_FILES`]: each file of `shaders/` with its text.
macro_rules! shader_files {
    ($($name:literal),* $(,)?) => {
        /// The kernel's WGSL files by subject, each with the Rust file(s)
        /// it mirrors named at its top, joined after the prelude.
        pub(crate) const SHADER_FILES: &[(&str, &str)] = &[
            $(($name, include_str!(concat!("../../../shaders/", $name)))),*
        ];
    };
}

shader_files![
    "kernel.wgsl",
    "lane.wgsl",
    "vec4.wgsl",
    "maneuver.wgsl",
    "tire.wgsl",
    "brake.wgsl",
    "road.wgsl",
    "dynamics.wgsl",
    "exponential.wgsl",
    "integrator.wgsl",
    "record.wgsl",
    "comfort.wgsl",
];

/// The integration shader of a variant: the prelude, the files of
/// [`SHADER_FILES`], the metrics' code and the order's network code.
pub(crate) fn vehicle_shader_source(v: Variant) -> String {
    let mut s = wgsl_prelude();
    s.push_str(&format!(
        "const TRACING: bool = {};\nconst WORKGROUP_SIZE: u32 = {}u;\n",
        v.traced, v.workgroup_size
    ));
    for (name, text) in SHADER_FILES {
        s.push_str(&format!("\n// ---- shaders/{name}\n"));
        s.push_str(text);
    }
    s.push_str(&super::accumulate::metrics_wgsl());
    s.push_str(&super::seat::seat_wgsl());
    s.push_str(&network_wgsl(v.order));
    s
}

/// Every WGSL source the engine compiles, by name.
#[cfg(test)]
pub(crate) fn all_shader_sources() -> Vec<(String, String)> {
    let mut out = Vec::new();
    for order in 0..=NET_MAX {
        for traced in [false, true] {
            for workgroup_size in [WORKGROUP_SIZE_GPU, WORKGROUP_SIZE_CPU] {
                out.push((
                    format!("vehicle.wgsl (network order {order}, traced {traced}, workgroup {workgroup_size})"),
                    vehicle_shader_source(Variant {
                        order,
                        traced,
                        workgroup_size,
                    }),
                ));
            }
        }
    }
    out
}
