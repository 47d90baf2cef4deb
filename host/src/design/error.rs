//! The errors of the design study.

use super::catalogue::CatalogueError;

/// Everything that stops a design study.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DesignError {
    /// The catalogue could not be read or is invalid.
    #[error(transparent)]
    Catalogue(#[from] CatalogueError),
    /// A `--gaits` folder holds no optimizer output.
    #[error("{dir}: no gait found: {reason}")]
    NoGaits {
        /// The folder.
        dir: String,
        /// Why.
        reason: String,
    },
    /// A gait folder's `gait.json` or `report.json` is missing or malformed.
    #[error("gait {dir}: {reason}")]
    BadGait {
        /// The folder.
        dir: String,
        /// What is wrong.
        reason: String,
    },
}
