//! The simulator's error values: every bad input or numerical failure ends in
//! one of these, never in a panic or a hang.

use strider_firmware::model::ModelError;

/// Everything that can go wrong setting up or running a simulation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A state vector (or a torque) holds NaN or an infinity.
    #[error("{what} is not finite (NaN or infinite) at index {index}")]
    NotFinite {
        /// Which vector (`q`, `v`, `tau`, …).
        what: &'static str,
        /// The first bad index.
        index: usize,
    },
    /// A vector of the wrong length.
    #[error("{what} has length {got}, expected {want}")]
    WrongLength {
        /// Which vector.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The model's dimension.
        want: usize,
    },
    /// A time step, duration or period that is not positive and finite.
    #[error("{what} must be positive and finite, got {value}")]
    BadTime {
        /// Which setting.
        what: &'static str,
        /// Its value (s).
        value: f64,
    },
    /// A tolerance or gain of the configuration that is out of range.
    #[error("bad configuration: {0}")]
    BadConfig(String),
    /// The ground-height function returned NaN (or `+∞`) somewhere.
    #[error("terrain height is not a number at (x, y) = ({x}, {y})")]
    TerrainNotFinite {
        /// World x (m).
        x: f64,
        /// World y (m).
        y: f64,
    },
    /// A foot of the initial state is inside the ground.
    #[error("initial state: foot `{foot}` is {depth:.3e} m inside the ground")]
    InitialPenetration {
        /// The foot frame's name.
        foot: String,
        /// How deep (m, positive).
        depth: f64,
    },
    /// A contact frame name that the model does not have.
    #[error("the model has no frame named `{0}`")]
    NoSuchFrame(String),
    /// The contact constraints are singular (dependent contacts the solver
    /// could not reduce).
    #[error("contact constraints are singular at t = {t}")]
    SingularContacts {
        /// Time (s).
        t: f64,
    },
    /// The adaptive step size fell below its minimum (a stiff or singular
    /// motion, or tolerances too tight for f64).
    #[error("step size {h:.3e} s below the minimum at t = {t}")]
    StepTooSmall {
        /// Time (s).
        t: f64,
        /// The rejected step (s).
        h: f64,
    },
    /// More contact events in one instant than the limit (a Zeno or
    /// chattering contact): the run stops instead of hanging.
    #[error("more than {limit} contact events without progress at t = {t}")]
    TooManyEvents {
        /// Time (s).
        t: f64,
        /// The limit.
        limit: usize,
    },
    /// More contact events in a short stretch of simulated time than the
    /// limit (`SimConfig::max_events_per_ms`): the contacts chatter (e.g. a
    /// foot driven into the ground while it slides, which the rigid model
    /// takes as touchdown and liftoff at once, over and over): the run stops
    /// instead of crawling.
    #[error("contact chatter: more than {limit} contact events within 1 ms of simulated time, at t = {t} (foot {foot})")]
    Chatter {
        /// Time (s).
        t: f64,
        /// The limit.
        limit: usize,
        /// The foot of the last event.
        foot: usize,
    },
    /// A fixed-horizon run (`Simulator::cycle_map`) needed more integration
    /// steps than its budget: a storm of contact events slower than
    /// [`SimError::Chatter`]'s window, which would otherwise crawl for minutes.
    #[error("more than {steps} simulator steps to reach t = {t_end} (at t = {t}): a storm of contact events")]
    StepBudget {
        /// Time reached (s).
        t: f64,
        /// The horizon (s).
        t_end: f64,
        /// The budget.
        steps: usize,
    },
    /// The state became NaN or infinite while integrating.
    #[error("the motion diverged (state not finite) at t = {t}")]
    Diverged {
        /// Time (s).
        t: f64,
    },
    /// An error from the dynamics core.
    #[error("dynamics: {0}")]
    Model(#[from] ModelError),
}

/// Check that every entry of `x` is finite.
pub fn check_finite(what: &'static str, x: &[f64]) -> Result<(), SimError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(SimError::NotFinite { what, index }),
        None => Ok(()),
    }
}

/// Check a length.
pub fn check_len(what: &'static str, got: usize, want: usize) -> Result<(), SimError> {
    if got == want {
        Ok(())
    } else {
        Err(SimError::WrongLength { what, got, want })
    }
}

/// Check a positive, finite time.
pub fn check_time(what: &'static str, value: f64) -> Result<(), SimError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SimError::BadTime { what, value })
    }
}
