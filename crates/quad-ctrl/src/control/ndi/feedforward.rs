//! The inner loop's attitude feed-forward ([`NdiSettings::attitude_feedforward`]): the
//! rate and acceleration of the attitude that the reference's own force asks for.

use super::*;

/// The attitude `[phi, theta, psi]` (rad) that points body z along the force `f` (N,
/// inertial) at yaw `yaw` (rad); `None` when `f` has no upward component.
#[inline]
fn attitude_of(f: &Vector3<f64>, yaw: f64) -> Option<Vector3<f64>> {
    let n = f.norm();
    if !(n.is_finite() && f[2] > 0.0) {
        return None;
    }
    let b = f / n;
    let (sp, cp) = yaw.sin_cos();
    let phi = (b[0] * sp - b[1] * cp).clamp(-1.0, 1.0).asin();
    let theta = (b[0] * cp + b[1] * sp).atan2(b[2]);
    Some(Vector3::new(phi, theta, yaw))
}

impl Ndi {
    /// Rate and acceleration (rad/s, rad/s^2) of the attitude that the reference's own
    /// force (with the wind estimate moving at `wind_rate`) asks for ([`NdiSettings::attitude_feedforward`]), by central differences
    /// over one control period `h`; zero where that attitude is undefined (a reference
    /// accelerating down at `g` or more) or non-finite.
    pub(super) fn attitude_feedforward(
        &self,
        t: f64,
        wind_est: &Vector3<f64>,
        wind_rate: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let p = self.model.params();
        let h = self.settings.dt;
        let att = |dt: f64| {
            let r = self.reference.sample(t + dt);
            let w = wind_est + wind_rate * dt;
            let f = (r.acc + Vector3::new(0.0, 0.0, p.g)) * p.mass + r.vel * p.drag - w;
            attitude_of(&f, r.yaw)
        };
        let zero = (Vector3::zeros(), Vector3::zeros());
        let (Some(a0), Some(a1), Some(a2)) = (att(-h), att(0.0), att(h)) else {
            return zero;
        };
        let mut d_plus = a2 - a1;
        let mut d_minus = a1 - a0;
        d_plus[2] = wrap_angle(d_plus[2]);
        d_minus[2] = wrap_angle(d_minus[2]);
        let rate = (d_plus + d_minus) / (2.0 * h);
        let accel = (d_plus - d_minus) / (h * h);
        if rate.iter().chain(accel.iter()).all(|v| v.is_finite()) {
            (rate, accel)
        } else {
            zero
        }
    }
}
