//! Centralized computed torque with the model (paper Fig. 6).
//!
//! 1. The desired acceleration: joints `q̈_ref + K_p' (q_ref − q) + K_d' (q̇_ref
//!    − q̇)`; the base `−k_p (φ, θ, 0) − k_d (φ̇, θ̇, ψ̇)` on its angles (keep
//!    the torso level) and zero on its position.
//!    With [`BaseAcceleration::ContactConsistent`] (the default) the base's
//!    part is then corrected so that the feet in contact do not accelerate
//!    ([`contact_consistent_base`]).
//! 2. Inverse dynamics `τ = M a_des + nle` by RNEA (all `nv` rows).
//! 3. The feet in contact carry the base rows: [`super::contact_forces`]
//!    solves `J_baseᵀ λ = τ_base` and the joints get `τ_j − J_jᵀ λ`.
//! 4. The decentralized PD of the reference (`K_p e + K_d ė`, the table's or
//!    the controller's joint gains, times [`ControlConfig::ct_joint_pd`]) is
//!    added in parallel.
//!
//! Why step 4: the acceleration feedback of step 1 becomes a torque through
//! the model's inertia, and a swing shank of the quadruped has
//! `I ≈ 3.2·10⁻⁵ kg·m²` about its knee, so `ct_kp = 550 /s²` is a stiffness of
//! only 0.018 N·m/rad (the PD's is 6). Any load the model does not predict —
//! a foot planned in swing that is still on the ground, a stance foot that
//! has lifted, a contact-force split the ground does not take — then moves
//! the light legs freely: measured in the emulator, the law without step 4
//! left the trot after 74 ms with an abduction joint beyond 4× its speed
//! limit. With step 4 the model supplies the torque the motion needs
//! (gravity, inertia, the contact forces' share) and the joint PD only the
//! correction, so it tracks better than PD alone on the same gains
//! (`tests/tests/emulate_sil.rs`, the standing table).
//!
//! The defaults (`ct_kp` 550 /s², `ct_kd` 23.5 /s, `ct_joint_pd` 0.4) are
//! the ones with which the three shipped optimized trots walk 10 cycles in
//! the emulator with the contact-consistent base in 24 of 24 runs (8 start
//! times and noise seeds each), and so do the neighbours (500, 22) and
//! (600, 25); the search is in BENCHMARKS.md ("Emulator"). With the former
//! (900, 60, 1) all three fell in the first cycle.
//!
//! The RNEA forward pass already has every joint transform; the world
//! placements for the jacobians, the centre of mass and the momentum are
//! chained from it ([`placements_from_rnea`]) instead of running forward
//! kinematics a second time.

use super::config::{BaseAcceleration, ControlConfig};
use super::contact_forces::{solve_and_apply, ContactForces, FootPoint};
use super::reference::Reference;
use crate::dynamics::jacobian::point_columns;
use crate::dynamics::linalg::{cholesky, cholesky_solve};
use crate::dynamics::{compute_joint_jacobians, frame_placement, rnea};
use crate::model::{Data, Model, ModelError, NO_PARENT};
use crate::spatial::{Inertia, Motion, Se3};
use strider_shared::{MAX_FEET, MAX_JOINTS};

/// The desired acceleration `a_des` (length `nv`) for the measured `q`, `v`.
pub fn desired_acceleration<const NV: usize>(config: &ControlConfig, r: &Reference, q: &[f32; NV], v: &[f32; NV], a: &mut [f32; NV]) {
    let g = |x: &[f32; NV], k: usize| x.get(k).copied().unwrap_or(0.0);
    let base = [
        0.0,
        0.0,
        0.0,
        -config.base_kp * g(q, 3) - config.base_kd * g(v, 3),
        -config.base_kp * g(q, 4) - config.base_kd * g(v, 4),
        -config.base_kd * g(v, 5),
    ];
    for (o, b) in a.iter_mut().zip(base) {
        *o = b;
    }
    let refs = r.q.iter().zip(r.qd.iter().zip(r.qdd.iter()));
    let meas = q.iter().skip(6).zip(v.iter().skip(6));
    for (o, ((qm, vm), (qr, (qdr, qddr)))) in a.iter_mut().skip(6).zip(meas.zip(refs)).take(r.n) {
        *o = qddr + config.ct_kp * (qr - qm) + config.ct_kd * (qdr - vm);
    }
}

/// World placements `data.o_m_i` from the joint placements `data.li_m_i`
/// that [`rnea`] leaves (parents come before children).
pub fn placements_from_rnea<const NB: usize, const NV: usize>(model: &Model<f32, NB, NV>, data: &mut Data<f32, NB, NV>) {
    for (i, b) in model.bodies.iter().enumerate() {
        let parent = if b.parent == NO_PARENT { Some(Se3::identity()) } else { data.o_m_i.get(b.parent).copied() };
        if let (Some(p), Some(li), Some(o)) = (parent, data.li_m_i.get(i).copied(), data.o_m_i.get_mut(i)) {
            *o = p.compose(&li);
        }
    }
}

/// Feet in contact (bit `i` of `contacts` for foot frame `foot_frames[i]`)
/// and their world points, after the placements are known.
pub fn contact_points<const NB: usize, const NV: usize>(
    model: &Model<f32, NB, NV>,
    data: &Data<f32, NB, NV>,
    foot_frames: &[usize],
    contacts: u8,
    out: &mut [FootPoint; MAX_FEET],
) -> Result<usize, ModelError> {
    let mut n = 0;
    for (i, &frame) in foot_frames.iter().enumerate().take(MAX_FEET) {
        if contacts & (1 << i) == 0 {
            continue;
        }
        let body = model.frames.get(frame).ok_or(ModelError::NoSuchFrame)?.body;
        let point = frame_placement(model, data, frame)?.trans;
        if let Some(o) = out.get_mut(n) {
            *o = FootPoint { foot: i, body, point };
            n += 1;
        }
    }
    Ok(n)
}

/// Two foot points closer than this are one point; a foot farther than this
/// from the line through two others makes the feet span a plane, m.
const SAME_POINT_M: f32 = 1e-3;

/// The base motions (Bryant-base coordinates, into `out`, their count
/// returned) that leave every foot point of `feet` in place, after
/// [`compute_joint_jacobians`]. As world twists `ξ = (v, ω)` (velocity at the
/// world origin and angular velocity), a point `p` moves at `v + ω × p`:
///
/// * no foot: all six base coordinates;
/// * one point `p`: the rotations about it, `(p × e_i, e_i)`;
/// * points on one line through `p` along `u`: `(p × u, u)`;
/// * points spanning a plane: none.
///
/// Each twist is mapped to the base's coordinates through its columns `S_b`
/// (`n = (S_bᵀ S_b)⁻¹ S_bᵀ ξ`; `S_b` is invertible away from the Bryant
/// angles' singularity at a pitch of ±90°, where this is an error).
pub fn free_directions<const NB: usize, const NV: usize>(data: &Data<f32, NB, NV>, feet: &[FootPoint], out: &mut [[f32; 6]; 6]) -> Result<usize, ModelError> {
    use crate::spatial::Vec3;
    let Some(first) = feet.first() else {
        for (i, row) in out.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = if i == j { 1.0 } else { 0.0 };
            }
        }
        return Ok(6);
    };
    let p = first.point;
    let far = feet.iter().map(|f| f.point).fold(p, |best, x| if (x - p).norm() > (best - p).norm() { x } else { best });
    let mut twists = [Motion::zeros(); 3];
    let count = if (far - p).norm() < SAME_POINT_M {
        let axes = [Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.0, 1.0)];
        for (t, e) in twists.iter_mut().zip(axes) {
            *t = Motion::new(p.cross(e), e);
        }
        3
    } else {
        let u = (far - p).scale(1.0 / (far - p).norm());
        let off_line = feet.iter().any(|f| {
            let d = f.point - p;
            (d - u.scale(d.dot(u))).norm() > SAME_POINT_M
        });
        if off_line {
            return Ok(0);
        }
        if let Some(t) = twists.first_mut() {
            *t = Motion::new(p.cross(u), u);
        }
        1
    };
    let col = |c: usize| data.o_s.get(c).copied().unwrap_or(Motion::zeros());
    let mdot = |x: &Motion<f32>, y: &Motion<f32>| x.lin.dot(y.lin) + x.ang.dot(y.ang);
    let mut sts = [[0.0f32; 6]; 6];
    for (c, row) in sts.iter_mut().enumerate() {
        for (d, x) in row.iter_mut().enumerate() {
            *x = mdot(&col(c), &col(d));
        }
    }
    cholesky(&mut sts, 6)?;
    for (o, t) in out.iter_mut().zip(twists.iter()).take(count) {
        for (c, x) in o.iter_mut().enumerate() {
            *x = mdot(&col(c), t);
        }
        cholesky_solve(&sts, 6, o);
    }
    Ok(count)
}

/// The correction `δ` of the base's desired acceleration (the first six of
/// `a_des`, Bryant-base coordinates) that makes it the acceleration the
/// joints' `a_des` implies through the feet in contact and the base's own
/// dynamics.
///
/// After [`rnea`] with `a_des`, [`placements_from_rnea`] and
/// [`compute_joint_jacobians`], with `b` the base rows of RNEA's `τ` and
/// the subtrees' [`composite_inertias`] (the first, the root's, is the whole
/// robot's).
///
/// 1. The feet: a stance foot must not accelerate, `J_k,base δ = −r_k`, with
///    `r_k` the classical acceleration (world axes, m/s²) of foot point `k`
///    under `a_des`, read from RNEA's body accelerations (which carry `−g`,
///    added back here). `N` ([`free_directions`]) spans the base motions
///    that leave every stance foot in place, and `δ_f` is the least-squares
///    solution of these rows without a part along `N`.
/// 2. The free directions get the base's own dynamics: the contact forces
///    cannot push along them (`Nᵀ J_bᵀ λ = (J_b N)ᵀ λ = 0`), so the unactuated
///    base rows `M_bb δ + b = J_bᵀ λ` give `(Nᵀ M_bb N) α = −Nᵀ (M_bb δ_f +
///    b)`, with `M_bb` the base block of the mass matrix (the robot's
///    composite inertia moved by the base's columns), and `δ = δ_f + N α`.
///
/// By the number of feet: three or more (not in a line) fix the base; two
/// leave the roll about the line through them to the dynamics (their
/// acceleration along that line is the joints' alone and stays); one leaves
/// the rotations about the foot; in flight the dynamics give all of it. So a
/// state on the plan gets the plan's base acceleration and the plan's
/// torques.
///
/// Why: the table holds only the joints' references. A base asked to stay
/// level (`base_kp`) while the stance joints follow a plan in which the
/// torso rolls and pitches is a contradiction that the ground settles; in
/// the emulator the optimized trots left the gait 0.38 s in that way (tenth
/// session).
pub fn contact_consistent_base<const NB: usize, const NV: usize>(
    model: &Model<f32, NB, NV>,
    data: &Data<f32, NB, NV>,
    feet: &[FootPoint],
    b: &[f32; 6],
    composite: &[Inertia<f32>; NB],
    null_level: f32,
) -> Result<[f32; 6], ModelError> {
    let z = crate::spatial::Vec3::zeros();
    // 1. G = Σ J_kᵀ J_k and g = −Σ J_kᵀ r_k over the feet
    let mut gm = [[0.0f32; 6]; 6];
    let mut g = [0.0f32; 6];
    for f in feet.iter().take(MAX_FEET) {
        let (m, v, acc) = match (data.o_m_i.get(f.body), data.v.get(f.body), data.a_gf.get(f.body)) {
            (Some(m), Some(v), Some(acc)) => (m, v, acc),
            _ => return Err(ModelError::NoSuchFrame),
        };
        let p = m.rot.tr_mul_vec(f.point - m.trans);
        let om = v.ang;
        let local = acc.lin + acc.ang.cross(p) + om.cross(v.lin + om.cross(p));
        let r = m.rot.mul_vec(local) + model.gravity;
        let mut jb = [z; 6];
        point_columns(model, data, f.body, f.point, |c, lin, _| {
            if let Some(x) = jb.get_mut(c) {
                *x = lin;
            }
        });
        for ((row, gc), jc) in gm.iter_mut().zip(g.iter_mut()).zip(jb.iter()) {
            *gc -= jc.dot(r);
            for (x, jd) in row.iter_mut().zip(jb.iter()) {
                *x += jc.dot(*jd);
            }
        }
    }
    let dot = |x: &[f32; 6], y: &[f32; 6]| x.iter().zip(y.iter()).map(|(a, b)| a * b).sum::<f32>();
    let mut free = [[0.0f32; 6]; 6];
    let m = free_directions(data, feet, &mut free)?;
    // δ_f = G⁺ g, the least-squares solution of the feet's rows without a
    // part in the free directions: G is singular exactly there (one or two
    // feet), and G + s N Nᵀ is not, and equals G on G's range.
    let scale = gm.iter().enumerate().filter_map(|(c, r)| r.get(c)).fold(0.0f32, |m, x| m.max(*x));
    let mut delta = [0.0f32; 6];
    if scale > 0.0 && scale.is_finite() {
        let mut l = gm;
        for n in free.iter().take(m) {
            for (row, ni) in l.iter_mut().zip(n.iter()) {
                for (x, nj) in row.iter_mut().zip(n.iter()) {
                    *x += scale * ni * nj;
                }
            }
        }
        cholesky(&mut l, 6)?;
        delta = g;
        cholesky_solve(&l, 6, &mut delta);
    }
    if m == 0 {
        return Ok(delta);
    }
    // 2. the free directions from the base rows: M_bb from the composite inertia
    let total = composite.first().copied().unwrap_or(Inertia::zeros());
    let cols = |c: usize| data.o_s.get(c).copied().unwrap_or(Motion::zeros());
    let mut mbb = [[0.0f32; 6]; 6];
    for (c, row) in mbb.iter_mut().enumerate() {
        let f = total.mul_motion(&cols(c));
        for (d, x) in row.iter_mut().enumerate() {
            *x = cols(d).dot(&f);
        }
    }
    let mul = |x: &[f32; 6]| {
        let mut y = [0.0f32; 6];
        for (o, row) in y.iter_mut().zip(mbb.iter()) {
            *o = dot(row, x);
        }
        y
    };
    let mut h = [[0.0f32; 6]; 6];
    let mut rhs = [0.0f32; 6];
    let md = mul(&delta);
    let force: [f32; 6] = core::array::from_fn(|c| md.get(c).copied().unwrap_or(0.0) + b.get(c).copied().unwrap_or(0.0));
    for (i, (hi, ri)) in h.iter_mut().zip(rhs.iter_mut()).enumerate().take(m) {
        let ni = free.get(i).copied().unwrap_or([0.0; 6]);
        let mni = mul(&ni);
        for (j, x) in hi.iter_mut().enumerate().take(m) {
            *x = dot(&free.get(j).copied().unwrap_or([0.0; 6]), &mni);
        }
        *ri = -dot(&ni, &force);
    }
    cholesky(&mut h, m)?;
    cholesky_solve(&h, m, &mut rhs);
    let keep = 1.0 - null_level.clamp(0.0, 1.0);
    for (n, alpha) in free.iter().zip(rhs.iter()).take(m) {
        for (d, x) in delta.iter_mut().zip(n.iter()) {
            *d += keep * alpha * x;
        }
    }
    Ok(delta)
}

/// The composite inertia of each body's subtree, in world axes, after
/// [`placements_from_rnea`] (parents come before children).
pub fn composite_inertias<const NB: usize, const NV: usize>(model: &Model<f32, NB, NV>, data: &Data<f32, NB, NV>, out: &mut [Inertia<f32>; NB]) {
    for ((o, b), m) in out.iter_mut().zip(model.bodies.iter()).zip(data.o_m_i.iter()) {
        *o = b.inertia.transform_to_parent(m);
    }
    for (i, b) in model.bodies.iter().enumerate().rev() {
        if b.parent == NO_PARENT {
            continue;
        }
        if let Some(c) = out.get(i).copied() {
            if let Some(p) = out.get_mut(b.parent) {
                *p = p.add(&c);
            }
        }
    }
}

/// `data.tau += M[:, 0..6] δ` for a change `δ` of the base's acceleration:
/// row `k` of joint `i` gets `S_kᵀ I_c,i ξ`, with `ξ = Σ_c δ_c S_c` the base
/// columns' world twist and `I_c,i` the composite inertia of `i`'s subtree.
pub fn add_base_columns<const NB: usize, const NV: usize>(model: &Model<f32, NB, NV>, data: &mut Data<f32, NB, NV>, composite: &[Inertia<f32>; NB], delta: &[f32; 6]) {
    let mut xi = Motion::zeros();
    for (s, d) in data.o_s.iter().zip(delta.iter()) {
        xi += s.scale(*d);
    }
    for (b, ic) in model.bodies.iter().zip(composite.iter()) {
        let f = ic.mul_motion(&xi);
        for k in b.idx_v..b.idx_v + b.nv() {
            if let (Some(s), Some(t)) = (data.o_s.get(k), data.tau.get_mut(k)) {
                *t += s.dot(&f);
            }
        }
    }
}

/// The computed-torque joint torques (N·m, first `r.n`) into `tau`, and the
/// contact forces. Leaves in `data`: RNEA's results, `o_m_i`, `o_s`.
#[allow(clippy::too_many_arguments)]
pub fn computed_torque<const NB: usize, const NV: usize>(
    model: &Model<f32, NB, NV>,
    data: &mut Data<f32, NB, NV>,
    config: &ControlConfig,
    r: &Reference,
    q: &[f32; NV],
    v: &[f32; NV],
    foot_frames: &[usize],
    tau: &mut [f32; MAX_JOINTS],
) -> Result<ContactForces, ModelError> {
    let mut a = [0.0f32; NV];
    desired_acceleration(config, r, q, v, &mut a);
    let nv = model.nv();
    let (qs, vs, as_) = (q.get(..nv).unwrap_or(&[]), v.get(..nv).unwrap_or(&[]), a.get(..nv).unwrap_or(&[]));
    rnea(model, data, qs, Some(vs), Some(as_))?;
    placements_from_rnea(model, data);
    compute_joint_jacobians(model, data);
    let mut feet = [FootPoint { foot: 0, body: 0, point: crate::spatial::Vec3::zeros() }; MAX_FEET];
    let k = contact_points(model, data, foot_frames, r.contacts, &mut feet)?;
    if config.ct_base == BaseAcceleration::ContactConsistent {
        let mut b = [0.0f32; 6];
        for (o, t) in b.iter_mut().zip(data.tau.iter()) {
            *o = *t;
        }
        let mut composite = [Inertia::zeros(); NB];
        composite_inertias(model, data, &mut composite);
        let delta = contact_consistent_base(model, data, feet.get(..k).unwrap_or(&[]), &b, &composite, config.base_null_level)?;
        // τ is linear in the acceleration: τ += M[:, base] δ, the base's
        // columns of M from the subtrees' composite inertias (instead of a
        // second RNEA pass)
        add_base_columns(model, data, &composite, &delta);
    }
    let mut full = data.tau;
    let mut b = [0.0f32; 6];
    for (o, t) in b.iter_mut().zip(full.iter()) {
        *o = *t;
    }
    let forces = solve_and_apply(model, data, feet.get(..k).unwrap_or(&[]), &b, config.force_regularization, &mut full)?;
    let pd = config.ct_joint_pd;
    let refs = r.q.iter().zip(r.qd.iter()).zip(r.kp.iter().zip(r.kd.iter()));
    let meas = q.iter().skip(6).zip(v.iter().skip(6));
    for ((o, t), ((qm, vm), ((qr, qdr), (kp, kd)))) in tau.iter_mut().zip(full.iter().skip(6)).zip(meas.zip(refs)).take(r.n) {
        *o = *t + pd * (kp * (qr - qm) + kd * (qdr - vm));
    }
    Ok(forces)
}
