//! The physical model: vehicle, tires, suspension networks, road and
//! manoeuvres.

pub mod brake;
pub mod elementary;
pub mod maneuver;
pub mod network;
pub mod road;
pub mod suspension;
pub mod tire;
pub mod vec4;
pub mod vehicle;
