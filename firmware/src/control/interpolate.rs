//! Gait-table interpolation: cubic Hermite on `q` with `q̇` as the knot
//! slopes (so `q̇` is the cubic's derivative and `q̈` its second derivative),
//! `τ_ff`, `K_p`, `K_d` linear, contact flags held from the earlier sample.
//! A repeating table wraps in phase: after its last sample the segment runs
//! to the first sample of the next period (at `t₀ + period`), and before its
//! first sample from the last sample of the previous one. A non-repeating
//! table holds its first sample before it and its last sample, at rest, after
//! it.

use super::reference::Reference;
use strider_shared::gait::{GaitTable, JointSample, Sample};
use strider_shared::MAX_JOINTS;

/// Interpolates a table; remembers the last segment so that a step costs
/// O(1) while the phase moves forward.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Interpolator {
    cursor: usize,
}

/// Hermite basis (value, first, second derivative in s) for `s` in [0, 1]:
/// `[h00, h10, h01, h11]`.
fn basis(s: f32) -> ([f32; 4], [f32; 4], [f32; 4]) {
    let (s2, s3) = (s * s, s * s * s);
    (
        [2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s, -2.0 * s3 + 3.0 * s2, s3 - s2],
        [6.0 * s2 - 6.0 * s, 3.0 * s2 - 4.0 * s + 1.0, -6.0 * s2 + 6.0 * s, 3.0 * s2 - 2.0 * s],
        [12.0 * s - 6.0, 6.0 * s - 4.0, -12.0 * s + 6.0, 6.0 * s - 2.0],
    )
}

fn gains(j: &JointSample, kp: f32, kd: f32) -> (f32, f32) {
    j.gains.map_or((kp, kd), |g| (g.kp, g.kd))
}

impl Interpolator {
    /// A fresh interpolator (first segment).
    pub const fn new() -> Self {
        Interpolator { cursor: 0 }
    }

    /// Forgets the remembered segment (a new table).
    pub fn reset(&mut self) {
        self.cursor = 0;
    }

    /// The reference of `table` at time `phase` (s, within the period) into
    /// `out`, with the controller's default gains `kp`, `kd` for samples
    /// without their own. Returns `false` (and leaves `out` with `n = 0`) for
    /// an empty table.
    pub fn sample(&mut self, table: &GaitTable, phase: f32, kp: &[f32; MAX_JOINTS], kd: &[f32; MAX_JOINTS], out: &mut Reference) -> bool {
        let samples = &table.samples;
        let period = table.header.period;
        let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
            out.n = 0;
            return false;
        };
        // segment (a, b) with times (ta, tb): a at or before the phase
        let (a, b, ta, tb) = if phase < first.t {
            if table.header.repeats {
                (last, first, last.t - period, first.t)
            } else {
                (first, first, first.t, first.t)
            }
        } else if phase >= last.t {
            if table.header.repeats {
                (last, first, last.t, first.t + period)
            } else {
                (last, last, last.t, last.t)
            }
        } else {
            let k = self.find(samples, phase);
            match (samples.get(k), samples.get(k + 1)) {
                (Some(a), Some(b)) => (a, b, a.t, b.t),
                _ => (last, last, last.t, last.t),
            }
        };
        let h = tb - ta;
        let at_rest_end = !table.header.repeats && phase >= last.t;
        let (s, h) = if h > 1e-9 { (((phase - ta) / h).clamp(0.0, 1.0), h) } else { (0.0, 0.0) };
        let (v, d1, d2) = basis(s);
        let n = usize::from(table.header.joint_count).min(MAX_JOINTS).min(a.joints.len()).min(b.joints.len());
        out.n = n;
        out.contacts = a.contacts;
        let joints = a.joints.iter().zip(b.joints.iter()).zip(table.header.limits.iter());
        for (i, ((ja, jb), lim)) in joints.enumerate().take(n) {
            let (kpi, kdi) = (kp.get(i).copied().unwrap_or(0.0), kd.get(i).copied().unwrap_or(0.0));
            let (ga, gb) = (gains(ja, kpi, kdi), gains(jb, kpi, kdi));
            let (q, qd, qdd) = if h > 0.0 {
                let (ma, mb) = (ja.qd * h, jb.qd * h);
                let [h00, h10, h01, h11] = v;
                let [e00, e10, e01, e11] = d1;
                let [f00, f10, f01, f11] = d2;
                (
                    h00 * ja.q + h10 * ma + h01 * jb.q + h11 * mb,
                    (e00 * ja.q + e10 * ma + e01 * jb.q + e11 * mb) / h,
                    (f00 * ja.q + f10 * ma + f01 * jb.q + f11 * mb) / (h * h),
                )
            } else if at_rest_end {
                (ja.q, 0.0, 0.0)
            } else {
                (ja.q, ja.qd, 0.0)
            };
            let lerp = |x: f32, y: f32| x + s * (y - x);
            if let (Some(oq), Some(oqd), Some(oqdd), Some(off), Some(okp), Some(okd), Some(omax)) = (
                out.q.get_mut(i),
                out.qd.get_mut(i),
                out.qdd.get_mut(i),
                out.tau_ff.get_mut(i),
                out.kp.get_mut(i),
                out.kd.get_mut(i),
                out.tau_max.get_mut(i),
            ) {
                *oq = q;
                *oqd = qd;
                *oqdd = qdd;
                *off = lerp(ja.tau_ff, jb.tau_ff);
                *okp = lerp(ga.0, gb.0);
                *okd = lerp(ga.1, gb.1);
                *omax = lim.tau_max;
            }
        }
        true
    }

    /// The contact flags of `table` at `phase` (s; a repeating table's
    /// phase beyond its period wraps): those of the last sample at or
    /// before it, as [`Self::sample`] holds them; 0 for an empty table.
    /// The scan starts at the remembered segment, so looking one step
    /// ahead of the last [`Self::sample`] costs O(1).
    pub fn contacts_at(&self, table: &GaitTable, phase: f32) -> u8 {
        let samples = &table.samples;
        let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
            return 0;
        };
        let period = table.header.period;
        let phase = if table.header.repeats && period > 0.0 && phase >= period { phase - period } else { phase };
        if phase < first.t {
            return if table.header.repeats { last.contacts } else { first.contacts };
        }
        let start = match samples.get(self.cursor) {
            Some(s) if s.t <= phase => self.cursor,
            _ => 0,
        };
        samples.iter().skip(start).take_while(|s| s.t <= phase).last().map_or(first.contacts, |s| s.contacts)
    }

    /// Index `k` with `t_k <= phase < t_{k+1}` (`t_0 <= phase < t_last` holds).
    fn find(&mut self, samples: &[Sample], phase: f32) -> usize {
        let start = match samples.get(self.cursor) {
            Some(s) if s.t <= phase => self.cursor,
            _ => 0,
        };
        let k = samples
            .iter()
            .enumerate()
            .skip(start)
            .take_while(|(_, s)| s.t <= phase)
            .last()
            .map_or(start, |(k, _)| k);
        self.cursor = k;
        k
    }
}
