//! Errors of model construction and of algorithm inputs.

/// Everything that can go wrong building a model or calling an algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ModelError {
    /// More bodies than the model's capacity `NB`.
    TooManyBodies,
    /// More velocity degrees of freedom than the capacity `NV`.
    TooManyDofs,
    /// More operational frames than the capacity ([`super::MAX_FRAMES`]).
    TooManyFrames,
    /// A parent index that is not an existing body (a parent after its child).
    ParentAfterChild,
    /// Bodies not added in depth-first order (a subtree would not be contiguous).
    NotDepthFirst,
    /// A body or frame refers to a body that does not exist.
    NoSuchBody,
    /// A frame index that does not exist.
    NoSuchFrame,
    /// A body inertia that is not positive definite (or not finite).
    InertiaNotPositiveDefinite,
    /// A joint axis of zero length or not finite.
    BadAxis,
    /// A placement that is not finite or whose rotation is not orthonormal.
    BadPlacement,
    /// A name longer than the fixed name capacity.
    NameTooLong,
    /// `q` has the wrong length (must be `model.nq()`).
    WrongConfigurationSize,
    /// `v`, `a` or `tau` has the wrong length (must be `model.nv()`).
    WrongVelocitySize,
    /// A matrix that should be positive definite is not (a singular joint
    /// space inertia, or contacts that are not independent).
    Singular,
    /// More contact constraint rows than the contact capacity.
    TooManyContacts,
    /// An input that is NaN or infinite.
    NotFinite,
    /// A joint armature that is negative, not finite, or on a joint without
    /// a drive (spherical, planar, free-flyer).
    BadArmature,
}

impl core::fmt::Display for ModelError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let s = match self {
            ModelError::TooManyBodies => "more bodies than the model capacity",
            ModelError::TooManyDofs => "more degrees of freedom than the model capacity",
            ModelError::TooManyFrames => "more frames than the frame capacity",
            ModelError::ParentAfterChild => "a parent body must be added before its child",
            ModelError::NotDepthFirst => "bodies must be added in depth-first order",
            ModelError::NoSuchBody => "no such body",
            ModelError::NoSuchFrame => "no such frame",
            ModelError::InertiaNotPositiveDefinite => "body inertia is not positive definite",
            ModelError::BadAxis => "joint axis is zero or not finite",
            ModelError::BadPlacement => "placement is not finite or not a rotation",
            ModelError::NameTooLong => "name longer than the name capacity",
            ModelError::WrongConfigurationSize => "configuration vector q has the wrong length",
            ModelError::WrongVelocitySize => "velocity-sized vector has the wrong length",
            ModelError::Singular => "matrix is singular (not positive definite)",
            ModelError::TooManyContacts => "more contact rows than the contact capacity",
            ModelError::NotFinite => "input is not finite",
            ModelError::BadArmature => "joint armature is negative, not finite, or on a joint without a drive",
        };
        f.write_str(s)
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ModelError {}
