//! Checks a parsed [`Scene`] for values serde cannot reject on its own.
//! Each failure returns (dotted key path, reason).

use super::{BoundaryKind, Perturbation, Scene};
use crate::eos::Eos;

type Check = std::result::Result<(), (String, String)>;

fn err(key: impl Into<String>, reason: impl Into<String>) -> Check {
    Err((key.into(), reason.into()))
}

fn positive(key: &str, v: f64) -> Check {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        err(key, format!("must be a positive finite number, got {v}"))
    }
}

fn vec_len(key: &str, v: &[f64], dim: usize) -> Check {
    if v.len() != dim {
        return err(
            key,
            format!("needs {dim} entries (one per dimension), got {}", v.len()),
        );
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return err(key, format!("entries must be finite, got {x}"));
    }
    Ok(())
}

/// Validate the whole scene.
pub fn validate(s: &Scene) -> Check {
    let dim = s.scene.dimension;
    if !(1..=3).contains(&dim) {
        return err("scene.dimension", format!("must be 1, 2 or 3, got {dim}"));
    }
    if s.scene.name.trim().is_empty() || s.scene.name.contains(['/', '\\']) {
        return err(
            "scene.name",
            "must be a non-empty name without path separators",
        );
    }
    let d = &s.domain;
    vec_len("domain.min", &d.min, dim)?;
    vec_len("domain.max", &d.max, dim)?;
    if d.boundary.len() != dim {
        return err(
            "domain.boundary",
            format!(
                "needs {dim} entries (periodic, wall or open per axis), got {}",
                d.boundary.len()
            ),
        );
    }
    for a in 0..dim {
        if d.max[a] <= d.min[a] {
            return err(
                format!("domain.max[{a}]"),
                format!(
                    "must exceed domain.min[{a}] = {} (zero or negative length), got {}",
                    d.min[a], d.max[a]
                ),
            );
        }
    }
    for (k, mw) in d.moving_walls.iter().enumerate() {
        let key = |f: &str| format!("domain.moving_walls[{k}].{f}");
        if mw.axis >= dim {
            return err(
                key("axis"),
                format!("must be below the dimension {dim}, got {}", mw.axis),
            );
        }
        if !matches!(
            d.boundary[mw.axis],
            BoundaryKind::Wall | BoundaryKind::NoSlipWall
        ) {
            return err(
                key("axis"),
                format!(
                    "axis {} has no walls (domain.boundary[{}])",
                    mw.axis, mw.axis
                ),
            );
        }
        vec_len(&key("velocity"), &mw.velocity, dim)?;
        if mw.velocity[mw.axis] != 0.0 {
            return err(
                key("velocity"),
                "a wall moves only tangentially: its normal component must be 0",
            );
        }
    }
    match (s.kernel.support, s.kernel.neighbours) {
        (Some(h), None) => positive("kernel.support", h)?,
        (None, Some(n)) => positive("kernel.neighbours", n)?,
        _ => {
            return err(
                "kernel",
                "give exactly one of `support` (length) or `neighbours` (count)",
            )
        }
    }
    if let Some(g) = &s.hydro.body_force {
        vec_len("hydro.body_force", g, dim)?;
        if let Some(a) = g.iter().position(|v| !v.is_finite()) {
            return err(
                format!("hydro.body_force[{a}]"),
                format!("must be finite, got {}", g[a]),
            );
        }
    }
    if let Some(av) = &s.hydro.artificial_viscosity {
        for (k, v) in [("alpha", av.alpha), ("beta", av.beta)] {
            if !(v.is_finite() && v >= 0.0) {
                return err(
                    format!("hydro.artificial_viscosity.{k}"),
                    format!("must be >= 0, got {v}"),
                );
            }
        }
        positive("hydro.artificial_viscosity.epsilon", av.epsilon)?;
    }
    if let Some(dd) = &s.hydro.density_diffusion {
        positive("hydro.density_diffusion.delta", dd.delta)?;
        if s.hydro.density != super::DensityMethod::Continuity {
            return err(
                "hydro.density_diffusion",
                "density diffusion is a term of the continuity equation: it needs density = \"continuity\"",
            );
        }
    }
    if s.fluids.is_empty() {
        return err("fluids", "at least one [[fluids]] entry is needed");
    }
    if s.fluids.len() > 1 && s.hydro.multiphase == super::MultiPhase::Sharp {
        if !matches!(
            s.hydro.density,
            super::DensityMethod::VolumeSummation | super::DensityMethod::Continuity
        ) {
            return err(
                "hydro.density",
                "multiphase = \"sharp\" needs density = \"volume_summation\" (number density ρ_i = m_i Σ_j W_ij over every fluid) or \"continuity\"; a mass summation would count the other fluid's mass",
            );
        }
        if s.hydro
            .density_diffusion
            .is_some_and(|d| d.renormalised_gradient)
        {
            return err(
                "hydro.density_diffusion.renormalised_gradient",
                "not with multiphase = \"sharp\" (its liquid-only diffusion is Molteni & Colagrossi's plain form)",
            );
        }
    } else if s.fluids.len() > 1 {
        if s.hydro.density != super::DensityMethod::VolumeSummation {
            return err(
                "hydro.density",
                "a multi-fluid scene needs density = \"volume_summation\" (V_i = 1/Σ_j W_ij, ρ_i = m_i/V_i: the particle's own material density, paper §1.1/§1.3)",
            );
        }
        for (k, f) in s.fluids.iter().enumerate() {
            if s.fluids[..k].iter().any(|g| g.name == f.name) {
                return err(
                    format!("fluids[{k}].name"),
                    format!("fluid name `{}` is used twice", f.name),
                );
            }
        }
    }

    for (k, f) in s.fluids.iter().enumerate() {
        if let Some(v) = &f.viscosity {
            for (name, x) in [("shear", v.shear), ("bulk", v.bulk)] {
                if !(x.is_finite() && x >= 0.0) {
                    return err(
                        format!("fluids[{k}].viscosity.{name}"),
                        format!("must be >= 0, got {x}"),
                    );
                }
            }
        }
        let key = |f: &str| format!("fluids[{k}].eos.{f}");
        match &f.eos {
            Eos::IdealGas { gamma } | Eos::StiffenedGas { gamma, .. } => {
                if !(gamma.is_finite() && *gamma > 1.0) {
                    return err(key("gamma"), format!("must be > 1, got {gamma}"));
                }
                if let Eos::StiffenedGas { p_inf, .. } = &f.eos {
                    if !(p_inf.is_finite() && *p_inf >= 0.0) {
                        return err(key("p_inf"), format!("must be >= 0, got {p_inf}"));
                    }
                }
            }
            Eos::Tait {
                rho0,
                c0,
                gamma,
                p0,
            } => {
                positive(&key("rho0"), *rho0)?;
                positive(&key("c0"), *c0)?;
                if !(gamma.is_finite() && *gamma >= 1.0) {
                    return err(key("gamma"), format!("must be >= 1, got {gamma}"));
                }
                if !p0.is_finite() {
                    return err(key("p0"), "must be finite");
                }
            }
            Eos::Tabulated { temperature, .. } => {
                if let Some(t) = temperature {
                    positive(&key("temperature"), *t)?;
                }
            }
        }
    }
    if s.regions.is_empty() {
        return err("regions", "at least one [[regions]] entry is needed");
    }
    for (k, r) in s.regions.iter().enumerate() {
        let key = |f: &str| format!("regions[{k}].{f}");
        if !s.fluids.iter().any(|f| f.name == r.fluid) {
            let names: Vec<&str> = s.fluids.iter().map(|f| f.name.as_str()).collect();
            return err(
                key("fluid"),
                format!("unknown fluid `{}`; defined: {}", r.fluid, names.join(", ")),
            );
        }
        vec_len(&key("min"), &r.min, dim)?;
        vec_len(&key("max"), &r.max, dim)?;
        if let Some(b) = &r.ball {
            vec_len(&key("ball.center"), &b.center, dim)?;
            positive(&key("ball.radius"), b.radius)?;
        }
        if let Some(c) = &r.column {
            if dim != 3 {
                return err(key("column"), "a column is 3-D only");
            }
            if r.ball.is_some() {
                return err(key("column"), "give a ball or a column, not both");
            }
            vec_len(&key("column.center"), &c.center, 2)?;
            positive(&key("column.radius"), c.radius)?;
            if c.epsilon.is_nan() || c.epsilon.abs() >= 1.0 {
                return err(
                    key("column.epsilon"),
                    format!("needs |ε| < 1 (relative amplitude), got {}", c.epsilon),
                );
            }
        }
        if !(0.0..0.5).contains(&r.jitter) {
            return err(
                key("jitter"),
                format!(
                    "needs 0 ≤ jitter < 0.5 (a fraction of the lattice spacing: each particle stays in its lattice cell), got {}",
                    r.jitter
                ),
            );
        }
        for a in 0..dim {
            if r.max[a] <= r.min[a] {
                return err(
                    key("max"),
                    format!("axis {a}: max must exceed min (zero or negative length)"),
                );
            }
            let tol = 1e-12 * (d.max[a] - d.min[a]);
            if r.min[a] < d.min[a] - tol || r.max[a] > d.max[a] + tol {
                let side = if r.min[a] < d.min[a] - tol {
                    "min"
                } else {
                    "max"
                };
                return err(
                    key(side),
                    format!(
                        "axis {a}: region [{}, {}] lies outside the domain [{}, {}]",
                        r.min[a], r.max[a], d.min[a], d.max[a]
                    ),
                );
            }
        }
        match (&r.particles, r.spacing) {
            (Some(n), None) => {
                if n.len() != dim {
                    return err(
                        key("particles"),
                        format!("needs {dim} entries, got {}", n.len()),
                    );
                }
                if n.contains(&0) {
                    return err(key("particles"), "counts must be at least 1");
                }
            }
            (None, Some(h)) => positive(&key("spacing"), h)?,
            _ => {
                return err(
                    format!("regions[{k}]"),
                    "give exactly one of `particles` (per axis) or `spacing`",
                )
            }
        }
        if r.lattice == super::Lattice::Hex && dim != 2 {
            return err(key("lattice"), "hex lattice is 2-D only; use cubic");
        }
        positive(&key("rho"), r.rho)?;
        positive(&key("p"), r.p)?;
        if !r.velocity.is_empty() {
            vec_len(&key("velocity"), &r.velocity, dim)?;
        }
        let amp = match &r.perturbation {
            Some(Perturbation::TaylorGreen { amplitude }) => *amplitude,
            Some(Perturbation::Random { amplitude, .. }) => *amplitude,
            Some(Perturbation::Pulse {
                amplitude,
                center,
                width,
            }) => {
                vec_len(&key("perturbation.center"), center, dim)?;
                positive(&key("perturbation.width"), *width)?;
                *amplitude
            }
            Some(Perturbation::Gresho { center }) => {
                if dim != 2 {
                    return err(key("perturbation.kind"), "the gresho vortex is 2-D only");
                }
                vec_len(&key("perturbation.center"), center, dim)?;
                0.0
            }
            Some(Perturbation::CapillaryDrop {
                amplitude,
                center,
                radius,
                mode,
            }) => {
                if dim != 2 {
                    return err(key("perturbation.kind"), "capillary_drop is 2-D only");
                }
                vec_len(&key("perturbation.center"), center, dim)?;
                positive(&key("perturbation.radius"), *radius)?;
                if !(2..=16).contains(mode) {
                    return err(
                        key("perturbation.mode"),
                        format!("must lie in 2..=16 (mode 1 is a translation), got {mode}"),
                    );
                }
                *amplitude
            }
            Some(Perturbation::CapillaryWave { amplitude, y0 }) => {
                if dim != 2 {
                    return err(key("perturbation.kind"), "capillary_wave is 2-D only");
                }
                let (lo, hi) = (s.domain.min[1], s.domain.max[1]);
                if !(*y0 > lo && *y0 < hi) {
                    return err(
                        key("perturbation.y0"),
                        format!("the interface must lie inside the domain ({lo}, {hi}), got {y0}"),
                    );
                }
                if !matches!(
                    s.domain.boundary.get(1),
                    Some(BoundaryKind::Wall | BoundaryKind::NoSlipWall)
                ) {
                    return err(
                        key("perturbation.kind"),
                        "capillary_wave needs walls at the y ends (domain.boundary[1] = \"wall\")",
                    );
                }
                *amplitude
            }
            Some(Perturbation::RayleighPlateau {
                amplitude,
                center,
                radius,
            }) => {
                if dim != 3 {
                    return err(key("perturbation.kind"), "rayleigh_plateau is 3-D only");
                }
                if s.domain.boundary[0] != BoundaryKind::Periodic {
                    return err(
                        key("perturbation.kind"),
                        "rayleigh_plateau needs a periodic x axis (domain.boundary[0] = \"periodic\"): its wavelength is the domain's x length",
                    );
                }
                vec_len(&key("perturbation.center"), center, 2)?;
                positive(&key("perturbation.radius"), *radius)?;
                *amplitude
            }
            Some(Perturbation::AcousticWave { amplitude }) => {
                if amplitude.abs() >= 1.0 || amplitude.is_nan() {
                    return err(
                        key("perturbation.amplitude"),
                        format!("needs |A| < 1 (relative density amplitude), got {amplitude}"),
                    );
                }
                *amplitude
            }
            None => 0.0,
        };
        if !amp.is_finite() {
            return err(key("perturbation.amplitude"), "must be finite");
        }
    }
    let t = &s.time;
    if !t.t_start.is_finite() {
        return err("time.t_start", "must be finite");
    }
    if !(t.t_end.is_finite() && t.t_end > t.t_start) {
        return err(
            "time.t_end",
            format!(
                "must be after time.t_start = {}, got {}",
                t.t_start, t.t_end
            ),
        );
    }
    positive("time.cfl", t.cfl)?;
    positive("time.force_factor", t.force_factor)?;
    positive("time.dt_min", t.dt_min)?;
    positive("time.tolerance", t.tolerance)?;
    if let Some(m) = t.dt_max {
        positive("time.dt_max", m)?;
    }
    if !(s.output.snapshot_interval.is_finite() && s.output.snapshot_interval >= 0.0) {
        return err("output.snapshot_interval", "must be >= 0");
    }
    if let Some(super::Validation::Riemann { x0, error_range }) = &s.validation {
        if dim != 1 {
            return err("validation.kind", "the riemann reference is 1-D only");
        }
        if error_range[0] >= error_range[1] || error_range.iter().any(|v| !v.is_finite()) {
            return err("validation.error_range", "needs [a, b] with a < b");
        }
        let left = s.regions.iter().any(|r| r.max[0] <= *x0 + 1e-12);
        let right = s.regions.iter().any(|r| r.min[0] >= *x0 - 1e-12);
        if !(left && right) {
            return err(
                "validation.x0",
                format!("needs a region on each side of x0 = {x0}"),
            );
        }
    }
    if let Some(super::Validation::Sedov {
        center,
        energy,
        rho0,
    }) = &s.validation
    {
        if dim < 2 {
            return err("validation.kind", "the sedov reference is 2-D or 3-D");
        }
        vec_len("validation.center", center, dim)?;
        positive("validation.energy", *energy)?;
        positive("validation.rho0", *rho0)?;
        if !matches!(s.fluids[0].eos, Eos::IdealGas { .. }) {
            return err("validation.kind", "the sedov reference needs an ideal gas");
        }
    }
    validate_smooth(s)?;
    validate_surface_tension(s)?;
    for (k, nz) in s.nozzles.iter().enumerate() {
        let key = |f: &str| format!("nozzles[{k}].{f}");
        if dim < 2 {
            return err(key("center"), "nozzles need a 2-D or 3-D scene");
        }
        if !s.fluids.iter().any(|f| f.name == nz.fluid) {
            return err(key("fluid"), format!("unknown fluid `{}`", nz.fluid));
        }
        vec_len(&key("center"), &nz.center, dim - 1)?;
        positive(&key("radius"), nz.radius)?;
        positive(&key("velocity"), nz.velocity)?;
        positive(&key("rho"), nz.rho)?;
        positive(&key("p"), nz.p)?;
        if let Some(h) = nz.spacing {
            positive(&key("spacing"), h)?;
        }
        if let super::Profile::Parabolic { edge_ratio } = nz.profile {
            if !(0.0..=1.0).contains(&edge_ratio) {
                return err(
                    key("profile.edge_ratio"),
                    format!("must lie in [0, 1], got {edge_ratio}"),
                );
            }
        }
        if !matches!(d.boundary[0], BoundaryKind::Wall | BoundaryKind::NoSlipWall) {
            return err(
                key("fluid"),
                "a nozzle sits in the lower-x wall: domain.boundary[0] must be \"wall\"",
            );
        }
    }
    validate_fragments(s)?;
    let c = &s.checkpoint;
    for (k, v) in [
        ("checkpoint.interval_time", c.interval_time),
        ("checkpoint.interval_wall_s", c.interval_wall_s),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return err(
                k,
                format!("must be a finite number >= 0 (0 = off), got {v}"),
            );
        }
    }
    if c.keep == 0 {
        return err("checkpoint.keep", "must be at least 1");
    }
    if c.dir.trim().is_empty() {
        return err("checkpoint.dir", "must be a non-empty folder name");
    }
    if s.run.window_slabs == Some(0) {
        return err("run.window_slabs", "must be at least 1");
    }
    if let Some(g) = &s.run.rank_grid {
        // the rank count is checked when the run starts (crate::domain::resolve_grid)
        if g.is_empty() || g.len() > dim || g.contains(&0) {
            return err(
                "run.rank_grid",
                format!("must be 1 to {dim} block counts >= 1 (x first), one per axis of the {dim}-D scene, got {g:?}"),
            );
        }
    }
    // periodic axes need at least 3 cells of the largest support (minimum image, 3^d cells)
    let h = s.max_support();
    for a in 0..dim {
        let len = d.max[a] - d.min[a];
        if d.boundary[a] == BoundaryKind::Periodic && len < 3.0 * h {
            let k = if s.kernel.support.is_some() {
                "kernel.support"
            } else {
                "kernel.neighbours"
            };
            return err(
                format!("domain.boundary[{a}]"),
                format!("a periodic axis must be at least 3 support radii long: {len:.4e} < 3 × {h:.4e} (reduce {k})"),
            );
        }
    }
    if let Some(st) = &s.stability {
        super::case::validate_case(st, s)?;
    }
    Ok(())
}

/// `[validation]` kinds `taylor_green`, `gresho`, `acoustic_wave`: the perturbation, dimension,
/// boundaries and fluid the reference solution is computed from.
fn validate_smooth(s: &Scene) -> Check {
    use super::Validation as V;
    let dim = s.scene.dimension;
    let (name, want_dim) = match &s.validation {
        Some(V::TaylorGreen {}) => ("taylor_green", 2),
        Some(V::Gresho {}) => ("gresho", 2),
        Some(V::AcousticWave {}) => ("acoustic_wave", 1),
        _ => return Ok(()),
    };
    if dim != want_dim {
        return err(
            "validation.kind",
            format!("the {name} reference is {want_dim}-D only"),
        );
    }
    let pert_ok = s
        .regions
        .first()
        .and_then(|r| r.perturbation.as_ref())
        .is_some_and(|p| {
            matches!(
                (p, &s.validation),
                (Perturbation::TaylorGreen { .. }, Some(V::TaylorGreen {}))
                    | (Perturbation::Gresho { .. }, Some(V::Gresho {}))
                    | (Perturbation::AcousticWave { .. }, Some(V::AcousticWave {}))
            )
        });
    if !pert_ok {
        return err(
            "validation.kind",
            format!("the {name} reference needs regions[0].perturbation of kind \"{name}\""),
        );
    }
    if s.domain
        .boundary
        .iter()
        .any(|b| *b != BoundaryKind::Periodic)
    {
        return err(
            "domain.boundary",
            format!("the {name} reference needs periodic boundaries on every axis"),
        );
    }
    if let Some(V::TaylorGreen {}) = &s.validation {
        if s.fluids[0].viscosity.is_none() {
            return err(
                "fluids[0].viscosity",
                "the taylor_green reference needs a viscous fluid (its decay rate is 4νk²)",
            );
        }
        let l: Vec<f64> = (0..2).map(|a| s.domain.max[a] - s.domain.min[a]).collect();
        if (l[0] - l[1]).abs() > 1e-12 * l[0] {
            return err(
                "domain.max",
                "the taylor_green reference needs a square box",
            );
        }
    }
    Ok(())
}

/// `[output.fragments]`: a known fluid (needed where neither a nozzle nor a single fluid names
/// it), symmetry axes that exist and are not periodic.
fn validate_fragments(s: &Scene) -> Check {
    let Some(f) = s.output.fragments.as_ref().filter(|f| f.enabled) else {
        return Ok(());
    };
    match &f.fluid {
        Some(name) if !s.fluids.iter().any(|x| &x.name == name) => {
            let names: Vec<&str> = s.fluids.iter().map(|x| x.name.as_str()).collect();
            return err(
                "output.fragments.fluid",
                format!("unknown fluid `{name}` (the scene's fluids: {names:?})"),
            );
        }
        None if s.nozzles.is_empty() && s.fluids.len() > 1 => {
            return err(
                "output.fragments.fluid",
                "required: the scene has several fluids and no nozzle to take the liquid from",
            );
        }
        _ => {}
    }
    for &a in f.symmetry.iter().flatten() {
        if a >= s.scene.dimension {
            return err(
                "output.fragments.symmetry",
                format!(
                    "axis {a} is not an axis of this {}-D scene",
                    s.scene.dimension
                ),
            );
        }
        if s.domain.boundary[a] == BoundaryKind::Periodic {
            return err(
                "output.fragments.symmetry",
                format!("axis {a} is periodic: it has no lower face to mirror in"),
            );
        }
    }
    Ok(())
}

/// `[[hydro.surface_tension]]`: two distinct, defined fluids per entry, each pair once (σ's range: `ranges.rs`).
fn validate_surface_tension(s: &Scene) -> Check {
    let Some(st) = &s.hydro.surface_tension else {
        return Ok(());
    };
    let names: Vec<&str> = s.fluids.iter().map(|f| f.name.as_str()).collect();
    let mut seen = Vec::new();
    for (k, e) in st.iter().enumerate() {
        let key = |f: &str| format!("hydro.surface_tension[{k}].{f}");
        let mut idx = [0; 2];
        for (a, name) in e.fluids.iter().enumerate() {
            idx[a] = names.iter().position(|n| n == name).ok_or_else(|| {
                (
                    key("fluids"),
                    format!("unknown fluid `{name}`; defined: {}", names.join(", ")),
                )
            })?;
        }
        if idx[0] == idx[1] {
            return err(
                key("fluids"),
                format!(
                    "names `{}` twice: surface tension acts between two fluids",
                    e.fluids[0]
                ),
            );
        }
        let pair = (idx[0].min(idx[1]), idx[0].max(idx[1]));
        if seen.contains(&pair) {
            return err(
                key("fluids"),
                format!(
                    "the pair `{}`–`{}` has an earlier entry",
                    e.fluids[0], e.fluids[1]
                ),
            );
        }
        seen.push(pair);
    }
    Ok(())
}
