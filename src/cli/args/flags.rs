//! The run flags that simulate, scan and optimize share ([`RunArgs`]),
//! the model's flags, and the closed sets of names as value enums.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use isdlab::config::Overrides;
use isdlab::model::maneuver::ManeuverKind;

/// The run flags of simulate, scan and optimize: the vehicle's
/// configuration, manoeuvre, road, integration, backend and Monte Carlo
/// set (each overrides the config file's value).
#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// Manoeuvre [default: the config's, step-steer-brake].
    #[arg(long, value_enum)]
    pub maneuver: Option<Maneuver>,
    /// ISO 8608 road class: A..H, or none for a flat road [default: the config's, B].
    #[arg(long, value_enum, ignore_case = true, hide_possible_values = true)]
    pub road_class: Option<RoadClass>,
    /// Road seed (the first realisation's, with --roads) [default: the config's, 1].
    #[arg(long)]
    pub road_seed: Option<u64>,
    /// TOML file overriding any default (vehicle, tire, suspension, maneuver, road, integrator, initial; `isdlab config` prints them all).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Integration step, s.
    #[arg(long)]
    pub dt: Option<f64>,
    /// Duration, s.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Initial speed, m/s.
    #[arg(long, allow_negative_numbers = true)]
    pub speed: Option<f64>,
    /// Backend (every output records the one it used) [default: cpu].
    #[arg(long, value_enum)]
    pub backend: Option<BackendName>,
    /// Road realisations (seeds road-seed … road-seed+R−1, common to every parameter set): mean, sd and 95 % CI of every metric [default: 1].
    #[arg(long)]
    pub roads: Option<usize>,
    /// An uncertain config key and its distribution, e.g. vehicle.sprung_mass=normal:1410:70,
    /// vehicle.h1=uniform:0.45:0.55 or tire.fx.mu=lognormal:0:0.05 (repeatable; needs --roads R ≥ 2).
    #[arg(long)]
    pub perturb: Vec<String>,
    /// Seed of the perturbation draws [default: 1].
    #[arg(long)]
    pub perturb_seed: Option<u64>,
    #[command(flatten)]
    pub model: ModelFlags,
}

impl RunArgs {
    /// `--backend`, cpu where not given.
    pub fn backend(&self) -> BackendName {
        self.backend.unwrap_or(BackendName::Cpu)
    }

    /// Whether any Monte Carlo flag (`--roads`, `--perturb`,
    /// `--perturb-seed`) is given.
    pub fn monte_carlo_given(&self) -> bool {
        self.roads.is_some() || !self.perturb.is_empty() || self.perturb_seed.is_some()
    }
}

/// A backend.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BackendName {
    /// The f64 reference on the CPU cores: the default of every command.
    Cpu,
    /// WGSL compute shaders in f32 on the best adapter.
    Gpu,
    /// The fastest on this machine: a real GPU when present, else the cpu backend (or the software adapter where it measures faster).
    Auto,
}

impl BackendName {
    /// The library's backend.
    pub fn kind(self) -> isdlab::engine::open::BackendKind {
        use isdlab::engine::open::BackendKind;
        match self {
            BackendName::Cpu => BackendKind::Cpu,
            BackendName::Gpu => BackendKind::Gpu,
            BackendName::Auto => BackendKind::Auto,
        }
    }

    /// The backend of the library's.
    pub fn of(kind: isdlab::engine::open::BackendKind) -> BackendName {
        use isdlab::engine::open::BackendKind;
        match kind {
            BackendKind::Cpu => BackendName::Cpu,
            BackendKind::Gpu => BackendName::Gpu,
            BackendKind::Auto => BackendName::Auto,
        }
    }

    /// The name `isdlab::engine::open` takes.
    pub fn name(self) -> &'static str {
        match self {
            BackendName::Cpu => "cpu",
            BackendName::Gpu => "gpu",
            BackendName::Auto => "auto",
        }
    }
}

/// A manoeuvre (docs/model.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Maneuver {
    /// A steer step, then braking: the paper's steering-braking condition.
    StepSteerBrake,
    /// A fishhook steer (one way, then the other), then braking.
    FishhookBrake,
    /// Straight ahead at constant drive.
    Straight,
    /// Straight-line braking to a stop.
    BrakeToStop,
    /// A steer step without braking (steady cornering).
    StepSteer,
}

impl Maneuver {
    /// The library's manoeuvre.
    pub fn kind(self) -> ManeuverKind {
        match self {
            Maneuver::StepSteerBrake => ManeuverKind::StepSteerBrake,
            Maneuver::FishhookBrake => ManeuverKind::FishhookBrake,
            Maneuver::Straight => ManeuverKind::Straight,
            Maneuver::BrakeToStop => ManeuverKind::BrakeToStop,
            Maneuver::StepSteer => ManeuverKind::StepSteer,
        }
    }
}

/// An ISO 8608 road class, or a flat road.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RoadClass {
    #[value(name = "A")]
    A,
    #[value(name = "B")]
    B,
    #[value(name = "C")]
    C,
    #[value(name = "D")]
    D,
    #[value(name = "E")]
    E,
    #[value(name = "F")]
    F,
    #[value(name = "G")]
    G,
    #[value(name = "H")]
    H,
    /// A flat road.
    #[value(name = "none", alias = "flat")]
    None,
}

impl RoadClass {
    /// The library's class; None for a flat road.
    pub fn class(self) -> Option<isdlab::model::road::RoadClass> {
        use isdlab::model::road::RoadClass as C;
        match self {
            RoadClass::A => Some(C::A),
            RoadClass::B => Some(C::B),
            RoadClass::C => Some(C::C),
            RoadClass::D => Some(C::D),
            RoadClass::E => Some(C::E),
            RoadClass::F => Some(C::F),
            RoadClass::G => Some(C::G),
            RoadClass::H => Some(C::H),
            RoadClass::None => None,
        }
    }
}

/// How the wheels read the road.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RoadFrame {
    /// By travelled distance: the rear follows the front, also while braking slows the car.
    Path,
    /// By time at the initial speed: the paper's fixed-speed time signal.
    Time,
}

impl RoadFrame {
    /// The library's frame.
    pub fn frame(self) -> isdlab::model::road::RoadFrame {
        match self {
            RoadFrame::Path => isdlab::model::road::RoadFrame::Path,
            RoadFrame::Time => isdlab::model::road::RoadFrame::Time,
        }
    }
}

/// The objectives and constraints of optimize and scan, by metric name
/// (each replaces the config's `[problem]` list).
#[derive(Args, Debug, Default, Clone)]
pub struct ProblemFlags {
    /// Objectives (minimised), metric names comma separated, e.g. aw_z,roll_acc_rms,pitch_acc_rms [config: problem.objectives; default: body_acc_rms,roll_acc_rms,pitch_acc_rms].
    #[arg(long)]
    pub objectives: Option<String>,
    /// Constraints METRIC OP BOUND, comma separated (OP <, <=, >, >=; BOUND passive, K*passive or a number), e.g. "sws_rms_max<=passive,dtl_rms_max<=passive", or none [config: problem.constraints; default: BA, RA and PA < passive, DTL and SWS <= passive].
    #[arg(long)]
    pub constraints: Option<String>,
}

/// Road, metric and load-transfer knobs of the run flags (each overrides
/// the config file's value).
#[derive(Args, Debug, Default, Clone)]
pub struct ModelFlags {
    /// How the wheels read the road [config: road.frame].
    #[arg(long, value_enum, ignore_case = true)]
    pub road_frame: Option<RoadFrame>,
    /// Length of the road's fade-in ramp, m (0: none) [config: road.fade_in_m].
    #[arg(long, allow_negative_numbers = true)]
    pub fade_in: Option<f64>,
    /// Road roughness G_d(n0), m³, replacing the class's value [config: road.gd_n0].
    #[arg(long, allow_negative_numbers = true)]
    pub gd_n0: Option<f64>,
    /// Start of the metrics' window, s [config: metrics.start_s].
    #[arg(long, allow_negative_numbers = true)]
    pub metrics_start: Option<f64>,
    /// Geometric load transfer through the pitch and roll centres: true or
    /// false (the paper's equations) [config: vehicle.geometric_load_transfer].
    #[arg(long)]
    pub geometric_load_transfer: Option<bool>,
}

impl ModelFlags {
    /// These flags as config overrides.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            road_frame: self.road_frame.map(RoadFrame::frame),
            fade_in: self.fade_in,
            gd_n0: self.gd_n0,
            metrics_start: self.metrics_start,
            geometric_load_transfer: self.geometric_load_transfer,
            ..Overrides::default()
        }
    }
}
