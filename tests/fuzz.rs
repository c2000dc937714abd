//! Mutated case files: every mutant of a shipped case is refused naming its field, or accepted
//! within the work, sample and memory bounds; none panics. A sample of the refused ones is given to
//! the binary against an earlier report, which must stay as it was.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use demverify::cases::{self, RunOptions};
use demverify::plan;
use demverify::spec::SpecError;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

const FILES: [&str; 6] = [
    "cases/incline-sphere-artigaut2019.toml",
    "cases/incline-disk-kebray1995.toml",
    "cases/fcc-triaxial-knight2014.toml",
    "cases/fcc-triaxial-huang2014.toml",
    "cases/fcc-truetriaxial-barreto2009.toml",
    "cases/fcc-walls-otsubo2016.toml",
];

/// Every leaf of a table, as a path of keys (array entries by index).
fn leaves(value: &toml::Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match value {
        toml::Value::Table(t) => {
            for (k, v) in t {
                path.push(k.clone());
                leaves(v, path, out);
                path.pop();
            }
        }
        toml::Value::Array(a) if !a.is_empty() && !a.iter().any(|x| x.is_table()) => {
            out.push(path.clone());
            for (i, v) in a.iter().enumerate() {
                path.push(format!("#{i}"));
                leaves(v, path, out);
                path.pop();
            }
        }
        _ => out.push(path.clone()),
    }
}

fn at<'a>(value: &'a mut toml::Value, path: &[String]) -> Option<&'a mut toml::Value> {
    let mut v = value;
    for key in path {
        v = match key.strip_prefix('#') {
            Some(i) => v.as_array_mut()?.get_mut(i.parse::<usize>().ok()?)?,
            None => v.as_table_mut()?.get_mut(key)?,
        };
    }
    Some(v)
}

/// Replacement values: wrong types, extreme and non-finite numbers, odd strings, huge arrays.
fn replacement(choice: usize, old: &toml::Value, scale: i32) -> toml::Value {
    use toml::Value as V;
    let numbers = [
        0.0,
        -1.0,
        1e308,
        -1e308,
        5e-324,
        1e-308,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        0.999,
        1.0,
        1e-12,
    ];
    match choice {
        c if c < numbers.len() => V::Float(numbers[c]),
        12 => V::Integer(i64::MAX),
        13 => V::Integer(-1),
        14 => V::Integer(0),
        15 => V::String(String::new()),
        16 => V::String("../../etc/passwd".into()),
        17 => V::String("<script>alert(1)</script> é ✓ \u{202e}".into()),
        18 => V::String("x".repeat(10_000)),
        19 => V::Boolean(true),
        20 => V::Table(toml::map::Map::new()),
        21 => V::Array(vec![V::Float(1.0); 10_000]),
        22 => V::Array(Vec::new()),
        23 => V::Datetime("1979-05-27T07:32:00Z".parse().unwrap()),
        // The same value scaled by a power of ten: a typo in an exponent.
        _ => match old {
            V::Float(f) => V::Float(f * 10f64.powi(scale)),
            V::Integer(i) => V::Float(*i as f64 * 10f64.powi(scale)),
            other => other.clone(),
        },
    }
}

#[derive(Debug, Clone)]
enum Mutation {
    Delete(usize),
    Replace(usize, usize, i32),
    DuplicateLine(usize),
    Bom,
    NotUtf8,
    Truncate(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        2 => any::<usize>().prop_map(Mutation::Delete),
        8 => (any::<usize>(), 0usize..30, -12i32..=12).prop_map(|(l, c, s)| Mutation::Replace(l, c, s)),
        1 => any::<usize>().prop_map(Mutation::DuplicateLine),
        1 => Just(Mutation::Bom),
        1 => Just(Mutation::NotUtf8),
        1 => any::<usize>().prop_map(Mutation::Truncate),
    ]
}

/// The mutant's bytes, or None where the mutation does not apply to this file.
fn mutate(text: &str, m: &Mutation) -> Option<Vec<u8>> {
    let mut value: toml::Value = toml::from_str(text).unwrap();
    let mut paths = Vec::new();
    leaves(&value, &mut Vec::new(), &mut paths);
    match m {
        Mutation::Delete(k) => {
            let path = &paths[k % paths.len()];
            let (last, parent) = path.split_last()?;
            if let Some(index) = last.strip_prefix('#') {
                let arr = at(&mut value, parent)?.as_array_mut()?;
                arr.remove(index.parse::<usize>().ok()?);
            } else {
                at(&mut value, parent)?.as_table_mut()?.remove(last);
            }
            Some(toml::to_string(&value).ok()?.into_bytes())
        }
        Mutation::Replace(k, c, s) => {
            let path = &paths[k % paths.len()];
            let slot = at(&mut value, path)?;
            *slot = replacement(*c, slot, *s);
            Some(toml::to_string(&value).ok()?.into_bytes())
        }
        Mutation::DuplicateLine(k) => {
            let lines: Vec<&str> = text.lines().collect();
            let keyed: Vec<usize> = (0..lines.len()).filter(|&i| lines[i].contains(" = ")).collect();
            let i = keyed[k % keyed.len()];
            let mut out: Vec<&str> = lines.clone();
            out.insert(i, lines[i]);
            Some(out.join("\n").into_bytes())
        }
        Mutation::Bom => Some(format!("\u{feff}{text}").into_bytes()),
        Mutation::NotUtf8 => {
            let mut b = text.as_bytes().to_vec();
            b.insert(b.len() / 2, 0xff);
            Some(b)
        }
        Mutation::Truncate(k) => {
            let cut = k % text.len();
            Some(text.as_bytes()[..cut].to_vec())
        }
    }
}

#[derive(Default, Debug)]
struct Tally {
    tried: usize,
    refused_spec: usize,
    refused_plan: usize,
    accepted: usize,
    longest_accepted_s: f64,
    refused_files: Vec<PathBuf>,
    messages: Vec<String>,
}

/// A refusal must name a field and say what is allowed, in a message a person can read.
fn check_refusal(e: &SpecError, file: &Path) -> Result<(), String> {
    let message = e.to_string();
    if e.field.is_empty() {
        return Err(format!("no field: {message}"));
    }
    if e.file != file {
        return Err(format!("wrong file: {message}"));
    }
    if message.len() > 1200 {
        return Err(format!("{} characters: {}", message.len(), &message[..200]));
    }
    let longest_digits = message
        .split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0);
    if longest_digits > 20 {
        return Err(format!("a number printed in full: {message}"));
    }
    // The value goes in the message, never in the field's place.
    if e.field
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_digit() || c == '-')
    {
        return Err(format!("a value in the field's place: {message}"));
    }
    Ok(())
}

#[test]
fn mutated_case_files_are_refused_or_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let texts: Vec<String> = FILES
        .iter()
        .map(|f| std::fs::read_to_string(f).unwrap())
        .collect();
    let machine = plan::machine_memory();
    let tally = Mutex::new(Tally::default());
    let mut runner = TestRunner::new(Config {
        cases: 3000,
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(&(0..FILES.len(), mutation()), |(f, m)| {
            let Some(bytes) = mutate(&texts[f], &m) else {
                return Ok(());
            };
            let path = dir.path().join(format!("mutant-{f}.toml"));
            std::fs::write(&path, &bytes).unwrap();
            let loaded = catch_unwind(AssertUnwindSafe(|| cases::load(&path)))
                .map_err(|_| TestCaseError::fail(format!("panic on {m:?} of {}", FILES[f])))?;
            let mut t = tally.lock().unwrap();
            t.tried += 1;
            match loaded {
                Err(e) => {
                    check_refusal(&e, &path)
                        .map_err(|why| TestCaseError::fail(format!("{m:?} of {}: {why}", FILES[f])))?;
                    t.refused_spec += 1;
                    if t.messages.len() < 60 {
                        t.messages.push(format!("{m:?}: {e}"));
                    }
                    if t.refused_files.len() < 12 {
                        let keep = dir.path().join(format!("refused-{}.toml", t.refused_files.len()));
                        std::fs::write(&keep, &bytes).unwrap();
                        t.refused_files.push(keep);
                    }
                }
                Ok(case) => {
                    let planned = catch_unwind(AssertUnwindSafe(|| {
                        let mut full = case.spec.clone();
                        full.apply(&RunOptions { full: true });
                        [case.spec.plan(2), full.plan(2)]
                    }))
                    .map_err(|_| TestCaseError::fail(format!("plan panics on {m:?} of {}", FILES[f])))?;
                    // Both the default and the --full plan are finite numbers, whatever the mutant.
                    for p in &planned {
                        let values = [p.particle_steps, p.samples, p.peak_bytes, p.seconds(2)];
                        prop_assert!(
                            values.iter().all(|v| v.is_finite() && *v >= 0.0),
                            "{m:?}: plan {p:?}"
                        );
                    }
                    if plan::refusal(&planned[0], 2, machine).is_some() {
                        t.refused_plan += 1;
                    } else {
                        t.accepted += 1;
                        t.longest_accepted_s = t.longest_accepted_s.max(planned[0].seconds(2));
                    }
                }
            }
            Ok(())
        })
        .unwrap();
    let t = tally.into_inner().unwrap();
    eprintln!(
        "mutants: {} tried, {} refused by validation, {} refused by the work bounds, {} accepted (longest estimate {:.1} s on 2 threads)",
        t.tried, t.refused_spec, t.refused_plan, t.accepted, t.longest_accepted_s
    );
    if std::env::var_os("DEMVERIFY_FUZZ_SHOW").is_some() {
        for m in &t.messages {
            eprintln!("{m}");
        }
    }
    assert!(t.refused_spec > t.tried / 2, "most mutants break a rule: {t:?}");
    assert!(t.accepted > 0, "some mutants are still valid cases: {t:?}");

    // The binary, given refused mutants, exits 2 and leaves the earlier report as it was.
    let out = dir.path().join("report");
    let small = dir.path().join("small.toml");
    std::fs::write(
        &small,
        texts[1].replace(
            "friction_deg = [5.0, 10.0, 15.0, 18.0, 19.0, 20.0, 25.0, 30.0]",
            "friction_deg = [10.0]",
        ),
    )
    .unwrap();
    let first = std::process::Command::new(env!("CARGO_BIN_EXE_demverify"))
        .arg("run")
        .arg(&small)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        out.join("results.json").exists(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let before = std::fs::read(out.join("results.json")).unwrap();
    for file in &t.refused_files {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_demverify"))
            .arg("run")
            .arg(file)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(std::fs::read(out.join("results.json")).unwrap(), before);
    }
}

/// A number too large for TOML's integers is refused by the TOML parser, before the file's kind
/// reads it: the message still names the field and what it allows.
#[test]
fn an_integer_too_large_for_toml_names_what_the_field_allows() {
    let dir = tempfile::tempdir().unwrap();
    for file in std::fs::read_dir("cases").unwrap().map(|e| e.unwrap().path()) {
        if file.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let text = std::fs::read_to_string(&file).unwrap();
        // The first `key = <float>` of a table.
        let mut table = String::new();
        let (line, key) = text
            .lines()
            .enumerate()
            .find_map(|(i, l)| {
                if let Some(header) = l.strip_prefix('[') {
                    table = header.split(']').next().unwrap().trim().to_string();
                }
                let (key, value) = l.split_once(" = ")?;
                let number = value.split('#').next()?.trim();
                (!table.is_empty() && number.contains('.') && number.parse::<f64>().is_ok())
                    .then(|| (i, format!("{table}.{}", key.trim())))
            })
            .unwrap_or_else(|| panic!("{}: no number in a table", file.display()));
        let mutant: Vec<String> = text
            .lines()
            .enumerate()
            .map(|(i, l)| {
                if i == line {
                    format!("{} = 99999999999999999999999", l.split_once(" = ").unwrap().0)
                } else {
                    l.to_string()
                }
            })
            .collect();
        let path = dir.path().join(file.file_name().unwrap());
        std::fs::write(&path, mutant.join("\n")).unwrap();
        let Err(e) = cases::load(&path) else {
            panic!("{}: accepted", path.display())
        };
        let message = e.to_string();
        assert_eq!(e.field, key, "{message}");
        assert!(message.contains("(allowed: "), "{message}");
    }
}
