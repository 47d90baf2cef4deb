//! The motor and gear catalogue of the design study: a TOML file of DC motors,
//! gearheads and the supply voltage (see `examples/motors.toml`).
//!
//! Every table refuses unknown keys, so a misspelt field is an error that
//! names it and its line. Field names carry their unit (`_v`, `_rpm`, `_ohm`,
//! `_nm`, `_w`, `_kg`); the values are those of a data sheet, converted to SI
//! by the accessors of [`Motor`].
//!
//! ```toml
//! [supply]
//! voltage_v = 38.0
//!
//! [[motors]]
//! name = "DC25-20W-42V"
//! rated_voltage_v = 42.0
//! no_load_speed_rpm = 9450.0
//! torque_constant_nm_per_a = 0.0413
//! terminal_resistance_ohm = 4.5
//! rated_power_w = 20.0
//!
//! [[gears]]
//! name = "GP26-66"
//! ratio = 66.0
//! efficiency = 0.73
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

/// rad/s per rpm.
pub const RAD_S_PER_RPM: f64 = core::f64::consts::TAU / 60.0;

/// A motor and gear catalogue with the supply voltage.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Catalogue {
    /// The battery or supply that drives every motor.
    pub supply: Supply,
    /// The motors to choose from (at least one).
    pub motors: Vec<Motor>,
    /// The gearheads to choose from (at least one).
    pub gears: Vec<Gear>,
}

/// The supply.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Supply {
    /// Supply voltage `V_s` at the motor terminals (V, > 0): the paper's 38 V
    /// from three 14.4 V batteries (with the drive's losses).
    pub voltage_v: f64,
}

/// A DC motor as its data sheet gives it, at its rated voltage.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Motor {
    /// Unique name (used in reports and plots).
    pub name: String,
    /// Rated (nominal) voltage `V_m` (V, > 0) at which the speeds are given.
    pub rated_voltage_v: f64,
    /// No-load speed `n_m` at the rated voltage (rpm, > 0).
    pub no_load_speed_rpm: f64,
    /// Torque constant `K` (N·m/A, > 0); in SI also the back-EMF constant (V·s/rad).
    pub torque_constant_nm_per_a: f64,
    /// Terminal resistance `R` (Ω, > 0).
    pub terminal_resistance_ohm: f64,
    /// Slope of the speed-torque (characteristic) line `Δn/ΔM` (rpm per N·m,
    /// > 0, motor side). Optional: derived as `R / K²` ((rad/s)/(N·m)) when left out.
    #[serde(default)]
    pub slope_rpm_per_nm: Option<f64>,
    /// Rated (assigned) power (W, > 0): the class of the motor, e.g. "20 W".
    pub rated_power_w: f64,
    /// Largest mechanical power `M_W` the motor may give or take (W, > 0), the
    /// bound of eq. 24. Optional: the rated power when left out.
    #[serde(default)]
    pub max_power_w: Option<f64>,
    /// Largest continuous (thermal) torque, the data sheet's nominal torque
    /// (N·m, motor side, > 0). Optional: no thermal check when left out.
    #[serde(default)]
    pub max_continuous_torque_nm: Option<f64>,
    /// Mass (kg, > 0). Optional, reported only.
    #[serde(default)]
    pub mass_kg: Option<f64>,
}

/// A gearhead.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Gear {
    /// Unique name (used in reports and plots).
    pub name: String,
    /// Reduction `N` = motor speed / output speed (dimensionless, ≥ 1).
    pub ratio: f64,
    /// Efficiency `η` in (0, 1].
    pub efficiency: f64,
    /// Largest continuous output torque (N·m, joint side, > 0). Optional: no
    /// check when left out.
    #[serde(default)]
    pub max_continuous_torque_nm: Option<f64>,
    /// Mass (kg, > 0). Optional, reported only.
    #[serde(default)]
    pub mass_kg: Option<f64>,
}

/// A catalogue file that could not be read or is not a valid catalogue.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CatalogueError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The TOML did not parse, a field is missing, unknown or of the wrong
    /// type (the parser's message names it and its line).
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message.
        message: String,
    },
    /// A value is out of its range, e.g. `motors[1].terminal_resistance_ohm`.
    #[error("catalogue field `{field}`: {reason}")]
    Invalid {
        /// The field at fault, with its index.
        field: String,
        /// Why.
        reason: String,
    },
    /// Two motors or two gears share a name.
    #[error("catalogue: two {kind} are named `{name}`")]
    DuplicateName {
        /// `motors` or `gears`.
        kind: &'static str,
        /// The name.
        name: String,
    },
}

fn invalid(field: String, reason: &str) -> CatalogueError {
    CatalogueError::Invalid { field, reason: reason.to_string() }
}

fn positive(field: String, x: f64) -> Result<(), CatalogueError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, &format!("must be a finite number > 0, is {x}")))
    }
}

impl Catalogue {
    /// Parse a catalogue from TOML text (`origin` names it in errors) and check it.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, CatalogueError> {
        let c: Catalogue =
            toml::from_str(text).map_err(|e| CatalogueError::Parse { path: origin.to_string(), message: e.to_string() })?;
        c.check()?;
        Ok(c)
    }

    /// Read, parse and check a catalogue file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, CatalogueError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| CatalogueError::Io { path: path.display().to_string(), source })?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// The range checks: every number finite and in its range, names unique,
    /// at least one motor and one gear.
    pub fn check(&self) -> Result<(), CatalogueError> {
        positive("supply.voltage_v".into(), self.supply.voltage_v)?;
        if self.motors.is_empty() {
            return Err(invalid("motors".into(), "at least one motor"));
        }
        if self.gears.is_empty() {
            return Err(invalid("gears".into(), "at least one gear"));
        }
        for (i, m) in self.motors.iter().enumerate() {
            let f = |k: &str| format!("motors[{i}].{k}");
            if m.name.trim().is_empty() {
                return Err(invalid(f("name"), "must not be empty"));
            }
            positive(f("rated_voltage_v"), m.rated_voltage_v)?;
            positive(f("no_load_speed_rpm"), m.no_load_speed_rpm)?;
            positive(f("torque_constant_nm_per_a"), m.torque_constant_nm_per_a)?;
            positive(f("terminal_resistance_ohm"), m.terminal_resistance_ohm)?;
            positive(f("rated_power_w"), m.rated_power_w)?;
            for (k, v) in [
                ("slope_rpm_per_nm", m.slope_rpm_per_nm),
                ("max_power_w", m.max_power_w),
                ("max_continuous_torque_nm", m.max_continuous_torque_nm),
                ("mass_kg", m.mass_kg),
            ] {
                if let Some(v) = v {
                    positive(f(k), v)?;
                }
            }
            if self.motors[..i].iter().any(|o| o.name == m.name) {
                return Err(CatalogueError::DuplicateName { kind: "motors", name: m.name.clone() });
            }
        }
        for (i, g) in self.gears.iter().enumerate() {
            let f = |k: &str| format!("gears[{i}].{k}");
            if g.name.trim().is_empty() {
                return Err(invalid(f("name"), "must not be empty"));
            }
            if !(g.ratio.is_finite() && g.ratio >= 1.0) {
                return Err(invalid(f("ratio"), &format!("must be a finite reduction >= 1, is {}", g.ratio)));
            }
            if !(g.efficiency.is_finite() && g.efficiency > 0.0 && g.efficiency <= 1.0) {
                return Err(invalid(f("efficiency"), &format!("must be in (0, 1], is {}", g.efficiency)));
            }
            for (k, v) in [("max_continuous_torque_nm", g.max_continuous_torque_nm), ("mass_kg", g.mass_kg)] {
                if let Some(v) = v {
                    positive(f(k), v)?;
                }
            }
            if self.gears[..i].iter().any(|o| o.name == g.name) {
                return Err(CatalogueError::DuplicateName { kind: "gears", name: g.name.clone() });
            }
        }
        Ok(())
    }
}

impl Motor {
    /// Slope `m` of the characteristic line ((rad/s)/(N·m), motor side): the
    /// data sheet's value, or `R / K²` (from `ω = V/K − R τ / K²`).
    pub fn slope(&self) -> f64 {
        match self.slope_rpm_per_nm {
            Some(s) => s * RAD_S_PER_RPM,
            None => self.terminal_resistance_ohm / (self.torque_constant_nm_per_a * self.torque_constant_nm_per_a),
        }
    }

    /// No-load speed at the rated voltage (rad/s).
    pub fn no_load_speed(&self) -> f64 {
        self.no_load_speed_rpm * RAD_S_PER_RPM
    }

    /// No-load speed at the supply voltage `v_s` (rad/s), the paper's
    /// `n_mV = n_m V_s / V_m` (speed proportional to voltage; the slope is
    /// independent of the voltage).
    pub fn no_load_speed_at(&self, v_s: f64) -> f64 {
        self.no_load_speed() * v_s / self.rated_voltage_v
    }

    /// The power bound `M_W` of eq. 24 (W): `max_power_w` or the rated power.
    pub fn max_power(&self) -> f64 {
        self.max_power_w.unwrap_or(self.rated_power_w)
    }
}
