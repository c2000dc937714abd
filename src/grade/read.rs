//! Reading the tables DEM codes write: demverify's CSV, plain CSV with a header row (EDEM, PFC
//! tables, in-house codes), LAMMPS/LIGGGHTS `fix print` and `fix ave/time` files, YADE's
//! `plot.saveDataTxt` (tab-separated, maybe gzipped).

use std::io::Read;
use std::path::Path;

use serde::Deserialize;

/// A file's layout.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Format {
    /// A header row of `name [unit]` cells (what `demverify run` writes), or of bare names.
    #[default]
    Csv,
    /// `fix print ... title "..."`: a `# Fix print output` line, then the title line of names.
    LammpsPrint,
    /// `fix ave/time` (scalar mode): two `#` lines, the second `# TimeStep name...`.
    LammpsAveTime,
    /// `plot.saveDataTxt`: a `# name<TAB>name...` line, tab-separated rows; `.gz` read as gzip.
    Yade,
}

impl Format {
    pub const ALLOWED: &'static str = "\"csv\", \"lammps-print\", \"lammps-ave-time\", \"yade\"";
}

/// A table read from a file: its column names (with the unit the header gives, if any), and its
/// rows with the line each came from.
#[derive(Clone, Debug, Default)]
pub struct Table {
    pub names: Vec<String>,
    pub units: Vec<Option<String>>,
    pub rows: Vec<Vec<f64>>,
    pub lines: Vec<usize>,
}

impl Table {
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}

/// Reads `path` in `format`; errors name the file and the line.
pub fn read(path: &Path, format: Format) -> Result<Table, String> {
    let at = |e: String| format!("{}: {e}", path.display());
    let bytes = std::fs::read(path).map_err(|e| at(e.to_string()))?;
    let bytes = if path.extension().is_some_and(|x| x == "gz") {
        let mut text = Vec::new();
        flate2::read::MultiGzDecoder::new(&bytes[..])
            .read_to_end(&mut text)
            .map_err(|e| at(format!("cannot be read as gzip (truncated or not gzip): {e}")))?;
        text
    } else {
        bytes
    };
    let text = String::from_utf8(bytes).map_err(|_| at("not UTF-8 text".into()))?;
    let table = match format {
        Format::Csv => csv_table(&text),
        Format::LammpsPrint => whitespace_table(&text, Header::FixPrint),
        Format::LammpsAveTime => whitespace_table(&text, Header::AveTime),
        Format::Yade => whitespace_table(&text, Header::Yade),
    }
    .map_err(at)?;
    for (i, name) in table.names.iter().enumerate() {
        if table.names[..i].contains(name) {
            return Err(at(format!(
                "column `{name}` appears twice in the header: which one is meant?"
            )));
        }
    }
    // A header without rows is a run that stopped (its code caught it going unstable): the judge
    // decides whether that was expected.
    Ok(table)
}

/// A header cell: `name [unit]` or a bare name.
fn header_cell(cell: &str) -> (String, Option<String>) {
    match (cell.find('['), cell.rfind(']')) {
        (Some(a), Some(b)) if b > a => (
            cell[..a].trim().to_string(),
            Some(cell[a + 1..b].trim().to_string()),
        ),
        _ => (cell.trim().to_string(), None),
    }
}

fn number(cell: &str, line: usize, column: usize, name: &str) -> Result<f64, String> {
    cell.trim().parse::<f64>().map_err(|_| {
        let hint = if cell.contains(';') {
            " (semicolon-separated? the csv format is comma-separated)"
        } else {
            ""
        };
        format!("line {line}, column {column} (`{name}`): `{cell}` is not a number{hint}")
    })
}

fn csv_table(text: &str) -> Result<Table, String> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(true)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let header = reader.headers().map_err(|e| e.to_string())?.clone();
    if header.is_empty() || header.iter().all(str::is_empty) {
        return Err("empty file: no header row".into());
    }
    let mut table = Table::default();
    for cell in header.iter() {
        let (name, unit) = header_cell(cell);
        table.names.push(name);
        table.units.push(unit);
    }
    for record in reader.records() {
        let record = record.map_err(|e| e.to_string())?;
        let line = record.position().map_or(0, |p| p.line() as usize);
        if record.iter().all(str::is_empty) {
            continue;
        }
        push_row(&mut table, record.iter(), line)?;
    }
    Ok(table)
}

fn push_row<'a>(table: &mut Table, cells: impl Iterator<Item = &'a str>, line: usize) -> Result<(), String> {
    let cells: Vec<&str> = cells.collect();
    if cells.len() != table.names.len() {
        return Err(format!(
            "line {line} has {} values, the header names {} columns (a truncated or broken row)",
            cells.len(),
            table.names.len()
        ));
    }
    let row = cells
        .iter()
        .enumerate()
        .map(|(c, cell)| number(cell, line, c + 1, &table.names[c]))
        .collect::<Result<Vec<_>, _>>()?;
    table.rows.push(row);
    table.lines.push(line);
    Ok(())
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Header {
    FixPrint,
    AveTime,
    Yade,
}

fn whitespace_table(text: &str, header: Header) -> Result<Table, String> {
    let mut table = Table::default();
    let mut named = false;
    let mut hashes = 0;
    for (n, raw) in text.lines().enumerate() {
        let line = n + 1;
        let trimmed = raw.trim();
        if trimmed.is_empty() {
            continue;
        }
        if let Some(comment) = trimmed.strip_prefix('#') {
            hashes += 1;
            if named {
                continue;
            }
            let names_line = match header {
                // `# Fix print output for fix ID` comes first; the title follows.
                Header::FixPrint => !comment.trim_start().starts_with("Fix print output"),
                // `# Time-averaged data for fix ID`, then `# TimeStep names...`.
                Header::AveTime => hashes == 2,
                Header::Yade => true,
            };
            if names_line {
                let cells: Vec<&str> = if header == Header::Yade && comment.contains('\t') {
                    comment
                        .split('\t')
                        .map(str::trim)
                        .filter(|c| !c.is_empty())
                        .collect()
                } else {
                    comment.split_whitespace().collect()
                };
                // Names as the code wrote them: LAMMPS' `c_s[1]` is a name, not a unit.
                for cell in cells {
                    table.names.push(cell.to_string());
                    table.units.push(None);
                }
                named = true;
            }
            continue;
        }
        if !named {
            return Err(format!(
                "line {line}: data before the line of column names (a `#` line naming the columns)"
            ));
        }
        let cells: Box<dyn Iterator<Item = &str>> = if header == Header::Yade && raw.contains('\t') {
            Box::new(raw.split('\t').map(str::trim).filter(|c| !c.is_empty()))
        } else {
            Box::new(raw.split_whitespace())
        };
        push_row(&mut table, cells, line)?;
    }
    if !named {
        return Err("no line of column names".into());
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str, format: Format) -> Result<Table, String> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.txt");
        std::fs::write(&path, text).unwrap();
        read(&path, format)
    }

    #[test]
    fn lammps_print_and_ave_time_files_are_read_with_their_lines() {
        let t = parse(
            "# Fix print output for fix out\n# t_s omega_y theta\n0 0 0\n1e-3 2.5 1e-3\n",
            Format::LammpsPrint,
        )
        .unwrap();
        assert_eq!(t.names, ["t_s", "omega_y", "theta"]);
        assert_eq!(t.rows[1], [1e-3, 2.5, 1e-3]);
        assert_eq!(t.lines, [3, 4]);
        let t = parse(
            "# Time-averaged data for fix 2\n# TimeStep c_s[1] v_ratio\n0 1 2\n100 3 4\n",
            Format::LammpsAveTime,
        )
        .unwrap();
        assert_eq!(t.names, ["TimeStep", "c_s[1]", "v_ratio"]);
        assert_eq!(t.units[1], None, "c_s[1] is a name, not a unit");
    }

    #[test]
    fn a_truncated_row_or_a_word_is_an_error_with_its_line() {
        let e = parse("time [s],rotation [rad]\n0,0\n1e-3\n", Format::Csv).unwrap_err();
        assert!(e.contains("line 3") && e.contains("truncated"), "{e}");
        let e = parse("# a\tb\n1\t2\n3\tx\n", Format::Yade).unwrap_err();
        assert!(e.contains("line 3, column 2 (`b`)"), "{e}");
    }
}
