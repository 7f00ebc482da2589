//! Layout of the state vector. The same layout is used by every backend, so
//! a lane's state can be compared index by index.
//!
//! Mechanical states (integrated by classical RK4):
//! `u, v, r` body-frame longitudinal speed (m/s), lateral speed (m/s), yaw
//! rate (rad/s); `s` distance travelled by the CG along the path (m);
//! `z_s, θ, φ` heave (m, up), pitch (rad, nose down), roll (rad, left side
//! up) and their rates; `z_u,i` and `ż_u,i` wheel vertical displacement (m,
//! up) and velocity, all from static equilibrium.
//!
//! Exponentially integrated states: wheel spins `ω_i` (rad/s), and each
//! corner's network internal states (up to [`NET_MAX`] per corner).

/// Maximum number of internal states of one corner's network.
pub const NET_MAX: usize = 6;

pub(crate) const U: usize = 0;
pub(crate) const V: usize = 1;
pub(crate) const R: usize = 2;
pub(crate) const S: usize = 3;
pub(crate) const ZS: usize = 4;
pub(crate) const THETA: usize = 5;
pub(crate) const PHI: usize = 6;
pub(crate) const ZS_DOT: usize = 7;
pub(crate) const THETA_DOT: usize = 8;
pub(crate) const PHI_DOT: usize = 9;
/// First of the four wheel vertical displacements.
pub(crate) const ZU: usize = 10;
/// First of the four wheel vertical velocities.
pub(crate) const ZU_DOT: usize = 14;
/// Number of mechanical states (integrated by RK4).
pub(crate) const N_MECH: usize = 18;
/// First of the four wheel spins.
pub(crate) const OMEGA: usize = 18;
/// Number of states with an explicit derivative (mechanical + wheel spin).
pub(crate) const N_DERIV: usize = 22;
/// First network state; corner i occupies `NET + i*NET_MAX ..`.
pub(crate) const NET: usize = 22;
/// Total state length.
pub(crate) const N_STATE: usize = NET + 4 * NET_MAX;

/// A lane's full state.
pub(crate) type State = [f64; N_STATE];

/// Names and units of the states, in storage order (network states are
/// named `net_<corner>_<j>`; their units depend on the realisation).
pub(crate) fn state_names() -> Vec<String> {
    let mut names: Vec<String> = [
        "u_mps",
        "v_mps",
        "yaw_rate_radps",
        "distance_m",
        "heave_m",
        "pitch_rad",
        "roll_rad",
        "heave_rate_mps",
        "pitch_rate_radps",
        "roll_rate_radps",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for c in crate::model::vehicle::CORNERS {
        names.push(format!("z_u_{c}_m"));
    }
    for c in crate::model::vehicle::CORNERS {
        names.push(format!("z_u_dot_{c}_mps"));
    }
    for c in crate::model::vehicle::CORNERS {
        names.push(format!("omega_{c}_radps"));
    }
    for c in crate::model::vehicle::CORNERS {
        for j in 0..NET_MAX {
            names.push(format!("net_{c}_{j}"));
        }
    }
    names
}
