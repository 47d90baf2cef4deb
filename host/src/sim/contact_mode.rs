//! The discrete state of each foot: free, sticking or sliding, and what the
//! simulator knows about it (anchor, force, sliding direction).

use serde::Serialize;
use strider_firmware::dynamics::ContactKind;

/// What a foot is doing.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum ContactMode {
    /// In the air (no constraint, no force).
    Free,
    /// On the ground and not sliding: a bilateral constraint (3 rows for a
    /// point foot, 6 for a flat foot) whose force must stay in the friction
    /// cone with a positive normal part (eq. 5).
    Stick,
    /// On the ground and sliding (eq. 5 violated): the normal constraint is
    /// kept, the tangential force is Coulomb friction `μ F_n` opposing the
    /// sliding velocity.
    Slip,
}

/// A foot of the robot: an operational frame of the model and how it touches.
#[derive(Clone, Debug, PartialEq)]
pub struct Foot {
    /// Frame name.
    pub name: String,
    /// Frame index in the model.
    pub frame: usize,
    /// Point or flat (flat feet: the frame is the sole, its z axis the sole normal).
    pub kind: ContactKind,
}

/// The contact state of one foot, as the controller and the trajectory see it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContactState {
    /// The mode.
    pub mode: ContactMode,
    /// World position of the foot frame (m).
    pub position: [f64; 3],
    /// Ground-on-robot force at the foot, world axes (N); zero when free.
    pub force: [f64; 3],
    /// Ground-on-robot moment about the foot frame origin, world axes (N·m);
    /// nonzero only for flat feet.
    pub moment: [f64; 3],
    /// Where the foot stuck (world, m): the anchor of the drift stabilization.
    pub anchor: [f64; 3],
    /// Unit sliding direction (world, tangent to the ground) while slipping.
    pub slide_dir: [f64; 3],
    /// While free: the height above the ground (m, ≤ 0) at which the foot
    /// touches down. 0, unless the foot was released inside the ground (a
    /// held foot sits below it by the integration error): then the lowest
    /// of 0 and the highest height it has reached since, so that a foot
    /// released at −1 µm and pushed further in still touches down instead
    /// of passing through the ground.
    pub floor: f64,
}

impl ContactState {
    /// A free foot.
    pub fn free() -> Self {
        ContactState {
            mode: ContactMode::Free,
            position: [0.0; 3],
            force: [0.0; 3],
            moment: [0.0; 3],
            anchor: [0.0; 3],
            slide_dir: [0.0; 3],
            floor: 0.0,
        }
    }
    /// The foot leaves the ground at height `h` above it (m): free, touching
    /// down again at `h` if it is deeper than `min_depth` (m) inside the
    /// ground, else at the ground ([`ContactState::floor`]). A release within
    /// `min_depth` keeps the plain touchdown function: the planar biped's
    /// redundant flat feet in double support (dependent contact rows, which
    /// the continuous solve does not take) would otherwise touch down and be
    /// released again every few nanometres.
    pub fn release(&mut self, h: f64, min_depth: f64) {
        self.mode = ContactMode::Free;
        self.floor = if h.is_finite() && h < -min_depth { h } else { 0.0 };
    }

    /// Whether the foot is on the ground (sticking or sliding).
    pub fn in_contact(&self) -> bool {
        self.mode != ContactMode::Free
    }
}

/// A change of contact mode, as the event log records it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum EventKind {
    /// The foot reached the ground (eq. 4): impact, then contact.
    Touchdown,
    /// The normal force reached zero: the foot leaves the ground.
    Liftoff,
    /// The force left the friction cone (eq. 5): the foot starts to slide.
    Slip,
    /// The sliding velocity reached zero: the foot sticks again.
    Stick,
}

/// One located event.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EventRecord {
    /// Time (s).
    pub t: f64,
    /// Index of the foot.
    pub foot: usize,
    /// What happened.
    pub kind: EventKind,
}
