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
    /// touches down. 0 after a release above the ground. A point foot
    /// released inside it (a held foot sits below the ground by the
    /// integration error) touches down once it is `min_depth`
    /// ([`Self::release`]) below the highest height it has reached since,
    /// and at the latest at the ground: the floor follows the foot up at
    /// that distance until it is 0 (the simulator's `raise_floors`). So a
    /// foot released at −5 nm and pushed further in touches down instead of
    /// passing through the ground. A flat foot released within `min_depth`
    /// keeps the plain touchdown function (floor 0), and deeper touches
    /// down at the highest height it reaches: the planar biped's redundant
    /// flat feet in double support (dependent contact rows, which the
    /// continuous solve does not take) would otherwise touch down every few
    /// nanometres and make the contact set singular.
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
    /// The foot (of kind `kind`) leaves the ground at height `h` above it
    /// (m): free, touching down again at the ground, or below it if it was
    /// released inside the ground ([`ContactState::floor`]).
    ///
    /// A point foot released between `−min_depth` and `−ε` (ε the contact
    /// tolerance) used to keep the plain touchdown function `h + ε` too,
    /// which then started at or below zero and never crossed it: the foot
    /// passed through the ground. Measured in the emulator: a trot's swing
    /// foot released so sank to −31 mm in 0.3 s while the torso tipped
    /// onto it, and every constructed trot fell within one or two cycles.
    pub fn release(&mut self, h: f64, min_depth: f64, kind: ContactKind) {
        self.mode = ContactMode::Free;
        let inside = h.is_finite() && h < 0.0;
        self.floor = match kind {
            ContactKind::Point if inside => h - min_depth.max(0.0),
            ContactKind::Flat if inside && h < -min_depth => h,
            _ => 0.0,
        };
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::events::touchdown_value;
    use crate::sim::SimConfig;

    /// A point foot released a few nanometres inside the ground (between
    /// the release depth and the contact tolerance) must still touch down
    /// when pushed in: its touchdown function starts positive and crosses
    /// zero. (The plain function `h + ε` started negative there and never
    /// crossed: the foot passed through the ground.)
    #[test]
    fn a_point_foot_released_just_inside_the_ground_touches_down_when_pushed_in() {
        let cfg = SimConfig::default();
        let (depth, eps) = (cfg.release_depth(), cfg.contact_tolerance);
        for h in [-0.5 * eps, -2.0 * eps, -0.5 * depth, -depth, -5.0 * depth] {
            let mut c = ContactState::free();
            c.release(h, depth, ContactKind::Point);
            assert!(touchdown_value(h, c.floor, &cfg) > 0.0, "released at {h}: starts at or below zero");
            assert!(touchdown_value(h - 2.0 * depth, c.floor, &cfg) <= 0.0, "released at {h}: pushed 2 depths in, no touchdown");
        }
        // above the ground: the plain function, touching down at the ground
        let mut c = ContactState::free();
        c.release(1e-6, depth, ContactKind::Point);
        assert_eq!(c.floor, 0.0);
        // a flat foot within the release depth keeps the plain function
        c.release(-0.5 * depth, depth, ContactKind::Flat);
        assert_eq!(c.floor, 0.0);
        c.release(-5.0 * depth, depth, ContactKind::Flat);
        assert_eq!(c.floor, -5.0 * depth);
    }
}
