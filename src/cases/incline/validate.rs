//! Reading an incline case file: every value checked for what it means before anything runs.

use super::*;

impl InclineSpec {
    pub fn from_raw(file: &Path, raw: RawInclineSpec) -> Result<Self, SpecError> {
        let v = Validator { file };
        v.identifier("id", &raw.id)?;
        v.text("title", &raw.title)?;
        v.text("reference", &raw.reference)?;
        let p = &raw.particle;
        v.bounded("particle.diameter", p.diameter, crate::cases::common::DIAMETER)?;
        v.bounded("particle.density", p.density, crate::cases::common::DENSITY)?;
        let contact = ContactSpec::from_raw(&v, &raw.contact)?;
        if p.shape == Shape::Disk && matches!(contact, ContactSpec::HertzMindlin { .. }) {
            return Err(v.err(
                "contact.model",
                "\"hertz-mindlin\" is a law of two 3D bodies meeting at a point and has no form per metre of a disk's thickness (two cylinders meet along a line, with no closed-form force–overlap law of this kind): a disk needs model = \"linear\"",
            ));
        }
        let inc = &raw.incline;
        v.bounded("incline.angle_deg", inc.angle_deg, ANGLE)?;
        v.list_len(
            "incline.friction_deg",
            inc.friction_deg.len(),
            crate::cases::common::MAX_LIST,
        )?;
        for (k, &phi) in inc.friction_deg.iter().enumerate() {
            v.bounded(&format!("incline.friction_deg[{k}]"), phi, FRICTION)?;
        }
        v.distinct("incline.friction_deg", &inc.friction_deg)?;
        v.positive("incline.duration", inc.duration, "s")?;
        v.bounded("incline.gravity", inc.gravity, GRAVITY)?;

        let radius = 0.5 * p.diameter;
        let rayleigh_step = match contact {
            ContactSpec::HertzMindlin {
                youngs_modulus,
                poisson_ratio,
                ..
            } => Some(v.derived(
                "particle.diameter, particle.density, contact.youngs_modulus",
                "the Rayleigh time step",
                hertz::rayleigh_timestep(
                    radius,
                    p.density,
                    youngs_modulus / (2.0 * (1.0 + poisson_ratio)),
                    poisson_ratio,
                ),
            )?),
            ContactSpec::Linear { .. } => None,
        };
        let n = &raw.numerics;
        let (timestep, given_as) =
            crate::cases::common::choose_timestep(&v, n.timestep, n.rayleigh_fraction, rayleigh_step)?;
        if inc.duration / timestep > crate::cases::common::MAX_STEPS {
            return Err(v.err(
                &format!("incline.duration, numerics.{given_as}"),
                format!(
                    "{} s is {} steps of {} s: allowed up to {} steps",
                    crate::spec::short(inc.duration),
                    crate::spec::short(inc.duration / timestep),
                    crate::spec::short(timestep),
                    crate::spec::short(crate::cases::common::MAX_STEPS)
                ),
            ));
        }
        if inc.duration < 10.0 * timestep {
            return Err(v.err(
                "incline.duration",
                format!(
                    "{} s is under ten time steps of {} s: allowed ≥ {} s",
                    crate::spec::short(inc.duration),
                    crate::spec::short(timestep),
                    crate::spec::short(10.0 * timestep)
                ),
            ));
        }
        // A thousandth of a second, or a tenth of a shorter run, and at least a step.
        let output_interval = n
            .output_interval
            .unwrap_or((1e-3f64).min(0.1 * inc.duration).max(timestep));
        v.within(
            "numerics.output_interval",
            output_interval,
            (timestep, true),
            (inc.duration, true),
            "s (from the time step to the duration)",
        )?;
        let plateau_start = n.plateau_start.unwrap_or(0.05 * inc.duration);
        v.within(
            "numerics.plateau_start",
            plateau_start,
            (0.0, true),
            (inc.duration, false),
            "s",
        )?;
        let tolerances = InclineTolerances::from_file(&v, &raw.tolerances)?;
        let t = &tolerances;
        for (field, value) in [
            ("rotation_at_end", t.rotation_at_end),
            ("angular_velocity_at_end", t.angular_velocity_at_end),
            ("velocity_at_end", t.velocity_at_end),
            ("torque_plateau", t.torque_plateau),
            ("slip_ratio", t.slip_ratio),
            ("regime_threshold", t.regime_threshold),
            ("compliant", t.compliant),
        ] {
            crate::cases::common::check_tolerance(
                &v,
                &format!("tolerances.{field}"),
                value,
                CEILING_RELATIVE,
                WHY_RELATIVE,
            )?;
        }
        crate::cases::common::check_tolerance(
            &v,
            "tolerances.transition_friction_deg",
            t.transition_friction_deg,
            CEILING_TRANSITION_DEG,
            WHY_TRANSITION,
        )?;

        let mut spec = InclineSpec {
            common: Common {
                id: raw.id,
                kind: raw.kind,
                title: raw.title,
                reference: raw.reference,
            },
            shape: p.shape,
            diameter: p.diameter,
            density: p.density,
            contact,
            angle_deg: inc.angle_deg,
            friction_deg: inc.friction_deg.clone(),
            duration: inc.duration,
            gravity: inc.gravity,
            initial_state: inc.initial_state,
            timestep,
            timestep_given_as: given_as,
            rayleigh_step,
            step_limit: StepLimit {
                dt: 0.0,
                mode: "",
                overlap: 0.0,
            },
            output_interval,
            plateau_start,
            tolerances,
            notes: raw.notes,
        };
        spec.step_limit = with_law(&spec, 0.0, StepLimitProbe);
        let limit = spec.step_limit;
        let fields = "particle.diameter, particle.density, contact";
        v.derived(fields, "the stability limit of the time step", limit.dt)?;
        v.derived(fields, "the static overlap", limit.overlap)?;
        if spec.timestep > limit.dt {
            return Err(v.err(
                format!("numerics.{given_as}").as_str(),
                format!(
                    "time step {:.4e} s is above the stability limit {:.4e} s of velocity Verlet with the velocities predicted for the damping (the {} mode, stiffness at twice the static overlap {:.3e} m; see the README)",
                    spec.timestep, limit.dt, limit.mode, limit.overlap
                ),
            ));
        }
        crate::cases::common::check_timestep(
            &v,
            &format!("numerics.{given_as}"),
            spec.timestep,
            limit.dt,
            "stability limit of velocity Verlet",
        )?;
        spec.check_analytic(&v)?;
        spec.check_resolved(&v)?;
        // A tolerance as wide as half the transition angle passes a code that never rolls (or
        // always does) near it: the check could not fail.
        let transition = limiting_friction_angle(spec.shape, spec.angle()).to_degrees();
        if spec.tolerances.transition_friction_deg >= 0.5 * transition {
            return Err(v.err(
                "tolerances.transition_friction_deg",
                format!(
                    "{}° is not below half the transition angle, {}° at β = {}°: the check could not fail; allowed (0, {}°) (the search then brackets to 0.4 of it)",
                    crate::spec::short(spec.tolerances.transition_friction_deg),
                    crate::spec::short(transition),
                    crate::spec::short(spec.angle_deg),
                    crate::spec::short(0.5 * transition)
                ),
            ));
        }
        if let (Some(_), Some((tolerance, _, _))) = (
            spec.tolerances.reasons.get("compliant"),
            spec.undamped_tolerance(),
        ) {
            return Err(v.err(
                "tolerances.compliant",
                format!(
                    "is not used by this case: an undamped release from touching is judged against its exact motion, whose tolerance follows from the time step and the contact frequencies ({} here, see the report); leave it out",
                    crate::report::format::tol(tolerance)
                ),
            ));
        }
        Ok(spec)
    }

    /// Every analytic value the checks use, finite for every friction angle: what the judge
    /// compares with must be a number.
    fn check_analytic(&self, v: &Validator) -> Result<(), SpecError> {
        let t = self.duration;
        for (k, &phi) in self.friction_deg.iter().enumerate() {
            let a = self.analytic(phi);
            let values = [
                a.rotation(t),
                a.angular_velocity(t),
                a.velocity(t),
                a.torque(),
                a.slip_velocity(t),
                a.limiting_friction_angle(),
            ];
            if values.iter().any(|x| !x.is_finite()) {
                return Err(v.err(
                    &format!("incline.friction_deg[{k}]"),
                    "the rigid-body solution is not finite for this angle with these particle.*, incline.angle_deg and incline.gravity values",
                ));
            }
            if let Some(c) = self.compliant_release(phi) {
                let (x, w, u) = c.state(t);
                if ![x, w, u].iter().all(|x| x.is_finite()) {
                    return Err(v.err(
                        &format!("numerics.{}", self.timestep_given_as),
                        "the compliant start-up solution is not finite with this contact and time step",
                    ));
                }
            }
        }
        Ok(())
    }

    /// The body must stay resolved to the end: the engine stops a run whose body moves more than
    /// `MAX_OVERLAP_RATIO` of its radius in one step (its contact would be skipped over), and the
    /// rigid body's end speed says beforehand whether that happens.
    fn check_resolved(&self, v: &Validator) -> Result<(), SpecError> {
        let limit = crate::engine::MAX_OVERLAP_RATIO * self.radius();
        let fastest = self
            .friction_deg
            .iter()
            .map(|&phi| {
                // What the engine bounds: the speed of the body's fastest point, v + |ω| r.
                let a = self.analytic(phi);
                a.velocity(self.duration) + a.angular_velocity(self.duration).abs() * self.radius()
            })
            .fold(0.0, f64::max);
        if fastest * self.timestep > limit {
            return Err(v.err(
                "incline.duration",
                format!(
                    "{} s: by then a point of the body moves at {} m/s, {} of its radius per step, beyond the {} a contact can be resolved with; allowed up to {} s at this time step",
                    crate::spec::short(self.duration),
                    crate::spec::short(fastest),
                    crate::spec::short(fastest * self.timestep / self.radius()),
                    crate::engine::MAX_OVERLAP_RATIO,
                    crate::spec::short(self.duration * limit / (fastest * self.timestep))
                ),
            ));
        }
        Ok(())
    }
}
