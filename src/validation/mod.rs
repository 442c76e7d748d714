//! Reference solutions and error norms.
//!
//! * [`capillary`]: the 2-D drop's mode-n oscillation and the capillary wave (Lamb 1932).
//! * [`prosperetti`]: the viscous two-fluid capillary wave's initial-value solution
//!   (Prosperetti 1981).
//! * [`rayleigh_plateau`]: the growth rate of a liquid column's capillary instability
//!   (Rayleigh 1878, with an ambient fluid) and the flow that starts its growing mode.
//! * [`riemann`]: the exact Riemann solver for ideal gases (Toro ch. 4).
//! * [`sedov`]: the Sedov–Taylor point-blast similarity solution (Sedov 1959; Kamm & Timmes 2007).
//! * [`smooth`]: Taylor–Green decay, the Gresho–Chan vortex and a linear acoustic wave.
//! * [`stiffened_riemann`]: the exact Riemann solver for two stiffened gases (Toro ch. 4 in p + p∞).

pub mod capillary;
pub mod prosperetti;
pub mod rayleigh_plateau;
pub mod riemann;
pub mod sedov;
pub mod smooth;
pub mod stiffened_riemann;

use crate::config::{Scene, Validation};
use riemann::{ExactRiemann, Primitive};

/// The exact solution of a scene's `[validation]` Riemann problem, if it has one.
pub fn riemann_of(scene: &Scene) -> Option<(ExactRiemann, f64, [f64; 2])> {
    let Some(Validation::Riemann { x0, error_range }) = &scene.validation else {
        return None;
    };
    // one ideal gas (two materials: [`stiff_riemann_of`])
    let crate::eos::Eos::IdealGas { gamma } = scene.fluids[0].eos else {
        return None;
    };
    if scene.fluids.len() != 1 {
        return None;
    }
    let state = |r: &crate::config::Region| Primitive {
        rho: r.rho,
        u: r.velocity.first().copied().unwrap_or(0.0),
        p: r.p,
    };
    let left = scene.regions.iter().find(|r| r.max[0] <= x0 + 1e-12)?;
    let right = scene.regions.iter().find(|r| r.min[0] >= x0 - 1e-12)?;
    let ex = ExactRiemann::new(state(left), state(right), gamma).ok()?;
    Some((ex, *x0, *error_range))
}

/// Mean |f_i − f_exact(x_i)| over the particles with x in `range` (the L1 measure PySPH's Sod
/// example reports).
pub fn l1_error(x: &[f64], f: &[f64], exact: impl Fn(f64) -> f64, range: [f64; 2]) -> f64 {
    let mut s = 0.0;
    let mut n = 0usize;
    for (&xi, &fi) in x.iter().zip(f) {
        if xi >= range[0] && xi <= range[1] {
            s += (fi - exact(xi)).abs();
            n += 1;
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        s / n as f64
    }
}

/// Norm of a field's error against a reference over the particles in a region.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Norm {
    /// Mean |f − f_exact| (particle-averaged L1, as PySPH's examples report it).
    L1,
    /// sqrt(mean (f − f_exact)²).
    L2,
    /// max |f − f_exact|.
    Linf,
}

/// The `norm` of f_i − f_exact(x_i) over the particles with x in `range` (NaN when none is).
pub fn norm_error(
    x: &[f64],
    f: &[f64],
    exact: impl Fn(f64) -> f64,
    range: [f64; 2],
    norm: Norm,
) -> f64 {
    let d: Vec<f64> = x
        .iter()
        .zip(f)
        .filter(|(xi, _)| **xi >= range[0] && **xi <= range[1])
        .map(|(&xi, &fi)| (fi - exact(xi)).abs())
        .collect();
    norm_of(&d, norm)
}

/// The `norm` of a list of absolute differences (NaN when empty).
pub fn norm_of(d: &[f64], norm: Norm) -> f64 {
    if d.is_empty() {
        return f64::NAN;
    }
    let n = d.len() as f64;
    match norm {
        Norm::L1 => d.iter().sum::<f64>() / n,
        Norm::L2 => (d.iter().map(|v| v * v).sum::<f64>() / n).sqrt(),
        Norm::Linf => d.iter().fold(0.0, |a: f64, &v| a.max(v)),
    }
}

/// The exact two-material solution of a scene's `[validation]` Riemann problem when its sides
/// are ideal or stiffened gases ([`stiffened_riemann`]; each side's γ and p∞ from its region's
/// fluid), for scenes [`riemann_of`] does not cover (a stiffened gas, or two fluids).
pub fn stiff_riemann_of(scene: &Scene) -> Option<(stiffened_riemann::StiffRiemann, f64, [f64; 2])> {
    let Some(Validation::Riemann { x0, error_range }) = &scene.validation else {
        return None;
    };
    let state = |r: &crate::config::Region| {
        let f = scene.fluids.iter().find(|f| f.name == r.fluid)?;
        let (gamma, p_inf) = match f.eos {
            crate::eos::Eos::IdealGas { gamma } => (gamma, 0.0),
            crate::eos::Eos::StiffenedGas { gamma, p_inf } => (gamma, p_inf),
            _ => return None,
        };
        Some(stiffened_riemann::StiffState {
            rho: r.rho,
            u: r.velocity.first().copied().unwrap_or(0.0),
            p: r.p,
            gamma,
            p_inf,
        })
    };
    let left = scene.regions.iter().find(|r| r.max[0] <= x0 + 1e-12)?;
    let right = scene.regions.iter().find(|r| r.min[0] >= x0 - 1e-12)?;
    let ex = stiffened_riemann::StiffRiemann::new(state(left)?, state(right)?).ok()?;
    Some((ex, *x0, *error_range))
}
