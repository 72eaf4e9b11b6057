//! Core data is Z-up ENU in the cloud's local frame; Bevy is Y-up. The
//! conversion happens only here.

use bevy::prelude::*;

use bto_core::Point;

/// Local ENU (x east, y north, z up) → Bevy (x right, y up, -z north).
pub fn to_bevy(p: &Point) -> Vec3 {
    Vec3::new(p.x as f32, p.z as f32, -(p.y as f32))
}

/// Bevy → local ENU.
pub fn from_bevy(v: Vec3) -> Point {
    Point::new(v.x as f64, -(v.z as f64), v.y as f64)
}

/// A vector (velocity, force, torque) ENU → Bevy; the same map as points.
pub fn to_bevy_vec(v: &nalgebra::Vector3<f64>) -> Vec3 {
    to_bevy(v)
}

/// A vector Bevy → ENU.
pub fn from_bevy_vec(v: Vec3) -> nalgebra::Vector3<f64> {
    from_bevy(v)
}

/// An attitude ENU → Bevy. The frame map is a proper rotation, so the
/// quaternion's vector part maps like any vector. Body axes follow: the
/// core's FLU body (x forward, z up) is Bevy's (x forward, y up).
pub fn to_bevy_quat(q: &nalgebra::UnitQuaternion<f64>) -> Quat {
    let v = to_bevy(&q.imag());
    Quat::from_xyzw(v.x, v.y, v.z, q.w as f32).normalize()
}

/// An attitude Bevy → ENU.
pub fn from_bevy_quat(q: Quat) -> nalgebra::UnitQuaternion<f64> {
    let v = from_bevy(Vec3::new(q.x, q.y, q.z));
    nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w as f64, v.x, v.y, v.z))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_conversion_round_trips_and_keeps_up() {
        let p = Point::new(1.0, 2.0, 3.0);
        let v = to_bevy(&p);
        assert_eq!(v, Vec3::new(1.0, 3.0, -2.0));
        assert_eq!(from_bevy(v), p);
        // A proper rotation: east × north = up in both frames.
        let (e, n) = (to_bevy(&Point::x()), to_bevy(&Point::y()));
        assert_eq!(e.cross(n), to_bevy(&Point::z()));
    }

    #[test]
    fn attitudes_map_like_the_vectors_they_rotate() {
        let q = nalgebra::UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
        let b = to_bevy_quat(&q);
        for v in [Point::x(), Point::y(), Point::z(), Point::new(0.3, -2.0, 1.0)] {
            let core = q * v;
            let bevy = b * to_bevy(&v);
            assert!((from_bevy(bevy) - core).norm() < 1e-5, "{v:?}");
        }
        let back = from_bevy_quat(b);
        assert!(back.angle_to(&q) < 1e-5);
        // Yaw about ENU z is a turn about Bevy's y.
        let yaw = to_bevy_quat(&nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5));
        assert!((yaw.to_axis_angle().0 - Vec3::Y).length() < 1e-5);
    }
}
