//! Event functions of the hybrid system and their location in time.
//!
//! Each foot has two scalar event functions of the state; a mode lasts while
//! both are positive, and the first to cross zero ends it:
//!
//! | mode  | g₀ | g₁ |
//! |---|---|---|
//! | free  | touchdown: `h − h_floor + ε_h` (eq. 4; `h` the height above the ground, `h_floor` ≤ 0 [`ContactState::floor`]) | — |
//! | stick | liftoff: `F_n + ε_F` | slip: `μ F_n − ‖F_t‖ + ε_F` (eq. 5) |
//! | slip  | liftoff: `F_n + ε_F` | stick: `v_t · u + ε_v` (sliding stops) |
//!
//! The small margins `ε` (`SimConfig::contact_tolerance`, `force_tolerance`,
//! `slip_velocity`) make every function strictly positive right after the
//! mode it belongs to is entered, so a switch is never undone by round-off.
//! Roots are located by the Illinois variant of regula falsi on the step
//! fraction, each trial being a fresh integrator step from the start of the
//! step (step rejection), to `SimConfig::event_time_tolerance`.

use super::config::SimConfig;
use super::contact_mode::{ContactMode, ContactState, EventKind, Foot};
use super::error::SimError;
use super::mode_dynamics::FootKin;
use super::terrain::Terrain;
use strider_firmware::dynamics::ContactKind;

/// Normal and tangential force of a foot (N): `(F_n, ‖F_t‖, F_t)` with `F_t`
/// in world axes.
pub fn split_force(foot: &Foot, st: &ContactState, kin: &FootKin, terrain: &dyn Terrain) -> (f64, f64, [f64; 3]) {
    let n = match foot.kind {
        // the sole's own normal (its z axis)
        ContactKind::Flat => [kin.rot[0][2], kin.rot[1][2], kin.rot[2][2]],
        ContactKind::Point => terrain.normal(kin.p[0], kin.p[1]),
    };
    let f = st.force;
    let fnn = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
    let ft = [f[0] - fnn * n[0], f[1] - fnn * n[1], f[2] - fnn * n[2]];
    (fnn, (ft[0] * ft[0] + ft[1] * ft[1] + ft[2] * ft[2]).sqrt(), ft)
}

/// Tangential velocity of a foot (world, m/s).
pub fn tangential_velocity(kin: &FootKin, terrain: &dyn Terrain) -> [f64; 3] {
    let n = terrain.normal(kin.p[0], kin.p[1]);
    let vn = kin.v[0] * n[0] + kin.v[1] * n[1] + kin.v[2] * n[2];
    [kin.v[0] - vn * n[0], kin.v[1] - vn * n[1], kin.v[2] - vn * n[2]]
}

/// The speed of a foot into the ground (m/s; along minus the ground normal,
/// negative when it moves away).
pub fn normal_speed(kin: &FootKin, terrain: &dyn Terrain) -> f64 {
    let n = terrain.normal(kin.p[0], kin.p[1]);
    -(kin.v[0] * n[0] + kin.v[1] * n[1] + kin.v[2] * n[2])
}

/// The event function values, two per foot, for the modes and forces in
/// `modes` (from an evaluation of the dynamics at this state) and the foot
/// kinematics `kin` at the same state.
pub fn event_values(
    feet: &[Foot],
    modes: &[ContactState],
    kin: &[FootKin],
    terrain: &dyn Terrain,
    cfg: &SimConfig,
    out: &mut Vec<f64>,
) -> Result<(), SimError> {
    out.clear();
    for ((foot, st), k) in feet.iter().zip(modes).zip(kin) {
        match st.mode {
            ContactMode::Free => {
                let g = terrain.height(k.p[0], k.p[1]);
                if g.is_nan() || g == f64::INFINITY {
                    return Err(SimError::TerrainNotFinite { x: k.p[0], y: k.p[1] });
                }
                out.push(touchdown_value(k.p[2] - g, st.floor, cfg));
                out.push(f64::INFINITY);
            }
            ContactMode::Stick => {
                let (fnn, ft, _) = split_force(foot, st, k, terrain);
                out.push(fnn + cfg.force_tolerance);
                out.push(cfg.mu * fnn - ft + cfg.force_tolerance);
            }
            ContactMode::Slip => {
                let (fnn, _, _) = split_force(foot, st, k, terrain);
                out.push(fnn + cfg.force_tolerance);
                let vt = tangential_velocity(k, terrain);
                let u = st.slide_dir;
                out.push(vt[0] * u[0] + vt[1] * u[1] + vt[2] * u[2] + cfg.slip_velocity);
            }
        }
    }
    Ok(())
}

/// The touchdown event function of a free foot at height `h` above the
/// ground (m) with the touchdown level `floor` ([`ContactState::floor`]).
pub fn touchdown_value(h: f64, floor: f64, cfg: &SimConfig) -> f64 {
    h - floor + cfg.contact_tolerance
}

/// What crossing event function `index` (two per foot) of a foot in `mode` means.
pub fn event_kind(mode: ContactMode, index: usize) -> EventKind {
    match (mode, index % 2) {
        (ContactMode::Free, _) => EventKind::Touchdown,
        (_, 0) => EventKind::Liftoff,
        (ContactMode::Stick, _) => EventKind::Slip,
        (ContactMode::Slip, _) => EventKind::Stick,
    }
}

/// Locate a root of `g` on `[0, 1]` given `g(0) = g0 > 0 >= g(1) = g1`, by
/// the Illinois method, until the bracket is narrower than `tol`. Returns the
/// right end of the final bracket (where `g <= 0`, so the event has
/// happened) and `g` there.
pub fn locate(
    mut g: impl FnMut(f64) -> Result<f64, SimError>,
    g0: f64,
    g1: f64,
    tol: f64,
) -> Result<(f64, f64), SimError> {
    let (mut a, mut fa, mut b, mut fb) = (0.0, g0, 1.0, g1);
    let mut side = 0i32;
    for _ in 0..200 {
        if b - a <= tol {
            break;
        }
        let mut c = (a * fb - b * fa) / (fb - fa);
        if !(c > a && c < b) || !c.is_finite() {
            c = 0.5 * (a + b);
        }
        // keep the trial off the ends so the bracket shrinks on both sides
        let w = b - a;
        c = c.clamp(a + 1e-3 * w, b - 1e-3 * w);
        let fc = g(c)?;
        if fc > 0.0 {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        } else {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        }
    }
    let _ = fa;
    Ok((b, fb))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn illinois_finds_roots() {
        let (t, _) = locate(|x| Ok(0.3 - x * x), 0.3, -0.7, 1e-13).unwrap();
        assert!((t - 0.3f64.sqrt()).abs() < 1e-12, "{t}");
        let (t, _) = locate(|x| Ok(if x < 0.25 { 1.0 } else { -1.0 }), 1.0, -1.0, 1e-12).unwrap();
        assert!((t - 0.25).abs() < 1e-11, "{t}");
    }
}
