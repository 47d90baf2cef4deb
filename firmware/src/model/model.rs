//! The constant robot model.

use super::{Frame, Joint, ModelError, MAX_JOINT_NQ, MAX_JOINT_NV};
use crate::scalar::Real;
use crate::spatial::{Inertia, Se3, Vec3};
use heapless::Vec;

/// A fixed-capacity name (bodies, joints, frames): at most 32 bytes of UTF-8.
pub type Name = heapless::String<32>;

/// The parent index of a root body (attached to the world).
pub const NO_PARENT: usize = usize::MAX;

/// The frame capacity of every model: operational frames (feet, sensors and
/// the links of merged fixed joints). 48 frames cost about 4 KiB in `f32`.
pub const MAX_FRAMES: usize = 48;

/// One moving body of the tree and the joint that connects it to its parent.
#[derive(Clone, Debug, PartialEq)]
pub struct Body<T> {
    /// The joint's name (also the body's, in Pinocchio's sense).
    pub name: Name,
    /// The parent body, or [`NO_PARENT`] for a root attached to the world.
    pub parent: usize,
    /// The joint type.
    pub joint: Joint<T>,
    /// The joint frame's placement in the parent body frame (or in the world).
    pub placement: Se3<T>,
    /// The body's spatial inertia in its own frame (including merged fixed bodies).
    pub inertia: Inertia<T>,
    /// Index of the joint's first coordinate in `q`.
    pub idx_q: usize,
    /// Index of the joint's first coordinate in `v`.
    pub idx_v: usize,
    /// Lower position limits (first `nq` entries used).
    pub lower: [T; MAX_JOINT_NQ],
    /// Upper position limits (first `nq` entries used).
    pub upper: [T; MAX_JOINT_NQ],
    /// Effort limits, N·m or N (first `nv` entries used).
    pub effort: [T; MAX_JOINT_NV],
    /// Velocity limits, rad/s or m/s (first `nv` entries used).
    pub velocity: [T; MAX_JOINT_NV],
    /// Number of velocity dofs in this body's subtree, itself included.
    pub nv_subtree: usize,
}

impl<T: Real> Body<T> {
    /// Number of configuration coordinates of the joint.
    #[inline(always)]
    pub fn nq(&self) -> usize {
        self.joint.nq()
    }
    /// Number of velocity coordinates of the joint.
    #[inline(always)]
    pub fn nv(&self) -> usize {
        self.joint.nv()
    }
}

/// A rigid multibody tree with at most `NB` moving bodies and `NV` velocity dofs.
///
/// Build it with [`Model::new`], [`Model::add_body`], [`Model::add_fixed_body`]
/// and [`Model::add_frame`]; every check happens there, so algorithms can trust
/// the indices. Bodies must be added in depth-first order (each body's parent is
/// on the path from the last added body to the root), as Pinocchio orders them:
/// then every subtree is a contiguous range of bodies and of velocity indices.
#[derive(Clone, Debug, PartialEq)]
pub struct Model<T, const NB: usize, const NV: usize> {
    /// The bodies, in depth-first order.
    pub bodies: Vec<Body<T>, NB>,
    /// Operational frames (at most [`MAX_FRAMES`]).
    pub frames: Vec<Frame<T>, MAX_FRAMES>,
    /// Gravity in the world frame (m/s²), `(0, 0, -9.81)` by default.
    pub gravity: Vec3<T>,
    /// The model's name.
    pub name: Name,
    /// The joints' armature in `v` order ([`Model::armature`]).
    armature: [T; NV],
    nq: usize,
    nv: usize,
}

fn name_from(s: &str) -> Result<Name, ModelError> {
    let mut n = Name::new();
    n.push_str(s).map_err(|_| ModelError::NameTooLong)?;
    Ok(n)
}

fn rotation_ok<T: Real>(x: &Se3<T>) -> bool {
    if !x.is_finite() {
        return false;
    }
    let rtr = x.rot.tr_mul_mat(&x.rot);
    let e = (rtr - crate::spatial::Mat3::identity()).amax();
    e < T::from_f64(1e-6) && x.rot.det() > T::zero()
}

impl<T: Real, const NB: usize, const NV: usize> Model<T, NB, NV> {
    /// An empty model with standard gravity.
    pub fn new(name: &str) -> Result<Self, ModelError> {
        Ok(Model {
            bodies: Vec::new(),
            frames: Vec::new(),
            gravity: Vec3::new(T::zero(), T::zero(), T::from_f64(-9.81)),
            name: name_from(name)?,
            armature: [T::zero(); NV],
            nq: 0,
            nv: 0,
        })
    }
    /// Configuration dimension.
    #[inline(always)]
    pub fn nq(&self) -> usize {
        self.nq
    }
    /// Velocity dimension (degrees of freedom).
    #[inline(always)]
    pub fn nv(&self) -> usize {
        self.nv
    }
    /// Number of moving bodies.
    #[inline(always)]
    pub fn nbodies(&self) -> usize {
        self.bodies.len()
    }
    /// Total mass (kg).
    pub fn total_mass(&self) -> T {
        self.bodies.iter().fold(T::zero(), |m, b| m + b.inertia.mass)
    }
    /// Index of the body whose joint has this name.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name.as_str() == name)
    }
    /// Index of the frame with this name.
    pub fn frame_index(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name.as_str() == name)
    }

    /// Add a moving body below `parent` (`None`: attached to the world) through
    /// `joint`, whose frame sits at `placement` in the parent body frame. The
    /// body's `inertia` is in its own (child) frame and must be positive
    /// definite. Limits start unbounded (±∞ positions, efforts, velocities).
    /// Returns the body's index.
    pub fn add_body(
        &mut self,
        name: &str,
        parent: Option<usize>,
        joint: Joint<T>,
        placement: Se3<T>,
        inertia: Inertia<T>,
    ) -> Result<usize, ModelError> {
        let idx = self.bodies.len();
        if idx >= NB {
            return Err(ModelError::TooManyBodies);
        }
        if self.nv + joint.nv() > NV {
            return Err(ModelError::TooManyDofs);
        }
        let parent_idx = match parent {
            Some(p) if p >= idx => return Err(ModelError::ParentAfterChild),
            Some(p) => {
                // depth-first: p must be an ancestor-or-self of the last body
                let mut k = idx.wrapping_sub(1);
                let mut on_path = false;
                while k != NO_PARENT {
                    if k == p {
                        on_path = true;
                        break;
                    }
                    k = self.bodies.get(k).map(|b| b.parent).unwrap_or(NO_PARENT);
                }
                if !on_path {
                    return Err(ModelError::NotDepthFirst);
                }
                p
            }
            None => NO_PARENT,
        };
        if !joint.axes_ok() {
            return Err(ModelError::BadAxis);
        }
        if !rotation_ok(&placement) {
            return Err(ModelError::BadPlacement);
        }
        if !inertia.is_positive_definite() {
            return Err(ModelError::InertiaNotPositiveDefinite);
        }
        let inf = T::from_f64(f64::INFINITY);
        let body = Body {
            name: name_from(name)?,
            parent: parent_idx,
            joint,
            placement,
            inertia,
            idx_q: self.nq,
            idx_v: self.nv,
            lower: [-inf; MAX_JOINT_NQ],
            upper: [inf; MAX_JOINT_NQ],
            effort: [inf; MAX_JOINT_NV],
            velocity: [inf; MAX_JOINT_NV],
            nv_subtree: joint.nv(),
        };
        self.bodies.push(body).map_err(|_| ModelError::TooManyBodies)?;
        self.nq += joint.nq();
        self.nv += joint.nv();
        let mut k = parent_idx;
        while let Some(b) = self.bodies.get_mut(k) {
            b.nv_subtree += joint.nv();
            k = b.parent;
        }
        Ok(idx)
    }

    /// Merge a body attached by a fixed joint into `parent`: its inertia (given
    /// in its own frame, placed at `placement` in the parent body frame) is
    /// added to the parent's, and a frame of that name is created. A fixed
    /// body may be massless, a point mass, or a massless rotational inertia
    /// (any positive-semidefinite inertia). Returns the new frame's index.
    pub fn add_fixed_body(
        &mut self,
        name: &str,
        parent: usize,
        placement: Se3<T>,
        inertia: Inertia<T>,
    ) -> Result<usize, ModelError> {
        if !rotation_ok(&placement) {
            return Err(ModelError::BadPlacement);
        }
        if !inertia.is_positive_semidefinite() {
            return Err(ModelError::InertiaNotPositiveDefinite);
        }
        let frame = self.add_frame(name, parent, placement)?;
        if let Some(b) = self.bodies.get_mut(parent) {
            b.inertia = b.inertia.add(&inertia.transform_to_parent(&placement));
        }
        Ok(frame)
    }

    /// Add an operational frame at `placement` in body `body`'s frame.
    pub fn add_frame(&mut self, name: &str, body: usize, placement: Se3<T>) -> Result<usize, ModelError> {
        if body >= self.bodies.len() {
            return Err(ModelError::NoSuchBody);
        }
        if !rotation_ok(&placement) {
            return Err(ModelError::BadPlacement);
        }
        let idx = self.frames.len();
        self.frames
            .push(Frame { name: name_from(name)?, body, placement })
            .map_err(|_| ModelError::TooManyFrames)?;
        Ok(idx)
    }

    /// Set the limits of body `body`'s joint (slices of length `nq`, `nq`,
    /// `nv`, `nv`; extra entries are ignored).
    pub fn set_limits(
        &mut self,
        body: usize,
        lower: &[T],
        upper: &[T],
        effort: &[T],
        velocity: &[T],
    ) -> Result<(), ModelError> {
        let b = self.bodies.get_mut(body).ok_or(ModelError::NoSuchBody)?;
        for (d, s) in b.lower.iter_mut().zip(lower) {
            *d = *s;
        }
        for (d, s) in b.upper.iter_mut().zip(upper) {
            *d = *s;
        }
        for (d, s) in b.effort.iter_mut().zip(effort) {
            *d = *s;
        }
        for (d, s) in b.velocity.iter_mut().zip(velocity) {
            *d = *s;
        }
        Ok(())
    }

    /// Set the armature of body `body`'s joint (a slice of length `nv`,
    /// kg·m² for a rotation, kg for a translation; extra entries are
    /// ignored). Every entry must be finite and not negative, and only the
    /// joints a drive turns take one: revolute, prismatic and universal
    /// joints (not spherical, planar or free-flyer joints, whose rows the
    /// floating-base solvers treat as one rigid composite).
    pub fn set_armature(&mut self, body: usize, armature: &[T]) -> Result<(), ModelError> {
        let b = self.bodies.get(body).ok_or(ModelError::NoSuchBody)?;
        let (iv, nv) = (b.idx_v, b.joint.nv());
        if armature.iter().take(nv).any(|a| !a.is_finite() || *a < T::zero()) {
            return Err(ModelError::BadArmature);
        }
        if nv > 2 && armature.iter().take(nv).any(|a| *a != T::zero()) {
            return Err(ModelError::BadArmature);
        }
        let dst = self.armature.get_mut(iv..iv + nv).ok_or(ModelError::TooManyDofs)?;
        for (d, s) in dst.iter_mut().zip(armature) {
            *d = *s;
        }
        Ok(())
    }

    /// Set the same armature `armature` (kg·m² or kg) on every dof of every
    /// driven joint (revolute, prismatic, universal): one motor and gear per
    /// actuated coordinate. The base's joint is left alone.
    pub fn set_drive_armature(&mut self, armature: T) -> Result<(), ModelError> {
        for b in 0..self.bodies.len() {
            if self.bodies.get(b).is_some_and(|x| x.nv() <= 2) {
                self.set_armature(b, &[armature; MAX_JOINT_NV])?;
            }
        }
        Ok(())
    }

    /// The joints' armature (kg·m² or kg) in `v` order, length `nv`, zero by
    /// default: the inertia of each coordinate's drive as that coordinate
    /// sees it, a geared motor's rotor `J_rotor·N²`. It adds to the diagonal
    /// of `M(q)`, as Pinocchio's `Model::armature` does: the rotor turns with
    /// the joint's relative rate, and its gyroscopic and carrier terms are
    /// neglected. Set it with [`Model::set_armature`].
    #[inline(always)]
    pub fn armature(&self) -> &[T] {
        self.armature.get(..self.nv).unwrap_or(&[])
    }

    /// Whether any joint has a nonzero armature.
    pub fn has_armature(&self) -> bool {
        self.armature().iter().any(|a| *a != T::zero())
    }

    /// The same model with another scalar type (values through `f64`) and
    /// other capacities `NB2` bodies, `NV2` dofs; an error if it does not
    /// fit (the host's models have larger capacities than a controller of
    /// one robot needs).
    pub fn cast_into<U: Real, const NB2: usize, const NV2: usize>(&self) -> Result<Model<U, NB2, NV2>, ModelError> {
        if self.nv > NV2 {
            return Err(ModelError::TooManyDofs);
        }
        let wide: Model<U, NB, NV> = self.cast();
        let mut bodies = Vec::new();
        for b in wide.bodies {
            bodies.push(b).map_err(|_| ModelError::TooManyBodies)?;
        }
        let mut armature = [U::zero(); NV2];
        for (o, a) in armature.iter_mut().zip(wide.armature.iter()) {
            *o = *a;
        }
        Ok(Model { bodies, frames: wide.frames, gravity: wide.gravity, name: wide.name, armature, nq: wide.nq, nv: wide.nv })
    }

    /// The same model with another scalar type (values through `f64`).
    pub fn cast<U: Real>(&self) -> Model<U, NB, NV> {
        let mut bodies = Vec::new();
        for b in self.bodies.iter() {
            let c = |a: &[T; MAX_JOINT_NQ]| a.map(|x| U::from_f64(x.to_f64()));
            let cv = |a: &[T; MAX_JOINT_NV]| a.map(|x| U::from_f64(x.to_f64()));
            let nb = Body {
                name: b.name.clone(),
                parent: b.parent,
                joint: b.joint.cast(),
                placement: cast_se3(&b.placement),
                inertia: b.inertia.cast(),
                idx_q: b.idx_q,
                idx_v: b.idx_v,
                lower: c(&b.lower),
                upper: c(&b.upper),
                effort: cv(&b.effort),
                velocity: cv(&b.velocity),
                nv_subtree: b.nv_subtree,
            };
            // capacity is the same as ours, so this cannot fail
            let _ = bodies.push(nb);
        }
        let mut frames = Vec::new();
        for f in self.frames.iter() {
            let _ = frames.push(Frame { name: f.name.clone(), body: f.body, placement: cast_se3(&f.placement) });
        }
        Model {
            bodies,
            frames,
            gravity: self.gravity.cast(),
            name: self.name.clone(),
            armature: self.armature.map(|x| U::from_f64(x.to_f64())),
            nq: self.nq,
            nv: self.nv,
        }
    }

    /// Check `q` (length `nq`) and the optional `v`, `a` (length `nv`; `None`
    /// reads as the zero vector `zeros`) of the kinematic recursions; returns
    /// `v` and `a` as slices.
    #[inline]
    pub fn check_qva<'a>(
        &self,
        q: &[T],
        v: Option<&'a [T]>,
        a: Option<&'a [T]>,
        zeros: &'a [T; NV],
    ) -> Result<(&'a [T], &'a [T]), ModelError> {
        if q.len() != self.nq {
            return Err(ModelError::WrongConfigurationSize);
        }
        let z = zeros.get(..self.nv).ok_or(ModelError::TooManyDofs)?;
        let (v, a) = (v.unwrap_or(z), a.unwrap_or(z));
        if v.len() != self.nv || a.len() != self.nv {
            return Err(ModelError::WrongVelocitySize);
        }
        Ok((v, a))
    }
    /// Check that `q` has length `nq`, `v` length `nv`.
    #[inline]
    pub fn check_qv(&self, q: &[T], v: &[T]) -> Result<(), ModelError> {
        if q.len() != self.nq {
            return Err(ModelError::WrongConfigurationSize);
        }
        if v.len() != self.nv {
            return Err(ModelError::WrongVelocitySize);
        }
        Ok(())
    }
}

/// Convert a placement's scalar type through `f64` values.
pub fn cast_se3<T: Real, U: Real>(x: &Se3<T>) -> Se3<U> {
    let mut r = crate::spatial::Mat3::<U>::zeros();
    for (ro, ri) in r.m.iter_mut().zip(x.rot.m.iter()) {
        for (o, i) in ro.iter_mut().zip(ri.iter()) {
            *o = U::from_f64(i.to_f64());
        }
    }
    Se3::new(r, x.trans.cast())
}
