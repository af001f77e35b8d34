//! The QP data of one step: its frame (origin moved by the position governor, axes at
//! the heading), `Ad x_0` and the disturbance's drift in `b`, the reference preview (with
//! the yaw governor) in `q` and in the fast path's references.

use super::*;

impl Mpc {
    /// The frame of this step's QP for the state `x` at `t` (s): origin at the
    /// reference position (moved toward the vehicle by the governor), axes rotated to
    /// the vehicle's heading.
    fn frame(&self, t: f64, x: &State) -> QpFrame {
        let s = &self.settings;
        let origin = if s.relative_to_reference {
            let r = self.lqr.reference().sample(t).pos;
            let d = x.fixed_rows::<3>(0) - r;
            let n = d.norm();
            if n > s.max_position_error {
                // the governor: the QP sees the reference max_position_error away
                r + d * (1.0 - s.max_position_error / n)
            } else {
                r
            }
        } else {
            Vector3::zeros()
        };
        QpFrame {
            origin,
            heading: if s.heading_frame { x[8] } else { 0.0 },
            rotate: s.heading_frame,
        }
    }

    /// Write `b[0..12] = Ad x_0` and the reference preview into `q`, in the frame of this
    /// step (returned); `x0` of the QP into `x0_out`.
    pub(super) fn write_qp(&mut self, t: f64, x: &State, x0_out: &mut State) -> QpFrame {
        let frame = self.frame(t, x);
        let s = &self.settings;
        let l = self.qp.layout;
        let design = self.lqr.design();
        let reference = self.lqr.reference();
        let x0 = frame.state_in(x);
        *x0_out = x0;
        // dynamics rows: x_1 - Bd du_0 = Ad x0 + c, x_{k+1} - Ad x_k - Bd du_k = c
        let c = self.ed * frame.force_in(&self.disturbance);
        let ax0 = design.ad * x0 + c;
        self.qp.b[..NX].copy_from_slice(ax0.as_slice());
        for k in 1..l.horizon {
            self.qp.b[NX * k..NX * (k + 1)].copy_from_slice(c.as_slice());
        }
        self.fast.set_drift(&c);
        for k in 1..=l.horizon {
            let mut target = frame.state_in(&reference.sample(t + k as f64 * s.dt).state());
            if s.heading_frame {
                // the yaw governor: the QP is asked for at most max_yaw_error of turn
                target[8] = target[8].clamp(-s.max_yaw_error, s.max_yaw_error);
            }
            self.fast.refs_mut()[k - 1] = target;
            let xi = l.x(k);
            if k < l.horizon {
                let q = &mut self.qp.q[xi..xi + NX];
                for ((qi, wi), ti) in q.iter_mut().zip(s.q.iter()).zip(target.iter()) {
                    *qi = -wi * ti;
                }
            } else {
                let w = design.p * target;
                for i in 0..NX {
                    self.qp.q[xi + i] = -w[i];
                }
            }
        }
        frame
    }
}
