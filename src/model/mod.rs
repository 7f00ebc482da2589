//! The physical model: vehicle, tires, suspension networks, road and
//! manoeuvres.

pub(crate) mod brake;
pub(crate) mod comfort;
pub(crate) mod elementary;
pub mod maneuver;
pub mod network;
pub mod road;
pub mod suspension;
pub(crate) mod tire;
pub(crate) mod vec4;
pub(crate) mod vehicle;
