//! Quadrotor: physical parameters, rotor mixer, motor dynamics and the
//! geometric tracking controller on SE(3) (Lee, Leok & McClamroch, 2010).
//!
//! Frames: world ENU (z up), body FLU (x forward, y left, z up, thrust
//! along +z). The rigid-body dynamics belong to the physics engine; the
//! [`QuadSim`] here is a plain integrator for tests and benchmarks.

use nalgebra::{Matrix3, Matrix4, UnitQuaternion, Vector3, Vector4};
use serde::{Deserialize, Serialize};

use super::trajectory::Reference;

pub const GRAVITY: f64 = 9.81;

/// Physical parameters. Defaults: the RotorS "iris" (3DR Iris, as modelled
/// in ETH Zurich's RotorS simulator, `iris.xacro`): 1.5 kg,
/// J = diag(0.0348, 0.0459, 0.0977) kg·m², 0.22 m arms (symmetric X here),
/// 0.128 m propellers, thrust coefficient 8.55e-6 N/(rad/s)², moment
/// constant 0.016 m, rotor speed ≤ 838 rad/s, motor time constants 0.0125 s
/// (spin-up) and 0.025 s (spin-down).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QuadParams {
    /// kg
    pub mass: f64,
    /// Principal moments of inertia about body x, y, z, kg·m².
    pub inertia: [f64; 3],
    /// Centre to rotor axis, m.
    pub arm_length: f64,
    /// Propeller radius, m.
    pub prop_radius: f64,
    /// Thrust per rotor = k_thrust · ω², N/(rad/s)².
    pub k_thrust: f64,
    /// Yaw moment per rotor = moment_constant · thrust, m.
    pub moment_constant: f64,
    /// rad/s
    pub rotor_min: f64,
    pub rotor_max: f64,
    /// First-order motor lag, s.
    pub motor_tau_up: f64,
    pub motor_tau_down: f64,
    /// Linear body drag, N per m/s, per world axis.
    pub drag: [f64; 3],
    /// Largest commanded tilt, degrees.
    pub max_tilt_deg: f64,
}

impl Default for QuadParams {
    fn default() -> Self {
        Self {
            mass: 1.5,
            inertia: [0.0348, 0.0459, 0.0977],
            arm_length: 0.22,
            prop_radius: 0.128,
            k_thrust: 8.55e-6,
            moment_constant: 0.016,
            rotor_min: 0.0,
            rotor_max: 838.0,
            motor_tau_up: 0.0125,
            motor_tau_down: 0.025,
            // 0.3 N at 3 m/s: 2 % of the weight, like RotorPy's iris drag at cruise.
            drag: [0.1, 0.1, 0.1],
            max_tilt_deg: 35.0,
        }
    }
}

impl QuadParams {
    /// Centre to rotor tip: what the planner must keep free around the path.
    pub fn radius(&self) -> f64 {
        self.arm_length + self.prop_radius
    }

    pub fn inertia_matrix(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::from(self.inertia))
    }

    pub fn validate(&self) -> Result<(), super::error::ParamError> {
        use super::error::ParamError;
        let pos = |field: &str, v: f64| ParamError::positive(field, v);
        pos("mass", self.mass)?;
        for (i, j) in self.inertia.iter().enumerate() {
            pos(&format!("inertia[{i}]"), *j)?;
        }
        pos("arm_length", self.arm_length)?;
        pos("k_thrust", self.k_thrust)?;
        pos("moment_constant", self.moment_constant)?;
        pos("rotor_max", self.rotor_max)?;
        pos("motor_tau_up", self.motor_tau_up)?;
        pos("motor_tau_down", self.motor_tau_down)?;
        pos("max_tilt_deg", self.max_tilt_deg)?;
        ParamError::non_negative("prop_radius", self.prop_radius)?;
        if !(self.rotor_min.is_finite() && (0.0..self.rotor_max).contains(&self.rotor_min)) {
            return Err(ParamError::OutOfRange {
                field: "rotor_min",
                min: 0.0,
                max: self.rotor_max,
                value: self.rotor_min,
            });
        }
        for (k, d) in self.drag.iter().enumerate() {
            ParamError::non_negative(format!("drag[{k}]"), *d)?;
        }
        let hover = self.mass * GRAVITY / (4.0 * self.k_thrust * self.rotor_max * self.rotor_max);
        if hover >= 0.9 {
            return Err(super::error::ParamError::CannotHover { hover });
        }
        Ok(())
    }
}

/// Collective thrust (N) and body torque (N·m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    pub thrust: f64,
    pub torque: Vector3<f64>,
}

/// Four rotors in X configuration at 45°, 135°, 225°, 315° from the nose:
/// front-left, rear-left, rear-right, front-right (body FLU). The diagonal
/// pair front-left / rear-right spins counter-clockwise seen from above
/// (reaction torque −z), the other pair clockwise.
#[derive(Debug, Clone)]
pub struct Mixer {
    /// Rotor thrusts → [T, τx, τy, τz].
    allocation: Matrix4<f64>,
    inverse: Matrix4<f64>,
    k_thrust: f64,
    rotor_min: f64,
    rotor_max: f64,
    /// Rotor positions in the body frame.
    pub positions: [Vector3<f64>; 4],
    /// +1 counter-clockwise seen from above, −1 clockwise.
    pub spin: [f64; 4],
}

impl Mixer {
    pub fn new(p: &QuadParams) -> Self {
        let angles = [45f64, 135.0, 225.0, 315.0].map(f64::to_radians);
        let positions = angles.map(|a| Vector3::new(p.arm_length * a.cos(), p.arm_length * a.sin(), 0.0));
        let spin = [1.0, -1.0, 1.0, -1.0];
        let mut allocation = Matrix4::zeros();
        for i in 0..4 {
            let r = positions[i];
            allocation[(0, i)] = 1.0;
            allocation[(1, i)] = r.y;
            allocation[(2, i)] = -r.x;
            // A rotor spinning counter-clockwise pushes the body clockwise.
            allocation[(3, i)] = -spin[i] * p.moment_constant;
        }
        let inverse = allocation.try_inverse().expect("X configuration allocation is invertible");
        Self {
            allocation,
            inverse,
            k_thrust: p.k_thrust,
            rotor_min: p.rotor_min,
            rotor_max: p.rotor_max,
            positions,
            spin,
        }
    }

    /// Rotor speeds (rad/s) for a wrench, each clamped to its limits.
    pub fn rotor_speeds(&self, w: &Wrench) -> [f64; 4] {
        let f = self.inverse * Vector4::new(w.thrust, w.torque.x, w.torque.y, w.torque.z);
        let (fmin, fmax) = (self.k_thrust * self.rotor_min.powi(2), self.k_thrust * self.rotor_max.powi(2));
        [0, 1, 2, 3].map(|i| (f[i].clamp(fmin, fmax) / self.k_thrust).sqrt())
    }

    /// Per-rotor thrusts (N) of rotor speeds.
    pub fn thrusts(&self, omega: &[f64; 4]) -> [f64; 4] {
        omega.map(|w| self.k_thrust * w * w)
    }

    /// The wrench that rotor speeds produce.
    pub fn wrench(&self, omega: &[f64; 4]) -> Wrench {
        let f = Vector4::from(self.thrusts(omega));
        let w = self.allocation * f;
        Wrench { thrust: w[0], torque: Vector3::new(w[1], w[2], w[3]) }
    }

    pub fn limits(&self) -> (f64, f64) {
        (self.rotor_min, self.rotor_max)
    }
}

/// First-order motor lag with separate spin-up and spin-down constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motors {
    pub speed: [f64; 4],
}

impl Motors {
    pub fn at(speed: f64) -> Self {
        Self { speed: [speed; 4] }
    }

    /// Advance by `dt` towards `command` (exact discretisation of the lag).
    pub fn step(&mut self, command: &[f64; 4], p: &QuadParams, dt: f64) {
        for (speed, command) in self.speed.iter_mut().zip(command) {
            let cmd = command.clamp(p.rotor_min, p.rotor_max);
            let tau = if cmd > *speed { p.motor_tau_up } else { p.motor_tau_down };
            *speed += (cmd - *speed) * (1.0 - (-dt / tau).exp());
        }
    }
}

/// Rigid-body state in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadState {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    /// Body → world.
    pub attitude: UnitQuaternion<f64>,
    /// Body rates, body frame.
    pub body_rates: Vector3<f64>,
}

impl QuadState {
    pub fn at_rest(position: Vector3<f64>) -> Self {
        Self {
            position,
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            body_rates: Vector3::zeros(),
        }
    }
}

/// Controller gains: position gains per axis (1/s²) and damping (1/s)
/// normalised by mass, as RotorPy's `SE3Control` (kp (6.5, 6.5, 15), kd
/// (4, 4, 9)); roll/pitch attitude gains normalised by inertia, 150 and 24
/// (ω ≈ 12 rad/s, critically damped, five times the position loop).
/// RotorPy's 544 / 46.6 are tuned for a vehicle with far more torque per
/// inertia: on the iris they keep the rotors at their limits through every
/// acceleration change. Yaw is a separate cascade (yaw error →
/// yaw-rate demand, limited → torque): the iris's rotor drag torque gives
/// less than 0.1 N·m, which RotorPy's yaw gains would saturate into a limit
/// cycle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Se3Gains {
    pub kp_pos: [f64; 3],
    pub kd_pos: [f64; 3],
    pub kp_att: f64,
    pub kd_att: f64,
    /// Yaw-rate demand per radian of yaw error, 1/s.
    pub kp_yaw: f64,
    /// Yaw torque per rad/s of yaw-rate error, normalised by Jzz, 1/s.
    pub kd_yaw: f64,
    /// rad/s
    pub max_yaw_rate: f64,
}

impl Default for Se3Gains {
    fn default() -> Self {
        Self {
            kp_pos: [6.5, 6.5, 15.0],
            kd_pos: [4.0, 4.0, 9.0],
            kp_att: 150.0,
            kd_att: 24.0,
            kp_yaw: 1.5,
            kd_yaw: 5.0,
            max_yaw_rate: 1.0,
        }
    }
}

/// What the controller commands, for telemetry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadCommand {
    pub wrench: Wrench,
    pub rotor_speeds: [f64; 4],
    /// The wrench the clamped rotor speeds really produce.
    pub achieved: Wrench,
}

/// Geometric tracking controller on SE(3), reference acceleration fed
/// forward, commanded tilt limited, output mixed and clamped.
#[derive(Debug, Clone)]
pub struct Se3Controller {
    pub params: QuadParams,
    pub gains: Se3Gains,
    pub mixer: Mixer,
}

impl Se3Controller {
    pub fn new(params: QuadParams, gains: Se3Gains) -> Self {
        Self { mixer: Mixer::new(&params), params, gains }
    }

    pub fn hover_rotor_speed(&self) -> f64 {
        (self.params.mass * GRAVITY / (4.0 * self.params.k_thrust)).sqrt()
    }

    pub fn update(&self, s: &QuadState, r: &Reference) -> QuadCommand {
        let p = &self.params;
        let g = &self.gains;
        let e_x = s.position - r.position;
        let e_v = s.velocity - r.velocity;
        let kp = Vector3::from(g.kp_pos);
        let kd = Vector3::from(g.kd_pos);
        let mut acc = -kp.component_mul(&e_x) - kd.component_mul(&e_v) + r.acceleration;
        // Limit the tilt: the horizontal demand may not exceed tan(max) of
        // the vertical one (and never command free fall).
        let vertical = (acc.z + GRAVITY).max(0.2 * GRAVITY);
        let max_h = vertical * p.max_tilt_deg.to_radians().tan();
        let h = acc.xy().norm();
        if h > max_h {
            let k = max_h / h;
            acc.x *= k;
            acc.y *= k;
        }
        let f_des = p.mass * Vector3::new(acc.x, acc.y, vertical);
        let rot = s.attitude.to_rotation_matrix().into_inner();
        let b3 = rot.column(2).into_owned();
        let thrust = f_des.dot(&b3).max(0.0);
        let b3_d = f_des.normalize();
        let b1_c = Vector3::new(r.yaw.cos(), r.yaw.sin(), 0.0);
        let b2_d = b3_d.cross(&b1_c);
        let b2_d = if b2_d.norm() > 1e-6 { b2_d.normalize() } else { rot.column(1).into_owned() };
        let b1_d = b2_d.cross(&b3_d);
        let r_d = Matrix3::from_columns(&[b1_d, b2_d, b3_d]);
        let e_r_m = 0.5 * (r_d.transpose() * rot - rot.transpose() * r_d);
        let e_r = Vector3::new(e_r_m[(2, 1)], e_r_m[(0, 2)], e_r_m[(1, 0)]);
        let e_w = s.body_rates;
        let j = p.inertia_matrix();
        let mut torque = j * (-g.kp_att * e_r - g.kd_att * e_w) + s.body_rates.cross(&(j * s.body_rates));
        // Yaw: rate demand from the yaw error, then torque from the rate
        // error. It comes last: rotor drag torques are weak (a few
        // hundredths of N·m), so the demand is limited to half of what the
        // rotors can give around this thrust, the rest left for roll and pitch.
        let rate = (-g.kp_yaw * e_r.z).clamp(-g.max_yaw_rate, g.max_yaw_rate);
        torque.z = p.inertia[2] * g.kd_yaw * (rate - s.body_rates.z) + s.body_rates.cross(&(j * s.body_rates)).z;
        let (fmin, fmax) = (p.k_thrust * p.rotor_min.powi(2), p.k_thrust * p.rotor_max.powi(2));
        let per_rotor = thrust / 4.0;
        let yaw_max = 0.5 * 4.0 * p.moment_constant * (per_rotor - fmin).min(fmax - per_rotor).max(0.0);
        torque.z = torque.z.clamp(-yaw_max, yaw_max);
        let wrench = Wrench { thrust, torque };
        let rotor_speeds = self.mixer.rotor_speeds(&wrench);
        QuadCommand { wrench, rotor_speeds, achieved: self.mixer.wrench(&rotor_speeds) }
    }
}

/// World-frame force and torque that the rotors and the body drag put on
/// the body: what the physics engine is handed each step (it applies
/// gravity itself). The drag opposes the velocity through the air (`wind`:
/// the air's velocity, world frame; zero in still air).
pub fn world_forces(
    p: &QuadParams,
    mixer: &Mixer,
    s: &QuadState,
    rotor_speeds: &[f64; 4],
    wind: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let w = mixer.wrench(rotor_speeds);
    let rot = s.attitude.to_rotation_matrix();
    let drag = -Vector3::from(p.drag).component_mul(&(s.velocity - wind));
    let force = rot * Vector3::new(0.0, 0.0, w.thrust) + drag;
    (force, rot * w.torque)
}

/// A plain rigid-body integrator (semi-implicit Euler, exponential map for
/// the attitude) with motor lag, for tests and benchmarks without a physics
/// engine.
#[derive(Debug, Clone)]
pub struct QuadSim {
    pub state: QuadState,
    pub motors: Motors,
    pub controller: Se3Controller,
}

impl QuadSim {
    pub fn new(controller: Se3Controller, state: QuadState) -> Self {
        let hover = controller.hover_rotor_speed();
        Self { state, motors: Motors::at(hover), controller }
    }

    /// One control + integration step; returns the command.
    pub fn step(&mut self, r: &Reference, dt: f64) -> QuadCommand {
        let cmd = self.controller.update(&self.state, r);
        let p = self.controller.params;
        self.motors.step(&cmd.rotor_speeds, &p, dt);
        let (force, torque_world) =
            world_forces(&p, &self.controller.mixer, &self.state, &self.motors.speed, &Vector3::zeros());
        let s = &mut self.state;
        s.velocity += (force / p.mass - Vector3::new(0.0, 0.0, GRAVITY)) * dt;
        s.position += s.velocity * dt;
        let j = p.inertia_matrix();
        let torque_body = s.attitude.inverse() * torque_world;
        let w_dot =
            j.try_inverse().expect("positive inertia") * (torque_body - s.body_rates.cross(&(j * s.body_rates)));
        s.body_rates += w_dot * dt;
        s.attitude *= UnitQuaternion::from_scaled_axis(s.body_rates * dt);
        cmd
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Point;

    fn hold(at: Point, yaw: f64) -> Reference {
        Reference {
            t: 0.0,
            s: 0.0,
            position: at,
            velocity: Point::zeros(),
            acceleration: Point::zeros(),
            yaw,
            speed: 0.0,
            accel: 0.0,
        }
    }

    #[test]
    fn iris_defaults_are_valid_and_can_hover() {
        let p = QuadParams::default();
        p.validate().unwrap();
        let c = Se3Controller::new(p, Se3Gains::default());
        let hover = c.hover_rotor_speed();
        assert!(hover > 600.0 && hover < 700.0, "{hover}");
        assert!((p.radius() - 0.348).abs() < 1e-9);
        let heavy = QuadParams { mass: 30.0, ..p };
        assert!(matches!(heavy.validate(), Err(crate::vehicle::ParamError::CannotHover { hover }) if hover >= 0.9));
    }

    #[test]
    fn mixer_round_trips_wrench_to_rotor_speeds_and_back() {
        let p = QuadParams::default();
        let m = Mixer::new(&p);
        for (thrust, torque) in [
            (14.7, Vector3::new(0.0, 0.0, 0.0)),
            (14.7, Vector3::new(0.3, -0.2, 0.05)),
            (10.0, Vector3::new(-0.5, 0.4, -0.08)),
            (18.0, Vector3::new(0.1, 0.1, 0.05)),
        ] {
            let w = Wrench { thrust, torque };
            let omega = m.rotor_speeds(&w);
            assert!(omega.iter().all(|o| (p.rotor_min..=p.rotor_max).contains(o)));
            let back = m.wrench(&omega);
            assert!((back.thrust - thrust).abs() < 1e-9, "{back:?}");
            assert!((back.torque - torque).norm() < 1e-9, "{back:?}");
        }
        // Beyond the limits, every rotor is clamped.
        let omega = m.rotor_speeds(&Wrench { thrust: 100.0, torque: Vector3::zeros() });
        assert!(omega.iter().all(|o| (*o - p.rotor_max).abs() < 1e-9));
        let omega = m.rotor_speeds(&Wrench { thrust: -5.0, torque: Vector3::zeros() });
        assert!(omega.iter().all(|o| *o == p.rotor_min));
    }

    #[test]
    fn positive_roll_torque_comes_from_the_left_rotors() {
        let m = Mixer::new(&QuadParams::default());
        let w = m.wrench(&[700.0, 700.0, 600.0, 600.0]);
        assert!(w.torque.x > 0.0 && w.torque.y.abs() < 1e-9, "{w:?}");
    }

    #[test]
    fn motors_lag_faster_up_than_down() {
        let p = QuadParams::default();
        let mut up = Motors::at(400.0);
        up.step(&[800.0; 4], &p, p.motor_tau_up);
        assert!((up.speed[0] - (400.0 + 400.0 * (1.0 - (-1f64).exp()))).abs() < 1e-9);
        let mut down = Motors::at(800.0);
        down.step(&[400.0; 4], &p, p.motor_tau_up);
        assert!(800.0 - down.speed[0] < up.speed[0] - 400.0);
        let mut clamp = Motors::at(800.0);
        clamp.step(&[5000.0; 4], &p, 10.0);
        assert!(clamp.speed[0] <= p.rotor_max);
    }

    #[test]
    fn se3_controller_recovers_from_a_30_degree_tilt() {
        let c = Se3Controller::new(QuadParams::default(), Se3Gains::default());
        let at = Point::new(0.0, 0.0, 10.0);
        let mut state = QuadState::at_rest(at);
        state.attitude = UnitQuaternion::from_euler_angles(30f64.to_radians(), 0.0, 0.0);
        let mut sim = QuadSim::new(c, state);
        let dt = 1.0 / 240.0;
        let mut max_err: f64 = 0.0;
        for _ in 0..(4.0 / dt) as usize {
            let cmd = sim.step(&hold(at, 0.0), dt);
            assert!(cmd.rotor_speeds.iter().all(|w| (0.0..=838.0).contains(w)));
            max_err = max_err.max((sim.state.position - at).norm());
        }
        let (roll, pitch, _) = sim.state.attitude.euler_angles();
        assert!(roll.abs() < 1f64.to_radians() && pitch.abs() < 1f64.to_radians(), "{roll} {pitch}");
        assert!((sim.state.position - at).norm() < 0.05, "{:?}", sim.state.position);
        assert!(max_err < 1.0, "drifted {max_err} m while recovering");
        assert!(sim.state.body_rates.norm() < 0.01);
    }

    #[test]
    fn se3_controller_turns_to_the_commanded_yaw() {
        let c = Se3Controller::new(QuadParams::default(), Se3Gains::default());
        let at = Point::new(0.0, 0.0, 5.0);
        let mut sim = QuadSim::new(c, QuadState::at_rest(at));
        for _ in 0..(5.0 * 240.0) as usize {
            sim.step(&hold(at, 1.0), 1.0 / 240.0);
        }
        let (_, _, yaw) = sim.state.attitude.euler_angles();
        assert!((yaw - 1.0).abs() < 0.02, "{yaw}");
    }

    #[test]
    fn tracks_a_trajectory_with_a_small_error() {
        use crate::vehicle::trajectory::{Trajectory, TrajectoryLimits};
        let path: Vec<Point> = (0..=200)
            .map(|i| {
                let a = i as f64 / 200.0 * std::f64::consts::PI;
                Point::new(10.0 * a.cos(), 10.0 * a.sin(), 5.0 + i as f64 * 0.02)
            })
            .collect();
        let traj = Trajectory::new(&path, TrajectoryLimits::QUADROTOR).unwrap();
        let c = Se3Controller::new(QuadParams::default(), Se3Gains::default());
        let mut sim = QuadSim::new(c, QuadState::at_rest(traj.start()));
        let dt = 1.0 / 240.0;
        let mut max_err: f64 = 0.0;
        let n = ((traj.duration() + 3.0) / dt) as usize;
        for k in 0..n {
            let r = traj.sample(k as f64 * dt);
            sim.step(&r, dt);
            max_err = max_err.max((sim.state.position - traj.sample((k + 1) as f64 * dt).position).norm());
        }
        assert!(max_err < 0.2, "max tracking error {max_err}");
        assert!((sim.state.position - traj.end()).norm() < 0.05);
    }
}
