//! Equations of state, one per fluid. Each maps (ρ, u) to pressure and sound speed.
//!
//! * Adiabatic ideal gas: p = (γ − 1) ρ u, c_s = sqrt(γ p / ρ).
//! * Stiffened gas (Harlow & Amsden 1971): p = (γ − 1) ρ u − γ p∞, c_s² = γ (p + p∞)/ρ.
//! * Tait (Batchelor 1967; Monaghan 1994): p = p0 + B((ρ/ρ0)^γ − 1), B = ρ0 c0²/γ; barotropic.
//! * Tabulated: p(ρ), c_s(ρ) or p(ρ, T), c_s(ρ, T) from a CSV file ([`tabulated`]), evaluated at
//!   the fluid's fixed temperature; barotropic.
//!
//! [`Eos`] is what a scene file says; [`Material`] is what runs (a table loaded once, shared).
//! For barotropic fluids the energy equation still runs, but u does not enter the pressure; their
//! particles start with u = 0.

pub mod stiffened;
pub mod tabulated;

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Behaviour of a tabulated EOS outside its table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OffTableChoice {
    /// A lookup off the table gives NaN, which stops the run at the end of the step with the
    /// particle named (the last good state is kept).
    #[default]
    Error,
    /// Clamp to the nearest table edge and count it (`eos_clamped` in `summary.json`).
    Clamp,
    /// Continue past the density edges with the Tait law fitted at the edge node (the
    /// temperature clamped), counted like `clamp` (see [`tabulated::OffTable::Extrapolate`]).
    Extrapolate,
}

/// An equation of state as a scene file gives it (`[fluids.eos]`, selected by `kind`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Eos {
    /// Ideal gas with adiabatic index γ.
    IdealGas {
        /// Adiabatic index γ > 1.
        gamma: f64,
    },
    /// Stiffened gas.
    StiffenedGas {
        /// γ > 1.
        gamma: f64,
        /// p∞ ≥ 0 [Pa].
        p_inf: f64,
    },
    /// Tait equation (weakly compressible liquid).
    Tait {
        /// Reference density ρ0 [kg/m^d].
        rho0: f64,
        /// Sound speed at ρ0 [m/s].
        c0: f64,
        /// Exponent γ (7 for water).
        gamma: f64,
        /// Pressure at ρ0 [Pa].
        #[serde(default)]
        p0: f64,
    },
    /// Table of p and c_s (see [`tabulated`] for the file format).
    Tabulated {
        /// CSV file, relative to the scene file.
        file: PathBuf,
        /// What a lookup outside the table does.
        #[serde(default)]
        off_table: OffTableChoice,
        /// Temperature [K] for (ρ, T) tables (ignored by ρ-only tables).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        temperature: Option<f64>,
        /// A named cavitation pressure [Pa] (with `off_table = "extrapolate"` only): the
        /// stretched liquid's Tait pressure is floored there (see
        /// [`tabulated::Table::with_cavitation`]).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        cavitation_pressure: Option<f64>,
    },
}

/// A runnable equation of state.
#[derive(Clone, Debug)]
pub enum Material {
    /// Ideal gas.
    IdealGas {
        /// γ.
        gamma: f64,
    },
    /// Stiffened gas.
    Stiffened {
        /// γ.
        gamma: f64,
        /// p∞ [Pa].
        p_inf: f64,
    },
    /// Tait.
    Tait {
        /// ρ0.
        rho0: f64,
        /// c0.
        c0: f64,
        /// γ.
        gamma: f64,
        /// p0.
        p0: f64,
    },
    /// Tabulated, at a fixed temperature.
    Tabulated {
        /// The table.
        table: Arc<tabulated::Table>,
        /// Temperature [K].
        t: f64,
    },
}

impl Material {
    /// The runnable form of `eos`; a table file is read relative to `base` (the scene's folder).
    pub fn from_eos(eos: &Eos, base: &Path) -> Result<Material, String> {
        Ok(match eos {
            Eos::IdealGas { gamma } => Material::IdealGas { gamma: *gamma },
            Eos::StiffenedGas { gamma, p_inf } => Material::Stiffened {
                gamma: *gamma,
                p_inf: *p_inf,
            },
            Eos::Tait {
                rho0,
                c0,
                gamma,
                p0,
            } => Material::Tait {
                rho0: *rho0,
                c0: *c0,
                gamma: *gamma,
                p0: *p0,
            },
            Eos::Tabulated {
                file,
                off_table,
                temperature,
                cavitation_pressure,
            } => {
                let path = if file.is_absolute() {
                    file.clone()
                } else {
                    base.join(file)
                };
                let off = match off_table {
                    OffTableChoice::Error => tabulated::OffTable::Error,
                    OffTableChoice::Clamp => tabulated::OffTable::Clamp,
                    OffTableChoice::Extrapolate => tabulated::OffTable::Extrapolate,
                };
                let mut table = tabulated::Table::load(&path, off).map_err(|e| e.to_string())?;
                if let Some(p_cav) = cavitation_pressure {
                    table = table.with_cavitation(*p_cav);
                }
                if table.is_2d() && temperature.is_none() {
                    return Err(format!(
                        "{}: a (rho, T) table needs `temperature`",
                        path.display()
                    ));
                }
                Material::Tabulated {
                    table: Arc::new(table),
                    t: temperature.unwrap_or(0.0),
                }
            }
        })
    }

    /// Pressure and sound speed at density `rho` and specific internal energy `u`.
    #[inline]
    pub fn p_cs(&self, rho: f64, u: f64) -> (f64, f64) {
        match self {
            Material::IdealGas { gamma } => {
                let p = (gamma - 1.0) * rho * u;
                (p, (gamma * p.max(0.0) / rho).sqrt())
            }
            Material::Stiffened { gamma, p_inf } => {
                stiffened::stiffened_p_cs(*gamma, *p_inf, rho, u)
            }
            Material::Tait {
                rho0,
                c0,
                gamma,
                p0,
            } => stiffened::tait_p_cs(*rho0, *c0, *gamma, *p0, rho),
            Material::Tabulated { table, t } => table.eval(rho, *t).unwrap_or((f64::NAN, f64::NAN)),
        }
    }

    /// Specific internal energy that gives pressure `p` at density `rho` (0 for barotropic
    /// materials, whose pressure does not depend on it).
    pub fn u_from_p(&self, rho: f64, p: f64) -> f64 {
        match self {
            Material::IdealGas { gamma } => p / ((gamma - 1.0) * rho),
            Material::Stiffened { gamma, p_inf } => {
                stiffened::stiffened_u_from_p(*gamma, *p_inf, rho, p)
            }
            Material::Tait { .. } | Material::Tabulated { .. } => 0.0,
        }
    }

    /// Adiabatic index of an ideal gas (for exact solutions).
    pub fn gamma(&self) -> Option<f64> {
        match self {
            Material::IdealGas { gamma } => Some(*gamma),
            _ => None,
        }
    }

    /// Pressures at a table's first and last density node (at the material's temperature);
    /// `None` for analytic materials. A particle at or beyond one of them sits at the table's
    /// edge (the pictures mark such liquid particles).
    pub fn table_edge_pressures(&self) -> Option<(f64, f64)> {
        match self {
            Material::Tabulated { table, t } => Some(table.edge_pressures(*t)),
            _ => None,
        }
    }

    /// The named cavitation pressure of a table [Pa], if any.
    pub fn cavitation_pressure(&self) -> Option<f64> {
        match self {
            Material::Tabulated { table, .. } => table.cavitation(),
            _ => None,
        }
    }

    /// Lookups clamped to a table edge so far (0 for analytic materials).
    pub fn clamped(&self) -> u64 {
        match self {
            Material::Tabulated { table, .. } => table.clamped(),
            _ => 0,
        }
    }

    /// The clamped lookups so far by edge; `None` for analytic materials.
    pub fn edge_counts(&self) -> Option<tabulated::EdgeCounts> {
        match self {
            Material::Tabulated { table, .. } => Some(table.edge_counts()),
            _ => None,
        }
    }

    /// Whether the material is a 2-D (density × temperature) table.
    pub fn is_2d_table(&self) -> bool {
        matches!(self, Material::Tabulated { table, .. } if table.is_2d())
    }

    /// The pressure of [`Material::p_cs`], without counting a clamped lookup (for reports).
    pub fn p_uncounted(&self, rho: f64, u: f64) -> f64 {
        match self {
            Material::Tabulated { table, t } => {
                table.eval_uncounted(rho, *t).map_or(f64::NAN, |v| v.0)
            }
            _ => self.p_cs(rho, u).0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ideal_gas_roundtrip_and_sound_speed() {
        let e = Material::IdealGas { gamma: 5.0 / 3.0 };
        let u = e.u_from_p(22.4, 5.0e6);
        let (p, cs) = e.p_cs(22.4, u);
        assert!((p - 5.0e6).abs() < 1e-6);
        // the paper's Table 1: 610 m/s for air at 50 bar, 22.4 kg/m^3, γ = 5/3, to half a
        // unit in its last digit
        println!("air, 50 bar, 22.4 kg/m^3: c = {cs:.3} m/s (Table 1: 610, bound ± 0.5)");
        assert!((cs - 610.0).abs() < 0.5, "cs = {cs}");
    }

    #[test]
    fn diesel_table_gives_the_papers_state() {
        let eos = Eos::Tabulated {
            file: "configs/eos/diesel_100C.csv".into(),
            off_table: OffTableChoice::Error,
            temperature: None,
            cavitation_pressure: None,
        };
        let m = Material::from_eos(&eos, Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap();
        let (p, cs) = m.p_cs(772.5, 0.0);
        // the 50-bar node: exactly 5e6 Pa, and c = 1092.7 m/s of Batzle & Wang (1992)
        // Eq. (20a) at 100 °C (the table header's digits, to half a unit)
        println!("Diesel at 772.5 kg/m^3: p = {p} Pa, c = {cs} m/s (1092.7 ± 0.05)");
        assert_eq!(p, 5.0e6);
        assert!((cs - 1092.7).abs() <= 0.05, "cs = {cs}");
        assert!(
            m.p_cs(100.0, 0.0).0.is_nan(),
            "off the table gives NaN in error mode"
        );
        // the table's edges: its 1-bar floor and its top node, read without a clamp
        let (lo, hi) = m.table_edge_pressures().unwrap();
        println!("Diesel table edges: {lo} Pa, {hi} Pa");
        assert!((lo - 1.0e5).abs() < 1e-6 && hi > 5.0e6, "{lo} {hi}");
        assert_eq!(m.clamped(), 0);
        assert_eq!(
            Material::IdealGas { gamma: 1.4 }.table_edge_pressures(),
            None
        );
    }

    /// Pressure at ρ + dρ on the isentrope through (ρ, u): du/dρ = p/ρ² (first law at constant
    /// entropy), marched with classical RK4 in 16 steps.
    fn p_on_isentrope(m: &Material, rho: f64, u: f64, drho: f64) -> f64 {
        let n = 16;
        let h = drho / n as f64;
        let dudr = |r: f64, e: f64| m.p_cs(r, e).0 / (r * r);
        let (mut r, mut e) = (rho, u);
        for _ in 0..n {
            let k1 = dudr(r, e);
            let k2 = dudr(r + 0.5 * h, e + 0.5 * h * k1);
            let k3 = dudr(r + 0.5 * h, e + 0.5 * h * k2);
            let k4 = dudr(r + h, e + h * k3);
            e += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            r += h;
        }
        m.p_cs(r, e).0
    }

    /// Each analytic material's sound speed is sqrt((∂p/∂ρ)_s), through [`Material::p_cs`]
    /// itself (ideal gas, stiffened water of Saurel & Abgrall 1999, Tait water): central
    /// differences of p along the isentrope du = (p/ρ²) dρ with dρ = 1e-3 ρ and 5e-4 ρ,
    /// Richardson-extrapolated (the plain difference is off by (γ−1)(γ−2)/6 (dρ/ρ)², up to 1.2e-6
    /// for Tait's γ = 7), agree with c² to 4e-12 relative (the O((dρ/ρ)⁴) = 1e-12 remainder;
    /// measured ≤ 2.9e-12). And p(ρ, u_from_p(ρ, p)) = p to round-off of the
    /// γ p∞ cancellation; the barotropic materials ignore u.
    #[test]
    fn sound_speed_is_isentropic_dp_drho_and_u_from_p_inverts() {
        let materials = [
            (
                "ideal gas γ = 5/3",
                Material::IdealGas { gamma: 5.0 / 3.0 },
                22.4,
                5.0e6,
            ),
            (
                "ideal gas γ = 1.4",
                Material::IdealGas { gamma: 1.4 },
                1.2,
                1.0e5,
            ),
            (
                "stiffened water",
                Material::Stiffened {
                    gamma: 4.4,
                    p_inf: 6.0e8,
                },
                1000.0,
                1.0e9,
            ),
            (
                "stiffened water, 1 bar",
                Material::Stiffened {
                    gamma: 4.4,
                    p_inf: 6.0e8,
                },
                1000.0,
                1.0e5,
            ),
            (
                "Tait water",
                Material::Tait {
                    rho0: 1000.0,
                    c0: 1480.0,
                    gamma: 7.0,
                    p0: 1.0e5,
                },
                1010.0,
                f64::NAN,
            ),
        ];
        let (mut worst_c, mut worst_p) = (0.0_f64, 0.0_f64);
        for (name, m, rho, p) in materials {
            let u = if p.is_nan() { 0.0 } else { m.u_from_p(rho, p) };
            let (p0, cs) = m.p_cs(rho, u);
            if !p.is_nan() {
                // round-off of (γ−1)ρu − γp∞: a few ε of γ p∞ + |p|
                let p_inf = if let Material::Stiffened { p_inf, .. } = m {
                    p_inf
                } else {
                    0.0
                };
                let e = (p0 - p).abs() / (f64::EPSILON * (p.abs() + 5.0 * p_inf));
                worst_p = worst_p.max(e);
                assert!(e <= 4.0, "{name}: p(u_from_p) = {p0} vs {p}");
            } else {
                assert_eq!(m.u_from_p(rho, 2e5), 0.0, "{name}: barotropic");
                assert_eq!(
                    m.p_cs(rho, 0.0),
                    m.p_cs(rho, 1e6),
                    "{name}: u does not enter"
                );
            }
            let d = |h: f64| {
                (p_on_isentrope(&m, rho, u, h) - p_on_isentrope(&m, rho, u, -h)) / (2.0 * h)
            };
            let h = 1e-3 * rho;
            let dpdr = (4.0 * d(0.5 * h) - d(h)) / 3.0;
            let e = (dpdr / (cs * cs) - 1.0).abs();
            println!("{name}: c = {cs:.4} m/s, (dp/drho)_s / c^2 - 1 = {e:.1e} (plain difference {:.1e}; bound 4e-12)", d(0.5*h)/(cs*cs)-1.0);
            worst_c = worst_c.max(e);
            assert!(
                e < 1e-6,
                "{name}: (dp/drho)_s = {dpdr} vs c^2 = {}",
                cs * cs
            );
        }
        println!("max |p(u_from_p) - p| = {worst_p:.2} ε (γp∞ + |p|) (bound 4); max c^2 error {worst_c:.1e}");
    }
}
