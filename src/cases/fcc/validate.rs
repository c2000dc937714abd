//! Reading an FCC case file: every value checked for what it means before anything runs.

use super::*;

impl FccSpec {
    pub fn from_raw(file: &Path, raw: RawFccSpec) -> Result<Self, SpecError> {
        let v = Validator { file };
        v.identifier("id", &raw.id)?;
        v.text("title", &raw.title)?;
        v.text("reference", &raw.reference)?;
        v.bounded(
            "particle.diameter",
            raw.particle.diameter,
            crate::cases::common::DIAMETER,
        )?;
        v.bounded(
            "particle.density",
            raw.particle.density,
            crate::cases::common::DENSITY,
        )?;
        let c = &raw.contact;
        if c.model != "hertz-mindlin" {
            return Err(v.err(
                "contact.model",
                format!(
                    "`{}` is not a contact model of this kind (allowed: \"hertz-mindlin\")",
                    crate::spec::clip(&c.model)
                ),
            ));
        }
        c.only(
            &v,
            &["youngs_modulus", "shear_modulus", "poisson_ratio", "restitution"],
        )?;
        let (youngs_modulus, shear_modulus, restitution) = (c.youngs_modulus, c.shear_modulus, c.restitution);
        let poisson_ratio = c.need(
            &v,
            "poisson_ratio",
            c.poisson_ratio,
            crate::cases::common::POISSON,
        )?;
        let e = match (youngs_modulus, shear_modulus) {
            (Some(e), None) => v.bounded("contact.youngs_modulus", e, crate::cases::common::MODULUS)?,
            (None, Some(g)) => {
                2.0 * v.bounded("contact.shear_modulus", g, crate::cases::common::MODULUS)?
                    * (1.0 + poisson_ratio)
            }
            _ => {
                return Err(v.err(
                    "contact.youngs_modulus",
                    "give exactly one of youngs_modulus and shear_modulus",
                ))
            }
        };
        let restitution = match restitution {
            Some(r) => v.bounded("contact.restitution", r, crate::cases::common::RESTITUTION)?,
            None => 1.0,
        };
        let s = &raw.sample;
        let boundary = match s.boundary.as_str() {
            "periodic" => Boundary::Periodic,
            "walls-z" => Boundary::WallsZ,
            "bounded" => Boundary::Bounded,
            other => {
                return Err(v.err(
                    "sample.boundary",
                    format!(
                        "`{}`: allowed \"periodic\", \"walls-z\" or \"bounded\"",
                        crate::spec::clip(other)
                    ),
                ))
            }
        };
        // `fields`: where per_layer and layers were given.
        let check_size = |fields: [&str; 2], k: usize, layers: usize| -> Result<(), SpecError> {
            // A bounded block has k grid sites a side, k odd, so that its faces match; its inner
            // part leaves two grid planes off each face.
            if boundary == Boundary::Bounded && (k < 7 || k.is_multiple_of(2) || k > MAX_PER_LAYER) {
                return Err(v.err(
                    fields[0],
                    format!("per_layer = {k}: a bounded block allowed an odd number of sites a side in [7, {MAX_PER_LAYER}]"),
                ));
            }
            if !(3..=MAX_PER_LAYER).contains(&k) {
                return Err(v.err(
                    fields[0],
                    format!("per_layer = {k}: allowed 3 to {MAX_PER_LAYER} spheres per row"),
                ));
            }
            if !(4..=MAX_LAYERS).contains(&layers) || !layers.is_multiple_of(2) {
                return Err(v.err(
                    fields[1],
                    format!(
                        "layers = {layers}: allowed an even number in [4, {MAX_LAYERS}] (the stacking repeats every 2 layers)"
                    ),
                ));
            }
            Ok(())
        };
        check_size(["sample.per_layer", "sample.layers"], s.per_layer, s.layers)?;
        let reduced = (
            s.reduced_per_layer.unwrap_or(s.per_layer),
            s.reduced_layers.unwrap_or(s.layers),
        );
        check_size(
            ["sample.reduced_per_layer", "sample.reduced_layers"],
            reduced.0,
            reduced.1,
        )?;
        let size_list = |field: &str,
                         list: &Option<Vec<[usize; 2]>>,
                         default: (usize, usize)|
         -> Result<Vec<(usize, usize)>, SpecError> {
            let Some(l) = list else {
                return Ok(vec![default]);
            };
            if l.is_empty() || l.len() > MAX_SIZES {
                return Err(v.err(
                    field,
                    format!(
                        "has {} entries: allowed 1 to {MAX_SIZES} [per_layer, layers] pairs",
                        l.len()
                    ),
                ));
            }
            let mut sizes = Vec::new();
            for (i, &[k, layers]) in l.iter().enumerate() {
                let at = format!("{field}[{i}]");
                check_size([&format!("{at}[0]"), &format!("{at}[1]")], k, layers)?;
                // Runs are told apart (and their files named) by their sphere count.
                if let Some(j) = sizes.iter().position(|&(a, b): &(usize, usize)| {
                    let count = |k: usize, l: usize| match boundary {
                        Boundary::Bounded => k * k * l / 2,
                        _ => k * k * l,
                    };
                    count(a, b) == count(k, layers)
                }) {
                    return Err(v.err(
                        &at,
                        format!(
                            "[{k}, {layers}] has the sphere count of {field}[{j}]: each size is run once"
                        ),
                    ));
                }
                sizes.push((k, layers));
            }
            Ok(sizes)
        };
        let sizes_full = size_list("sample.sizes", &s.sizes, (s.per_layer, s.layers))?;
        let sizes_reduced = size_list("sample.reduced_sizes", &s.reduced_sizes, reduced)?;
        let l = &raw.loading;
        v.positive("loading.confining_stress", l.confining_stress, "Pa")?;
        v.positive("loading.strain_rate", l.strain_rate, "1/s")?;
        if let Some(r) = l.reduced_strain_rate {
            v.positive("loading.reduced_strain_rate", r, "1/s")?;
        }
        v.within(
            "loading.axial_strain",
            l.axial_strain,
            (0.0, false),
            (0.2, true),
            "",
        )?;
        v.list_len("loading.modes", l.modes.len(), 3)?;
        if boundary != Boundary::Periodic && l.modes.iter().any(|m| *m != Mode::Axisymmetric) {
            return Err(v.err(
                "loading.modes",
                "a walls-z column or a bounded block runs \"axisymmetric\" only (its interior measure is derived for it)",
            ));
        }
        if l.modes.contains(&Mode::TrueTriaxial) && l.b.is_empty() {
            return Err(v.err("loading.b", "true_triaxial needs at least one b"));
        }
        if !l.modes.contains(&Mode::TrueTriaxial) && !l.b.is_empty() {
            return Err(v.err(
                "loading.b",
                "is read by the \"true_triaxial\" mode only: add it to loading.modes, or leave b out",
            ));
        }
        if l.b.len() > crate::cases::common::MAX_LIST {
            return Err(v.err(
                "loading.b",
                format!(
                    "has {} values: allowed up to {}",
                    l.b.len(),
                    crate::cases::common::MAX_LIST
                ),
            ));
        }
        for (k, &b) in l.b.iter().enumerate() {
            v.within(&format!("loading.b[{k}]"), b, (0.0, true), (1.0, true), "")?;
        }
        v.list_len(
            "sweep.friction",
            raw.sweep.friction.len(),
            crate::cases::common::MAX_LIST,
        )?;
        let plane = l.modes.iter().any(|m| *m != Mode::Axisymmetric);
        for (k, &mu) in raw.sweep.friction.iter().enumerate() {
            let field = format!("sweep.friction[{k}]");
            v.within(&field, mu, (0.0, true), (0.6, true), "")?;
            if plane && mu > MAX_FRICTION_PLANE {
                return Err(v.err(
                    &field,
                    format!(
                        "{mu} is not allowed with plane_strain or true_triaxial: their rigid peak 2(√3 + √2μ)/(√3 − 2√2μ) diverges at μ = 0.612 ({:.0} at this μ), and its sensitivity to the overlap's tilt of the contact normals is {:.0} times that at μ = 0, beyond what any tolerance on it can serve; allowed [0, {MAX_FRICTION_PLANE}] for these modes (axisymmetric runs allow up to 0.6)",
                        thornton::plane_strain_ratios(mu).0,
                        3f64.sqrt() / (3f64.sqrt() - 2.0 * 2f64.sqrt() * mu)
                    ),
                ));
            }
        }
        v.distinct("sweep.friction", &raw.sweep.friction)?;
        v.distinct("loading.b", &l.b)?;
        let n = &raw.numerics;
        v.distinct("numerics.timestep_study", &n.timestep_study)?;
        v.distinct("numerics.confining_study", &n.confining_study)?;
        v.within(
            "numerics.local_damping",
            n.local_damping,
            (0.0, true),
            (1.0, false),
            "",
        )?;
        let radius = 0.5 * raw.particle.diameter;
        let g = e / (2.0 * (1.0 + poisson_ratio));
        let rayleigh = v.derived(
            "particle.diameter, particle.density, contact",
            "the Rayleigh time step",
            hertz::rayleigh_timestep(radius, raw.particle.density, g, poisson_ratio),
        )?;
        let (timestep, _) =
            crate::cases::common::choose_timestep(&v, n.timestep, n.rayleigh_fraction, Some(rayleigh))?;
        for (field, len) in [
            ("numerics.confining_study", n.confining_study.len()),
            ("numerics.timestep_study", n.timestep_study.len()),
        ] {
            if len > crate::cases::common::MAX_LIST {
                return Err(v.err(
                    field,
                    format!(
                        "has {len} values: allowed up to {}",
                        crate::cases::common::MAX_LIST
                    ),
                ));
            }
        }
        for (k, &p) in n.confining_study.iter().enumerate() {
            v.within(
                &format!("numerics.confining_study[{k}]"),
                p,
                (0.0, false),
                (1e8, true),
                "Pa",
            )?;
        }
        for (k, &f) in n.timestep_study.iter().enumerate() {
            v.within(
                &format!("numerics.timestep_study[{k}]"),
                f,
                (0.0, false),
                (4.0, true),
                "of the critical step",
            )?;
        }
        let output_points = n.output_points.unwrap_or(200);
        if !(10..=100_000).contains(&output_points) {
            return Err(v.err(
                "numerics.output_points",
                format!("{output_points}: allowed 10 to 100000"),
            ));
        }
        let spec = FccSpec {
            common: Common {
                id: raw.id,
                kind: raw.kind,
                title: raw.title,
                reference: raw.reference,
            },
            diameter: raw.particle.diameter,
            density: raw.particle.density,
            youngs_modulus: e,
            poisson_ratio,
            restitution,
            per_layer: s.per_layer,
            layers: s.layers,
            reduced,
            boundary,
            sizes_full,
            sizes_reduced,
            confining_stress: l.confining_stress,
            strain_rate: l.strain_rate,
            reduced_strain_rate: l.reduced_strain_rate,
            axial_strain: l.axial_strain,
            modes: l.modes.clone(),
            b: l.b.clone(),
            friction: raw.sweep.friction,
            rayleigh_fraction: n.rayleigh_fraction,
            timestep,
            local_damping: n.local_damping,
            output_points,
            timestep_study: n.timestep_study.clone(),
            confining_study: n.confining_study.clone(),
            tolerances: FccTolerances::from_file(&v, &raw.tolerances)?,
            notes: raw.notes,
            full: false,
            tangential_spring: Default::default(),
        };
        for (field, p0) in std::iter::once(("loading.confining_stress".to_string(), spec.confining_stress))
            .chain(
                spec.confining_study
                    .iter()
                    .enumerate()
                    .map(|(k, &p)| (format!("numerics.confining_study[{k}]"), p)),
            )
        {
            let (_, delta) = spec.at_stress(p0).isotropic_contact();
            if !OVERLAP.contains(delta / spec.diameter) {
                return Err(v.err(
                    &field,
                    format!(
                        "{} Pa gives an isotropic overlap of {} of the diameter with this material; allowed {}: above, Hertz's small-strain law does not hold; below, the contact force is lost in the round-off of the positions",
                        crate::spec::short(p0),
                        crate::spec::short(delta / spec.diameter),
                        OVERLAP.describe()
                    ),
                ));
            }
        }
        let dt_field = if n.timestep.is_some() {
            "numerics.timestep"
        } else {
            "numerics.rayleigh_fraction"
        };
        let limit = v.derived(
            "particle.diameter, particle.density, contact, loading.confining_stress",
            "the lattice's critical time step",
            spec.engine_critical_step(),
        )?;
        if spec.timestep > limit {
            return Err(v.err(
                dt_field,
                format!(
                    "time step {:.4e} s is above this engine's critical step {:.4e} s of the lattice (rotations blocked, stiffness at 3× the isotropic contact force; local damping {} and the contact's damping lower it from the undamped 2/ω_max = {:.4e} s: see the README)",
                    spec.timestep,
                    limit,
                    spec.local_damping,
                    spec.critical_step()
                ),
            ));
        }
        crate::cases::common::check_timestep(&v, dt_field, spec.timestep, limit, "lattice's critical step")?;
        let steps = spec.axial_strain / (spec.rate().min(spec.strain_rate) * spec.timestep);
        if steps.is_nan() || steps > crate::cases::common::MAX_STEPS {
            return Err(v.err(
                "loading.strain_rate",
                format!(
                    "{} 1/s at a time step of {} s reaches the axial strain in {} steps: allowed up to {}",
                    crate::spec::short(spec.strain_rate.min(spec.rate())),
                    crate::spec::short(spec.timestep),
                    crate::spec::short(steps),
                    crate::spec::short(crate::cases::common::MAX_STEPS)
                ),
            ));
        }
        // Both the default and the --full rate must give a run to sample.
        let mut full = spec.clone();
        full.full = true;
        let fewest = spec.steps().min(full.steps());
        if fewest < 10 {
            return Err(v.err(
                "loading.strain_rate",
                format!(
                    "{} 1/s at a time step of {} s reaches the axial strain in {fewest} steps: a run needs at least 10",
                    crate::spec::short(spec.strain_rate.max(spec.rate())),
                    crate::spec::short(spec.timestep),
                ),
            ));
        }
        if (spec.output_points as u64) > fewest {
            return Err(v.err(
                "numerics.output_points",
                format!(
                    "{} samples is more than the {fewest} steps of a run; allowed 10 to {}",
                    spec.output_points,
                    fewest.min(100_000)
                ),
            ));
        }
        let t = &spec.tolerances;
        for (field, value) in [
            ("peak_rigid", t.peak_rigid),
            ("peak_corrected", t.peak_corrected),
            ("intermediate", t.intermediate),
            ("servo", t.servo),
            ("walls", t.walls),
            ("plateau", t.plateau),
            ("exact", t.exact),
            ("strain_driven", t.strain_driven),
        ] {
            crate::cases::common::check_tolerance(
                &v,
                &format!("tolerances.{field}"),
                value,
                CEILING,
                WHY_CEILING,
            )?;
        }
        for (k, &mu) in spec.friction.iter().enumerate() {
            let mut rigid = vec![
                thornton::axisymmetric_ratio(mu),
                thornton::plane_strain_ratios(mu).0,
            ];
            rigid.extend(spec.b.iter().map(|&b| thornton::true_triaxial_ratio(mu, b)));
            if rigid.iter().any(|r| !(r.is_finite() && *r > 0.0)) {
                return Err(v.err(
                    &format!("sweep.friction[{k}]"),
                    "Thornton's peak ratio is not finite for this μ",
                ));
            }
        }
        Ok(spec)
    }
}
