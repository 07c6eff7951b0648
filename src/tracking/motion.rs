//! A track's motion: where its centre is and how fast it moves, from noisy centres.
//!
//! [`Axis`] is one axis of a constant-velocity Kalman filter (the noises are isotropic and
//! the motion model is the same along every axis, so the axes decouple). [`Kinematics`] runs
//! two such models side by side as an interacting multiple model (Blom and Bar-Shalom, 1988):
//! one standing (velocity held at zero, the position drifting a little) and one moving
//! (constant velocity), each weighted by how well it predicted the centres so far, with
//! switches between them at [`MotionConfig::switch_rate_hz`]. A standing object's published
//! velocity is then its moving model's weighted by how unlikely that model is, near zero, while
//! a moving one's follows its moving model: one filter's noise setting need not trade the two
//! off. The models are mixed per axis (the mixture's cross-axis covariance is left out, which
//! keeps every axis a 2-state filter). Pure arithmetic; no allocation.

/// One axis of a constant-velocity Kalman filter: position and velocity with their covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Axis {
    p: f64,
    v: f64,
    /// Covariance `[[pp, pv], [pv, vv]]`.
    pp: f64,
    pv: f64,
    vv: f64,
}

impl Axis {
    /// A new track's axis at `p` with variance `var_p`, standing still give or take
    /// `speed_sigma` m/s.
    fn new(p: f64, var_p: f64, speed_sigma: f64) -> Self {
        Self {
            p,
            v: 0.0,
            pp: var_p,
            pv: 0.0,
            vv: speed_sigma * speed_sigma,
        }
    }

    /// Predicts `dt` seconds ahead with white-acceleration noise `q` (m^2/s^3 spectral density).
    fn predict(&mut self, dt: f64, q: f64) {
        self.p += self.v * dt;
        let (pp, pv, vv) = (self.pp, self.pv, self.vv);
        self.pp = pp + 2.0 * dt * pv + dt * dt * vv + q * dt.powi(3) / 3.0;
        self.pv = pv + dt * vv + q * dt * dt / 2.0;
        self.vv = vv + q * dt;
    }

    fn update(&mut self, z: f64, r: f64) {
        let s = self.pp + r;
        if !(s.is_finite() && s > 0.0) {
            return;
        }
        let (kp, kv) = (self.pp / s, self.pv / s);
        let y = z - self.p;
        self.p += kp * y;
        self.v += kv * y;
        let (pp, pv, vv) = (self.pp, self.pv, self.vv);
        self.pp = (1.0 - kp) * pp;
        self.pv = (1.0 - kp) * pv;
        self.vv = vv - kv * pv;
    }

    /// `a` mixed with `b` at weight `w` of `b` (moment-matched: the mixture's mean and
    /// covariance).
    fn mix(a: &Axis, b: &Axis, w: f64) -> Axis {
        if w.is_nan() || w <= 0.0 {
            return *a;
        }
        let wa = 1.0 - w;
        let (p, v) = (a.p * wa + b.p * w, a.v * wa + b.v * w);
        let spread = |m: &Axis, wt: f64| {
            let (dp, dv) = (m.p - p, m.v - v);
            (
                (m.pp + dp * dp) * wt,
                (m.pv + dp * dv) * wt,
                (m.vv + dv * dv) * wt,
            )
        };
        let (app, apv, avv) = spread(a, wa);
        let (bpp, bpv, bvv) = spread(b, w);
        Axis {
            p,
            v,
            pp: app + bpp,
            pv: apv + bpv,
            vv: avv + bvv,
        }
    }
}

/// The two-model filter's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionConfig {
    /// White-acceleration process noise of the moving model, m/s^2.
    pub accel_noise: f64,
    /// A new track's speed prior in the moving model, m/s per axis about standing still.
    pub initial_speed_sigma_mps: f64,
    /// Run the standing model beside the moving one. Off: the moving model alone (a plain
    /// constant-velocity filter).
    pub standing_model: bool,
    /// How often an object starts or stops, per second (the models' switching rate).
    pub switch_rate_hz: f64,
    /// How fast a standing object's position may wander, m/s (the standing model's process
    /// noise, as a random walk).
    pub standing_drift_mps: f64,
    /// A new track's probability of moving.
    pub initial_moving_prob: f64,
}

/// The bounds of a model's probability: neither model is ever ruled out.
const MIN_PROB: f64 = 1e-4;

/// A track's centre and velocity: a moving model and, when configured, a standing one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Kinematics {
    moving: [Axis; 3],
    standing: [Axis; 3],
    /// The probability that the object moves.
    p_moving: f64,
    two_models: bool,
}

/// `ln N(z; model's prediction, its variance + r)` over the three axes, up to a constant (the
/// same for both models); `None` when a variance is not positive.
fn log_likelihood(axes: &[Axis; 3], z: &[f64; 3], r: f64) -> Option<f64> {
    let (mut m, mut det) = (0.0, 1.0);
    for (a, &z) in axes.iter().zip(z) {
        let s = a.pp + r;
        if !(s > 0.0 && s.is_finite()) {
            return None;
        }
        m += (z - a.p).powi(2) / s;
        det *= s;
    }
    let ll = -0.5 * (m + det.ln());
    ll.is_finite().then_some(ll)
}

impl Kinematics {
    /// A new track at `p` with position variance `r` per axis.
    pub(super) fn new(p: [f64; 3], r: f64, c: &MotionConfig) -> Self {
        Self {
            moving: p.map(|p| Axis::new(p, r, c.initial_speed_sigma_mps)),
            standing: p.map(|p| Axis::new(p, r, 0.0)),
            p_moving: if c.standing_model {
                c.initial_moving_prob.clamp(MIN_PROB, 1.0 - MIN_PROB)
            } else {
                1.0
            },
            two_models: c.standing_model,
        }
    }

    /// The centre: the models' mixture.
    pub(super) fn center(&self) -> [f64; 3] {
        let pm = self.p_moving;
        std::array::from_fn(|i| {
            if self.two_models {
                self.moving[i].p * pm + self.standing[i].p * (1.0 - pm)
            } else {
                self.moving[i].p
            }
        })
    }

    /// The velocity: the models' mixture (the standing model's is zero).
    pub(super) fn velocity(&self) -> [f64; 3] {
        self.moving.map(|a| a.v * self.p_moving)
    }

    /// The probability that the object moves (1 with the moving model alone).
    pub(super) fn p_moving(&self) -> f64 {
        self.p_moving
    }

    /// Mixes the models (each starts from what both say, weighted by how likely a switch
    /// into it is) and predicts `dt` seconds ahead.
    pub(super) fn predict(&mut self, dt: f64, c: &MotionConfig) {
        let q = c.accel_noise * c.accel_noise;
        if self.two_models {
            let a = 1.0 - (-c.switch_rate_hz.max(0.0) * dt).exp();
            let (ps, pm) = (1.0 - self.p_moving, self.p_moving);
            let (cs, cm) = ((1.0 - a) * ps + a * pm, a * ps + (1.0 - a) * pm);
            if cs > 0.0 && cm > 0.0 {
                // Into standing: from moving at a pm / cs; into moving: from standing at
                // a ps / cm.
                let (ws, wm) = (a * pm / cs, a * ps / cm);
                for (s, m) in self.standing.iter_mut().zip(&mut self.moving) {
                    (*s, *m) = (Axis::mix(s, m, ws), Axis::mix(m, s, wm));
                }
                self.p_moving = cm.clamp(MIN_PROB, 1.0 - MIN_PROB);
            }
            let drift = c.standing_drift_mps.powi(2) * dt;
            for s in &mut self.standing {
                *s = Axis {
                    v: 0.0,
                    pv: 0.0,
                    vv: 0.0,
                    pp: s.pp + drift,
                    ..*s
                };
            }
        }
        for m in &mut self.moving {
            m.predict(dt, q);
        }
    }

    /// The Mahalanobis distance of a centre `z` with noise variance `r` per axis from the
    /// prediction (the mixture's).
    pub(super) fn mahalanobis(&self, z: &[f64; 3], r: f64) -> f64 {
        let c = self.center();
        let pm = self.p_moving;
        (0..3)
            .map(|i| {
                let var = if self.two_models {
                    let (m, s) = (&self.moving[i], &self.standing[i]);
                    (m.pp + (m.p - c[i]).powi(2)) * pm + (s.pp + (s.p - c[i]).powi(2)) * (1.0 - pm)
                } else {
                    self.moving[i].pp
                };
                (z[i] - c[i]).powi(2) / (var + r)
            })
            .sum::<f64>()
            .sqrt()
    }

    /// Takes a centre `z` with noise variance `r` per axis: each model's update, and the
    /// models' probabilities from how well each predicted it.
    pub(super) fn update(&mut self, z: &[f64; 3], r: f64) {
        if self.two_models {
            let lm = log_likelihood(&self.moving, z, r);
            let ls = log_likelihood(&self.standing, z, r);
            if let (Some(lm), Some(ls)) = (lm, ls) {
                let pm = self.p_moving;
                // p_moving' = pm Lm / (pm Lm + (1 - pm) Ls), in logs.
                let odds = (ls - lm) + ((1.0 - pm) / pm).ln();
                let p = 1.0 / (1.0 + odds.exp());
                if p.is_finite() {
                    self.p_moving = p.clamp(MIN_PROB, 1.0 - MIN_PROB);
                }
            }
            for (a, &z) in self.standing.iter_mut().zip(z) {
                a.update(z, r);
            }
        }
        for (a, &z) in self.moving.iter_mut().zip(z) {
            a.update(z, r);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(standing_model: bool) -> MotionConfig {
        MotionConfig {
            accel_noise: 0.3,
            initial_speed_sigma_mps: 0.5,
            standing_model,
            switch_rate_hz: 0.1,
            standing_drift_mps: 0.05,
            initial_moving_prob: 0.5,
        }
    }

    /// Centres of an object at `speed` m/s along x, 10 Hz for `n` frames, each off by a
    /// deterministic +-`jitter` m (alternating, and a slow wobble): the track's mean speed and
    /// mean velocity error over its last 2 s, and its final probability of moving.
    fn run(c: &MotionConfig, speed: f64, jitter: f64, n: u32) -> (f64, f64, f64) {
        let dt = 0.1;
        let r = 0.25f64.powi(2);
        let at = |k: u32| {
            let t = f64::from(k) * dt;
            let e = jitter * (if k.is_multiple_of(2) { 1.0 } else { -1.0 })
                + 0.5 * jitter * (t * 1.3).sin();
            [speed * t + e, 2.0 + 0.5 * e, 5.0 - e]
        };
        let mut m = Kinematics::new(at(0), r, c);
        let (mut sum, mut err, mut count) = (0.0, 0.0, 0.0);
        for k in 1..n {
            m.predict(dt, c);
            m.update(&at(k), r);
            if k + 20 >= n {
                let v = m.velocity();
                sum += v.iter().map(|x| x * x).sum::<f64>().sqrt();
                err += ((v[0] - speed).powi(2) + v[1].powi(2) + v[2].powi(2)).sqrt();
                count += 1.0;
            }
        }
        (sum / count, err / count, m.p_moving())
    }

    #[test]
    fn a_standing_object_reads_near_zero_with_the_standing_model_and_not_without() {
        let (with, _, p) = run(&config(true), 0.0, 0.15, 80);
        let (without, _, p1) = run(&config(false), 0.0, 0.15, 80);
        assert!(p < 0.2, "{p}");
        assert_eq!(p1, 1.0);
        assert!(with < 0.02, "{with}");
        assert!(with < 0.5 * without, "{with} vs {without}");
    }

    #[test]
    fn a_moving_object_is_found_moving_at_its_speed() {
        let (_, err, p) = run(&config(true), 1.0, 0.1, 60);
        assert!(p > 0.9, "{p}");
        assert!(err < 0.1, "{err}");
    }

    #[test]
    fn without_the_standing_model_it_is_the_constant_velocity_filter() {
        let c = config(false);
        let r = 0.04;
        let mut k = Kinematics::new([1.0, 2.0, 3.0], r, &c);
        let mut m = Axis::new(1.0, r, 0.5);
        for i in 1..20 {
            let z = [1.0 + 0.1 * f64::from(i), 2.0, 3.0];
            k.predict(0.1, &c);
            m.predict(0.1, 0.09);
            k.update(&z, r);
            m.update(z[0], r);
        }
        assert_eq!(k.center()[0], m.p);
        assert_eq!(k.velocity()[0], m.v);
    }
}
