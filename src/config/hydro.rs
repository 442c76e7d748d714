//! The scene file's schema, part 2: `[hydro]`, which equations and which terms.

use serde::{Deserialize, Serialize};

/// How density and volume are obtained (paper §1.1–1.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DensityMethod {
    /// ρ_i = Σ_j m_j W_ij, V_i = m_i/ρ_i.
    #[default]
    Summation,
    /// dρ_i/dt = −ρ_i Σ_j V_j (v_j − v_i)·∇W_ij (Galilean invariant), V_i = m_i/ρ_i.
    Continuity,
    /// V_i = 1/Σ_j W_ij, ρ_i = m_i/V_i.
    VolumeSummation,
    /// dV_i/dt = −V_i Σ_j V_j (v_i − v_j)·∇W_ij, ρ_i = m_i/V_i.
    VolumeEvolved,
}

impl DensityMethod {
    /// True when a summation pass runs before the force pass.
    pub fn needs_summation(self) -> bool {
        matches!(
            self,
            DensityMethod::Summation | DensityMethod::VolumeSummation
        )
    }
}

/// Monaghan–Gingold artificial viscosity parameters (Monaghan 1992, eq. 4.1).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArtificialViscosity {
    /// Linear coefficient α.
    pub alpha: f64,
    /// Quadratic coefficient β.
    pub beta: f64,
    /// ε in μ_ij = h v·x/(r² + ε h²).
    #[serde(default = "default_av_eps")]
    pub epsilon: f64,
}

fn default_av_eps() -> f64 {
    0.01
}

/// Artificial thermal conductivity (Price 2008, eq. 28): α_u of
/// du_i/dt += α_u Σ_j m_j v_sig (u_i − u_j) (dW/dr)_ij / ρ̄_ij, v_sig = sqrt(|p_i − p_j|/ρ̄_ij).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArtificialConductivity {
    /// α_u (1 in Price 2008).
    #[serde(default = "default_alpha_u")]
    pub alpha_u: f64,
}

fn default_alpha_u() -> f64 {
    1.0
}

/// Density diffusion in the continuity equation (δ-SPH; Molteni & Colagrossi 2009, eq. 8, in
/// the form of Antuono et al. 2010, their renormalised-gradient correction optional):
/// dρ_i/dt += 2δ Σ_j h_ij c̄_ij (ρ_i − ρ_j) F_ij V_j, i.e. δ h c ∇²ρ by Brookshaw's (1985)
/// two-point Laplacian, with h_ij = H_ij/2, c̄_ij the pair's mean sound speed and
/// ∇_iW_ij = F_ij (x_i − x_j). Needs `density = "continuity"`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DensityDiffusion {
    /// δ (0.1 in Molteni & Colagrossi 2009 and Antuono et al. 2010).
    #[serde(default = "default_delta")]
    pub delta: f64,
    /// δ-SPH's ψ_ij with the renormalised density gradient (Antuono et al. 2010), which leaves
    /// a linear density field alone; off: Molteni & Colagrossi's 2(ρ_i − ρ_j) alone.
    #[serde(default)]
    pub renormalised_gradient: bool,
}

fn default_delta() -> f64 {
    0.1
}

/// Surface tension σ between two fluids (`[[hydro.surface_tension]]`): the capillary stress
/// Π = σ|∇c|(I/d − n̂⊗n̂) of Hu & Adams (2006) on the pair's colour gradient
/// ([`crate::physics::surface_tension`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceTension {
    /// The two fluids' names (`[[fluids]]`).
    pub fluids: [String; 2],
    /// σ [N/m in 3-D; N in 2-D, per unit depth].
    pub sigma: f64,
    /// The pair colour c̃_ij of the colour gradient (default `density`).
    #[serde(default)]
    pub pair_colour: PairColour,
    /// The form of the capillary stress (default `traceless`).
    #[serde(default)]
    pub stress: CapillaryStress,
}

/// The pair's stress in the capillary force m_i dv_i/dt += Σ_j (…)·∇_iW_ij
/// (`hydro.capillary_pair`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PairStress {
    /// Π_i V_i² + Π_j V_j² (Hu & Adams 2006, eq. 20): each particle's own stress.
    #[default]
    Sum,
    /// (V_i² + V_j²) (ρ_j Π_i + ρ_i Π_j)/(ρ_i + ρ_j): the density-weighted pair average that
    /// the sharp option's pressure force uses (Adami, Hu & Adams 2013, eqs. 7–8), so the
    /// stress's isotropic part meets the pressure in one discrete operator.
    DensityAverage,
}

/// The capillary stress Π built on a colour gradient ∇c, n̂ = ∇c/|∇c|.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CapillaryStress {
    /// Π = σ|∇c|(I/d − n̂n̂) (Hu & Adams 2006, eq. 18): traceless, so the band's normal stress
    /// (1 − 1/d)σ|∇c| is balanced by a pressure deficit of that size inside the band.
    #[default]
    Traceless,
    /// Π = σ|∇c|(I − n̂n̂), whose divergence is σκ∇c exactly (Brackbill et al. 1992's CSF
    /// force, Lafaurie et al. 1994): no normal stress, so no pressure deficit in the band.
    Csf,
}

/// The inter-particle colour c̃_ij of a fluid pair's colour gradient (c_i = 0, c_j = 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PairColour {
    /// c̃_ij = ρ_i/(ρ_i + ρ_j) (Adami, Hu & Adams 2010, eq. 15): most of the gradient on the
    /// dense side, which keeps the light phase's accelerations small at large density ratios.
    #[default]
    Density,
    /// c̃_ij = ½: the gradient split evenly between the two sides of the interface, so the
    /// stress's centroid sits on the interface (no first-order shift of the Laplace jump).
    Half,
}

/// What each fluid's EOS is evaluated on in a multi-fluid scene (paper §1.3, after Ott 1999).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MultiPhase {
    /// p_i = Σ_k a_k,i p_k(ρ_k,i / a_k,i, ū_k,i): each EOS on its fluid's material density,
    /// weighted by the volume fraction (keeps a flat interface between a gas and a liquid in
    /// pressure equilibrium; the default).
    #[default]
    FractionWeighted,
    /// p_i = Σ_k p_k(ρ_k,i, ū_k,i): each EOS on the partial density itself (the literal reading of
    /// the paper; exact for ideal gases at one temperature (Dalton), not for liquids).
    PartialDensity,
    /// Sharp interface (Hu & Adams 2006; Adami, Hu & Adams 2013, eqs. 7–8): each particle's
    /// pressure and sound speed from its own fluid's EOS at its own density (number density
    /// ρ_i = m_i Σ_j W_ij over all fluids, or the continuity equation), and the pair pressure
    /// p̃_ij = (ρ_j p_i + ρ_i p_j)/(ρ_i + ρ_j) in m_i dv_i/dt = −Σ_j (V_i² + V_j²) p̃_ij ∇_iW_ij.
    /// No mixture sound speed: the step follows each particle's own c + |v|.
    Sharp,
}

/// `[hydro]`
#[derive(Clone, Debug, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Hydro {
    /// Multi-fluid pressure (used only when a scene has more than one fluid).
    #[serde(default)]
    pub multiphase: MultiPhase,
    /// Scale the initial particle masses so that the summed density equals each region's
    /// density at t = 0 (three fixed-point passes). A lattice's kernel sum is off by a fraction
    /// of a per cent, which a stiff liquid turns into bars of spurious pressure. Summation and
    /// volume-summation scenes only.
    #[serde(default)]
    pub calibrate_masses: bool,
    /// Density / volume method.
    #[serde(default)]
    pub density: DensityMethod,
    /// Artificial viscosity; absent = off (the paper's default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub artificial_viscosity: Option<ArtificialViscosity>,
    /// Density diffusion in the continuity equation (δ-SPH, Molteni & Colagrossi 2009);
    /// absent = off. `density = "continuity"` only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_diffusion: Option<DensityDiffusion>,
    /// Artificial thermal conductivity (Price 2008); absent = off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub artificial_conductivity: Option<ArtificialConductivity>,
    /// How the divergence of the viscous stress is discretised (viscous scenes only).
    #[serde(default)]
    pub viscous_operator: ViscousOperator,
    /// Surface tension between pairs of fluids (`[[hydro.surface_tension]]`, one entry per
    /// pair); absent = off (no colour-gradient or capillary pass runs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface_tension: Option<Vec<SurfaceTension>>,
    /// How a pair of particles shares their capillary stresses in the force (default `sum`;
    /// listed in the resolved scene only when set otherwise).
    #[serde(default, skip_serializing_if = "super::control::is_default")]
    pub capillary_pair: PairStress,
    /// Uniform body acceleration g [m/s²], one entry per dimension (gravity, or the pressure
    /// gradient that drives a Poiseuille flow in a periodic channel); absent = none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body_force: Option<Vec<f64>>,
    /// A start's relaxation (`relaxation = { rate, until }`): every particle's acceleration
    /// gains −γ v while the step starts before `until`, so the acoustic transient of a start
    /// that is not the scheme's own equilibrium (an interface band's pressure) decays before
    /// the measured time; absent = none. Its work is booked as boundary work.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relaxation: Option<Relaxation>,
}

/// `hydro.relaxation`: velocity damping −γ v for t < `until`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Relaxation {
    /// Damping rate γ [1/s]; the step is held to dt ≤ 1/γ while it acts (Heun and SSP-RK3
    /// are stable for γ dt ≤ 2).
    pub rate: f64,
    /// End of the relaxation [s]; steps are cut to end there.
    pub until: f64,
}

/// Discretisation of ∇·S for physical viscosity (paper §3.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ViscousOperator {
    /// S = η G + S′ (G_ab = ∂_b v_a): ∇·(η G) = ∇·(η∇v) by the two-point Laplacian of
    /// Brookshaw (1985) / Morris, Fox & Zhu (1997), S′ = η Gᵀ + (ζ − 2η/3) tr G I by two first
    /// derivatives. The compact Laplacian damps the 2Δx velocity mode that the nested operator
    /// cannot see, which walls excite (plane Couette / Poiseuille flow).
    #[default]
    Split,
    /// All of S by two first derivatives (the paper's Flebbe et al. 1994 form): G by one SPH
    /// derivative, ∇·S by a second. Its null space holds the 2Δx zig-zag mode.
    Nested,
}
