//! A case kind added through the registry alone: a sphere falling freely under gravity, judged
//! against z(t) = z0 − ½ g t². Nothing of the crate is edited; the kind is one type that reads its
//! file and one that runs, judges and presents itself, with its template beside it.

use std::path::Path;

use demverify::cases::{Case, CaseKind, Registry, RunError};
use demverify::check::{Check, Tolerance};
use demverify::engine::{Dimension, LinearSpring, World};
use demverify::outcome::{Column, Outcome, Params, Run, Series};
use demverify::plan::Plan;
use demverify::report::Presentation;
use demverify::spec::{Bound, Common, SpecError, Validator};
use indicatif::ProgressBar;
use nalgebra::Vector3;
use serde::Deserialize;

struct FreeFall;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFall {
    id: String,
    kind: String,
    title: String,
    reference: String,
    gravity: f64,
    duration: f64,
    timestep: f64,
}

#[derive(Clone, Debug)]
struct Fall {
    common: Common,
    gravity: f64,
    duration: f64,
    timestep: f64,
}

impl CaseKind for FreeFall {
    fn name(&self) -> &'static str {
        "free-fall"
    }

    fn parse(&self, path: &Path, text: &str) -> Result<Box<dyn Case>, SpecError> {
        let raw: RawFall = demverify::spec::typed(path, text, |_| None)?;
        let v = Validator { file: path };
        v.identifier("id", &raw.id)?;
        Ok(Box::new(Fall {
            common: Common {
                id: raw.id,
                kind: raw.kind,
                title: raw.title,
                reference: raw.reference,
            },
            gravity: v.bounded("gravity", raw.gravity, Bound::closed(1e-3, 1e5, "m/s²"))?,
            duration: v.bounded("duration", raw.duration, Bound::closed(1e-3, 10.0, "s"))?,
            timestep: v.bounded("timestep", raw.timestep, Bound::closed(1e-6, 1e-2, "s"))?,
        }))
    }
}

impl Case for Fall {
    fn common(&self) -> &Common {
        &self.common
    }

    fn plan(&self, _threads: usize) -> Plan {
        let steps = self.duration / self.timestep;
        Plan {
            particle_steps: steps,
            largest_run: steps,
            largest_shares: 1,
            runs: 1,
            samples: 2.0 * steps,
            peak_bytes: 1e6,
            rate: 1e7,
            work_fields: "duration / timestep",
            memory_fields: "duration / timestep",
        }
    }

    fn run(&self, _progress: &ProgressBar) -> Result<Outcome, RunError> {
        let law = LinearSpring {
            normal_stiffness: 1.0,
            shear_stiffness: 1.0,
            damping_ratio: 0.0,
            friction: 0.0,
        };
        let mut world = World::new(Dimension::Three, law, self.timestep);
        world.params.gravity = Vector3::new(0.0, 0.0, -self.gravity);
        world.particles.push(Vector3::zeros(), 0.5, 1.0, 0.1);
        world.prepare();
        let mut series = Series::new(vec![Column::new("time", "s"), Column::new("height", "m")]);
        for _ in 0..(self.duration / self.timestep).round() as u64 {
            world.step();
            series.rows.push(vec![world.time, world.particles.position[0].z]);
        }
        Ok(Outcome {
            parameters: Params::new(),
            runs: vec![Run {
                label: "fall".into(),
                params: Params::new(),
                series,
                summary: Params::new(),
            }],
            scalars: Vec::new(),
        })
    }

    fn judge(&self, outcome: &Outcome) -> Result<Vec<Check>, String> {
        let run = outcome.runs.first().ok_or("no run")?;
        let time = run.series.column("time").ok_or("no time")?;
        let height = run.series.column("height").ok_or("no height")?;
        let (t, z) = (*time.last().ok_or("no samples")?, *height.last().unwrap());
        Ok(vec![Check::compare(
            "height_at_end",
            "m",
            Params::new(),
            z,
            -0.5 * self.gravity * t * t,
            // Velocity Verlet integrates a constant force exactly: only round-off is left.
            Tolerance::relative(1e-12),
            "exact for constant forces",
        )])
    }

    fn parameters(&self) -> Params {
        Params::new()
    }

    fn expected_runs(&self) -> Vec<(String, Params)> {
        vec![("fall".into(), Params::new())]
    }

    fn series_columns(&self) -> Vec<Column> {
        vec![Column::new("time", "s"), Column::new("height", "m")]
    }

    fn complete(&self, _label: &str, series: &mut Series) -> Result<Vec<String>, String> {
        match (series.index("time"), series.index("height")) {
            (Some(_), Some(_)) => Ok(Vec::new()),
            _ => Err("a fall series needs time and height".into()),
        }
    }

    fn present(&self, _outcome: &Outcome, _checks: &[Check]) -> Presentation {
        Presentation {
            template: "<p class=\"toy\">A sphere falls for {{ p.duration }} s.</p>{% include \"partials/checks.html\" %}",
            symbols: Default::default(),
            schematic: String::new(),
            figures: Vec::new(),
            tables: Default::default(),
            quantities: [("height_at_end".to_string(), "the height at the end".to_string())].into(),
            context: serde_json::json!({"duration": self.duration}),
        }
    }
}

#[test]
fn a_toy_kind_runs_through_the_registry_alone() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("fall.toml");
    std::fs::write(
        &file,
        "id = \"fall\"\nkind = \"free-fall\"\ntitle = \"Free fall\"\nreference = \"Newton\"\ngravity = 9.81\nduration = 0.5\ntimestep = 1e-4\n",
    )
    .unwrap();
    let registry = Registry::builtin().with(Box::new(FreeFall));
    // Unknown to the built-in registry, known to the extended one.
    let refused = Registry::builtin().load(&file).unwrap_err().to_string();
    assert!(refused.contains("`free-fall` is not a case kind"), "{refused}");
    let out = dir.path().join("report");
    let code = demverify::app::run(
        &registry,
        std::slice::from_ref(&file),
        &out,
        false,
        false,
        "test".into(),
    );
    assert_eq!(code, 0);
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(
        html.contains("A sphere falls for 0.5 s."),
        "the kind's template is rendered"
    );
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    let check = &results["cases"][0]["checks"][0];
    assert_eq!(check["quantity"], "height_at_end");
    assert_eq!(check["passed"], true);
    // The judge can fail: a fall under 9.80 m/s² judged as the 9.81 m/s² case is caught.
    let wrong = std::fs::read_to_string(&file)
        .unwrap()
        .replace("gravity = 9.81", "gravity = 9.80");
    let outcome = registry
        .parse(&file, &wrong)
        .unwrap()
        .run(&ProgressBar::hidden())
        .unwrap();
    let judged = registry.load(&file).unwrap().spec.judge(&outcome).unwrap();
    assert!(!judged[0].passed, "{:?}", judged[0]);
}
