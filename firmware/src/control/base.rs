//! Converting a quaternion free-flyer state (the simulator's, Pinocchio's) to
//! the Bryant-angle base of [`super::Measurement`].

use crate::spatial::{Mat3, Vec3};

/// Bryant angles `(φ, θ, ψ)` with `R = Rx(φ) Ry(θ) Rz(ψ)` of a rotation.
pub fn bryant_from_rotation(r: &Mat3<f32>) -> [f32; 3] {
    let m = &r.m;
    let g = |i: usize, j: usize| m.get(i).and_then(|row| row.get(j)).copied().unwrap_or(0.0);
    // R = Rx Ry Rz: R[0][2] = sin θ, R[1][2] = −sin φ cos θ, R[2][2] = cos φ cos θ,
    // R[0][1] = −cos θ sin ψ, R[0][0] = cos θ cos ψ
    let theta = libm::asinf(g(0, 2).clamp(-1.0, 1.0));
    let phi = libm::atan2f(-g(1, 2), g(2, 2));
    let psi = libm::atan2f(-g(0, 1), g(0, 0));
    [phi, theta, psi]
}

/// The base part of a Bryant measurement, `(q[0..6], v[0..6])`, from a
/// quaternion free-flyer `q = [x, y, z, qx, qy, qz, qw]` and its velocity
/// `v = [linear; angular]` in the base frame: position unchanged, `ṗ = R
/// v_lin`, and the Bryant rates solving `ω = c₁ φ̇ + c₂ θ̇ + c₃ ψ̇` (the
/// columns of [`crate::model::Joint::FreeFlyerBryant`]'s subspace).
pub fn bryant_base_from_quaternion(q: &[f32; 7], v: &[f32; 6]) -> ([f32; 6], [f32; 6]) {
    let [x, y, z, qx, qy, qz, qw] = *q;
    let r = Mat3::from_quaternion(qx, qy, qz, qw);
    let [phi, theta, psi] = bryant_from_rotation(&r);
    let pd = r.mul_vec(Vec3::new(v[0], v[1], v[2]));
    let w = Vec3::new(v[3], v[4], v[5]);
    // c1 = (Ry Rz)ᵀ e_x, c2 = Rzᵀ e_y, c3 = e_z (child-frame axes)
    let ryz = Mat3::rot_y(theta).mul_mat(&Mat3::rot_z(psi));
    let (c1, c2, c3) = (ryz.row(0), Mat3::rot_z(psi).row(1), Vec3::new(0.0, 0.0, 1.0));
    let e = Mat3::from_cols(c1, c2, c3);
    let det = e.det();
    let rates = if det.abs() > 1e-9 {
        // Cramer's rule on E · rates = ω
        let r = e.adjugate().mul_vec(w).scale(1.0 / det);
        [r.x, r.y, r.z]
    } else {
        [0.0; 3]
    };
    ([x, y, z, phi, theta, psi], [pd.x, pd.y, pd.z, rates[0], rates[1], rates[2]])
}
