//! Per-contact files: LAMMPS/LIGGGHTS `dump local` text (`ITEM: TIMESTEP`, `ITEM: NUMBER OF
//! <label>`, any other `ITEM:` blocks, then `ITEM: <label> name...` and its rows), one snapshot per
//! series row, from which a case derives what the code could not sum contact by contact.

use std::path::Path;

use serde::Deserialize;

/// `[files.contacts]`: which of the dump's columns are the overlap and the forces (each force one
/// column, its magnitude or a signed value, or three, its x, y and z components), in m and N, and
/// each run's file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactsMap {
    pub overlap: String,
    pub normal_force: Vec<String>,
    pub tangential_force: Vec<String>,
    /// Run label → file (relative to the folder).
    #[serde(default)]
    pub runs: std::collections::BTreeMap<String, String>,
}

impl ContactsMap {
    /// Why the map cannot be used, naming the field.
    pub fn check(&self) -> Result<(), String> {
        if self.overlap.trim().is_empty() {
            return Err("field `files.contacts.overlap`: must name a column".into());
        }
        for (field, names) in [
            ("normal_force", &self.normal_force),
            ("tangential_force", &self.tangential_force),
        ] {
            if !(names.len() == 1 || names.len() == 3) || names.iter().any(|n| n.trim().is_empty()) {
                return Err(format!(
                    "field `files.contacts.{field}`: {} column names (allowed: 1, the magnitude or a signed value, or 3, the x, y and z components)",
                    names.len()
                ));
            }
        }
        Ok(())
    }
}

/// One `dump local` snapshot: its step, the line its entries' header is on, the column names and
/// the rows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Snapshot {
    pub timestep: i64,
    pub line: usize,
    pub names: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

/// A snapshot's contacts as the case reads them: overlap (m), |f_n| and |f_t| (N).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactSet {
    pub overlap: Vec<f64>,
    pub normal: Vec<f64>,
    pub tangential: Vec<f64>,
}

/// Reads a `dump local` file; errors name the file and the line.
pub fn read(path: &Path) -> Result<Vec<Snapshot>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    parse(&text).map_err(|e| format!("{}: {e}", path.display()))
}

fn item(line: &str) -> Option<&str> {
    line.trim_start().strip_prefix("ITEM:").map(str::trim)
}

/// Parses `dump local` text.
pub fn parse(text: &str) -> Result<Vec<Snapshot>, String> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let here = i + 1;
        let Some(what) = item(lines[i]) else {
            if lines[i].trim().is_empty() {
                i += 1;
                continue;
            }
            return Err(format!("line {here}: expected an `ITEM:` line (not a dump local file, or a snapshot with more rows than it counts)"));
        };
        if what != "TIMESTEP" {
            return Err(format!(
                "line {here}: `ITEM: {what}` before `ITEM: TIMESTEP`: a snapshot starts with its step"
            ));
        }
        let step = lines
            .get(i + 1)
            .and_then(|l| l.trim().parse::<i64>().ok())
            .ok_or_else(|| {
                format!(
                    "line {}: the step after `ITEM: TIMESTEP` is not an integer",
                    here + 1
                )
            })?;
        i += 2;
        let mut count: Option<(String, usize)> = None;
        loop {
            let Some(l) = lines.get(i) else {
                return Err(format!(
                    "snapshot of step {step} (line {here}): the file ends before its entries"
                ));
            };
            let at = i + 1;
            let Some(what) = item(l) else {
                i += 1;
                continue;
            };
            if let Some(label) = what.strip_prefix("NUMBER OF ") {
                let n = lines
                    .get(i + 1)
                    .and_then(|l| l.trim().parse::<usize>().ok())
                    .ok_or_else(|| {
                        format!(
                            "line {}: the count after `ITEM: NUMBER OF {label}` is not an integer",
                            at + 1
                        )
                    })?;
                count = Some((label.trim().to_string(), n));
                i += 2;
                continue;
            }
            match &count {
                Some((label, n)) if what.starts_with(label.as_str()) => {
                    let names: Vec<String> =
                        what[label.len()..].split_whitespace().map(String::from).collect();
                    if names.is_empty() {
                        return Err(format!("line {at}: `ITEM: {label}` names no columns"));
                    }
                    let mut rows = Vec::with_capacity(*n);
                    for k in 0..*n {
                        let row_line = i + 2 + k;
                        let Some(row) = lines.get(row_line - 1) else {
                            return Err(format!(
                                "snapshot of step {step}: the file ends after {k} of its {n} entries (a truncated dump)"
                            ));
                        };
                        let cells: Vec<&str> = row.split_whitespace().collect();
                        if cells.len() != names.len() {
                            return Err(format!(
                                "line {row_line} has {} values, `ITEM: {label}` names {} columns",
                                cells.len(),
                                names.len()
                            ));
                        }
                        let values = cells
                            .iter()
                            .enumerate()
                            .map(|(c, v)| {
                                v.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
                                    format!(
                                        "line {row_line}, column {} (`{}`): `{v}` is not a finite number",
                                        c + 1,
                                        names[c]
                                    )
                                })
                            })
                            .collect::<Result<Vec<f64>, String>>()?;
                        rows.push(values);
                    }
                    out.push(Snapshot {
                        timestep: step,
                        line: at,
                        names,
                        rows,
                    });
                    i += 1 + n;
                    break;
                }
                _ if what == "TIMESTEP" => {
                    return Err(format!("snapshot of step {step} (line {here}): no entries before the next `ITEM: TIMESTEP` (line {at})"));
                }
                // Other blocks (the box bounds) are skipped.
                _ => i += 1,
            }
        }
    }
    if let Some(w) = out.windows(2).find(|w| w[1].timestep <= w[0].timestep) {
        return Err(format!(
            "line {}: step {} after step {}: the snapshots must follow the series' rows, one per sample",
            w[1].line, w[1].timestep, w[0].timestep
        ));
    }
    Ok(out)
}

/// The snapshots' overlaps and force magnitudes through `map`; a missing column is named with its
/// field.
pub fn contact_sets(snapshots: &[Snapshot], map: &ContactsMap) -> Result<Vec<ContactSet>, String> {
    snapshots
        .iter()
        .map(|s| {
            let index = |field: &str, name: &str| {
                s.names.iter().position(|n| n == name).ok_or_else(|| {
                    format!(
                        "snapshot of step {} (line {}): no column `{name}` (files.contacts.{field}; the file has: {})",
                        s.timestep,
                        s.line,
                        s.names.join(", ")
                    )
                })
            };
            let columns = |field: &str, names: &[String]| {
                names.iter().map(|n| index(field, n)).collect::<Result<Vec<usize>, String>>()
            };
            let o = index("overlap", &map.overlap)?;
            let n = columns("normal_force", &map.normal_force)?;
            let t = columns("tangential_force", &map.tangential_force)?;
            let magnitude = |row: &[f64], c: &[usize]| c.iter().map(|&k| row[k] * row[k]).sum::<f64>().sqrt();
            Ok(ContactSet {
                overlap: s.rows.iter().map(|r| r[o]).collect(),
                normal: s.rows.iter().map(|r| magnitude(r, &n)).collect(),
                tangential: s.rows.iter().map(|r| magnitude(r, &t)).collect(),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const DUMP: &str =
        "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n2\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n\
        ITEM: ENTRIES c_p[1] c_p[2] c_p[3] c_p[4] \n-3 4 1 1e-7 \n0 0 0 -1e-9 \n\
        ITEM: TIMESTEP\n10\nITEM: NUMBER OF ENTRIES\n1\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n\
        ITEM: ENTRIES c_p[1] c_p[2] c_p[3] c_p[4]\n6 8 -2 2e-7\n";

    fn map(normal: &[&str]) -> ContactsMap {
        ContactsMap {
            overlap: "c_p[4]".into(),
            normal_force: normal.iter().map(|s| s.to_string()).collect(),
            tangential_force: vec!["c_p[3]".into()],
            runs: Default::default(),
        }
    }

    #[test]
    fn a_dump_local_file_is_read_snapshot_by_snapshot() {
        let s = parse(DUMP).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!((s[0].timestep, s[1].timestep), (0, 10));
        assert_eq!(s[0].names, ["c_p[1]", "c_p[2]", "c_p[3]", "c_p[4]"]);
        assert_eq!(s[0].rows[1], [0.0, 0.0, 0.0, -1e-9]);
        assert_eq!(s[1].line, 20);
        let sets = contact_sets(&s, &map(&["c_p[1]", "c_p[2]"][..1])).unwrap();
        assert_eq!(sets[0].normal, [3.0, 0.0]);
        let m = ContactsMap {
            normal_force: vec!["c_p[1]".into(), "c_p[2]".into(), "c_p[3]".into()],
            ..map(&["x"])
        };
        let sets = contact_sets(&s, &m).unwrap();
        // |(-3, 4, 1)| and |f_t| = |1|, the overlap as written.
        assert_eq!(sets[0].normal[0], 26f64.sqrt());
        assert_eq!(sets[0].tangential, [1.0, 0.0]);
        assert_eq!(sets[1].overlap, [2e-7]);
    }

    #[test]
    fn a_broken_dump_is_refused_with_its_line() {
        let e = parse(&DUMP.replace("-3 4 1 1e-7 \n", "-3 4 1\n")).unwrap_err();
        assert!(e.contains("line 10 has 3 values"), "{e}");
        let e = parse(&DUMP.replace("\n6 8 -2 2e-7\n", "\n")).unwrap_err();
        assert!(e.contains("step 10") && e.contains("truncated"), "{e}");
        let e = parse(&DUMP.replace("0 0 0 -1e-9", "0 0 x -1e-9")).unwrap_err();
        assert!(e.contains("line 11, column 3 (`c_p[3]`)"), "{e}");
        let e = parse(&DUMP.replace("TIMESTEP\n10\n", "TIMESTEP\n0\n")).unwrap_err();
        assert!(e.contains("step 0 after step 0"), "{e}");
        assert!(parse("1 2 3\n").unwrap_err().contains("line 1"));
    }

    #[test]
    fn a_missing_column_or_a_bad_map_is_named() {
        let s = parse(DUMP).unwrap();
        let e = contact_sets(&s, &map(&["fn"])).unwrap_err();
        assert!(e.contains("no column `fn` (files.contacts.normal_force"), "{e}");
        assert!(e.contains("step 0 (line 9)"), "{e}");
        let e = map(&["a", "b"]).check().unwrap_err();
        assert!(
            e.contains("files.contacts.normal_force") && e.contains("2 column names"),
            "{e}"
        );
        assert!(map(&["a"]).check().is_ok());
    }
}
