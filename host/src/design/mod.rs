//! The actuator design study of the paper's Sect. 6 (`strider design`): which
//! motor and gear carry which optimized gaits.
//!
//! * [`catalogue`]: the motor and gear catalogue (TOML) and the supply voltage.
//! * [`load`]: a gait's joint torques and speeds over the cycle, from the
//!   optimizer's output folder.
//! * [`work_point`]: a motor behind a gear on the supply voltage and the motor
//!   work point of a joint torque and speed (`T_m = u / (N η)`, `n_r = n_o N`,
//!   `n_mV = n_m V_s / V_m`, eq. 9 and eq. 24).
//! * [`check`]: whether one drive carries one gait, joint by joint.
//! * [`study`]: every combination against every gait, the fastest carried
//!   gait per combination, and the choice.
//! * [`plot`]: motor torque against speed with the motor lines (Fig. 8).
//!
//! Units: SI inside (N·m, rad/s, W, V, Ω, s); the catalogue and the reports
//! also give rpm and mN·m where data sheets do.

pub mod catalogue;
pub mod check;
mod error;
pub mod load;
pub mod plot;
pub mod study;
pub mod work_point;

pub use catalogue::{Catalogue, CatalogueError};
pub use error::DesignError;
pub use load::GaitLoad;
pub use study::Study;
pub use work_point::{Drive, WorkPoint};
