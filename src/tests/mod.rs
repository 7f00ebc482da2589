//! Tests of the library's internals (the command line's are in tests/):
//! the network algebra and enumeration, the road generator, the physics
//! of the CPU reference, determinism, the GPU backend against it and the
//! crosscheck's verdict, NSGA-II, the Liu et al. (2023) study and fronts
//! confirmed on the reference.

mod backends;
mod common;
mod crosscheck;
mod design;
mod determinism;
mod gpu;
mod load_transfer;
mod network;
mod network_enumerate;
mod optimize;
mod physics;
mod plots;
mod reproduce;
mod road;
mod road_knobs;
mod shaders;
