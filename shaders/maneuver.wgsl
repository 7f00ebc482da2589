// The driver: steering and braking of the manoeuvres, the twin of
// src/model/maneuver.rs.

struct DriverInput {
    steer: f32,
    brake_front: f32,
    brake_rear: f32,
}

fn ramp(t: f32, t0: f32, width: f32) -> f32 {
    if (t < t0) {
        return 0.0;
    }
    if (width <= 0.0 || t >= t0 + width) {
        return 1.0;
    }
    return (t - t0) / width;
}

// t is the same for every lane of a dispatch, so these branches are uniform.
fn steer_angle(t: f32) -> f32 {
    let kind = model.maneuver;
    let amp = model.steer;
    let t0 = model.maneuver_start;
    if (kind == MANEUVER_STEP_STEER_BRAKE || kind == MANEUVER_STEP_STEER) {
        return amp * ramp(t, t0, model.steer_ramp);
    }
    if (kind == MANEUVER_FISHHOOK_BRAKE) {
        let rate = model.steer_rate;
        let a = abs(amp);
        let sgn = sign(amp);
        let t_up = a / rate;
        let t1 = t0 + t_up;
        let t2 = t1 + model.fishhook_hold1;
        let t3 = t2 + 2.0 * t_up;
        let t4 = t3 + model.fishhook_hold2;
        let t5 = t4 + t_up;
        var mag = 0.0;
        if (t < t0) {
            mag = 0.0;
        } else if (t < t1) {
            mag = rate * (t - t0);
        } else if (t < t2) {
            mag = a;
        } else if (t < t3) {
            mag = a - rate * (t - t2);
        } else if (t < t4) {
            mag = -a;
        } else if (t < t5) {
            mag = -a + rate * (t - t4);
        } else {
            mag = 0.0;
        }
        return sgn * mag;
    }
    return 0.0;
}

fn input(t: f32) -> DriverInput {
    let kind = model.maneuver;
    var brake = 0.0;
    if (kind == MANEUVER_STEP_STEER_BRAKE || kind == MANEUVER_FISHHOOK_BRAKE || kind == MANEUVER_BRAKE_TO_STOP) {
        brake = ramp(t, model.maneuver_start, model.brake_ramp);
    }
    return DriverInput(steer_angle(t), brake * model.brake_torque.x, brake * model.brake_torque.z);
}
