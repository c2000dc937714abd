//! What a case returns: plain series and scalars, from our engine or from another code's CSV.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::Value;

pub type Params = BTreeMap<String, Value>;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Column {
    pub name: String,
    pub unit: String,
}

impl Column {
    pub fn new(name: &str, unit: &str) -> Self {
        Column {
            name: name.into(),
            unit: unit.into(),
        }
    }

    /// CSV header cell: `name [unit]`.
    pub fn header(&self) -> String {
        format!("{} [{}]", self.name, self.unit)
    }
}

/// A table of samples, one row per output time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    pub columns: Vec<Column>,
    pub rows: Vec<Vec<f64>>,
}

impl Series {
    pub fn new(columns: Vec<Column>) -> Self {
        Series {
            columns,
            rows: Vec::new(),
        }
    }

    pub fn index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c.name == name)
    }

    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.index(name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }

    pub fn to_csv(&self) -> String {
        let mut writer = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(Vec::new());
        let written = (|| {
            writer.write_record(self.columns.iter().map(Column::header))?;
            for row in &self.rows {
                writer.write_record(row.iter().map(|v| format!("{v:e}")))?;
            }
            writer.flush()
        })();
        // Writing into memory fails only on allocation, which aborts first.
        debug_assert!(written.is_ok());
        String::from_utf8(writer.into_inner().unwrap_or_default()).unwrap_or_default()
    }

    /// Reads what `to_csv` writes (and what another code writes in the same layout).
    pub fn from_csv(text: &str) -> Result<Series, String> {
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .flexible(true)
            .from_reader(text.as_bytes());
        let header = reader.headers().map_err(|e| e.to_string())?.clone();
        if header.is_empty() || header.iter().all(str::is_empty) {
            return Err("empty file".into());
        }
        let columns = header
            .iter()
            .map(|cell| match (cell.find('['), cell.rfind(']')) {
                (Some(a), Some(b)) if b > a => Ok(Column::new(cell[..a].trim(), cell[a + 1..b].trim())),
                _ => Err(format!("header cell `{cell}` is not `name [unit]`")),
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut series = Series::new(columns);
        for (n, record) in reader.records().enumerate() {
            let record = record.map_err(|e| format!("row {}: {e}", n + 1))?;
            if record.iter().all(str::is_empty) {
                continue;
            }
            let row = record
                .iter()
                .map(|c| {
                    c.parse::<f64>()
                        .map_err(|_| format!("row {}: `{c}` is not a number", n + 1))
                })
                .collect::<Result<Vec<_>, _>>()?;
            if row.len() != series.columns.len() {
                return Err(format!(
                    "row {} has {} cells, the header {}",
                    n + 1,
                    row.len(),
                    series.columns.len()
                ));
            }
            series.rows.push(row);
        }
        Ok(series)
    }
}

/// One simulation of a case (one friction angle, one friction coefficient and mode, ...).
#[derive(Clone, Debug, Default)]
pub struct Run {
    /// File stem of its CSV.
    pub label: String,
    pub params: Params,
    pub series: Series,
    /// Per-run facts worth reporting (regime found, time step ratio, ...).
    pub summary: Params,
}

/// A number the case found by more than reading one series (a bisection, a fit).
#[derive(Clone, Debug, Serialize)]
pub struct Scalar {
    pub quantity: String,
    pub unit: String,
    pub params: Params,
    pub value: f64,
    /// Half-width of the interval the value is known to lie in, where known.
    pub uncertainty: Option<f64>,
    pub detail: Value,
}

#[derive(Clone, Debug, Default)]
pub struct Outcome {
    /// Derived parameters and numerics, for the report.
    pub parameters: Params,
    pub runs: Vec<Run>,
    pub scalars: Vec<Scalar>,
}

impl Outcome {
    pub fn scalar(&self, quantity: &str) -> Option<&Scalar> {
        self.scalars.iter().find(|s| s.quantity == quantity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trip_is_exact() {
        let mut s = Series::new(vec![Column::new("time", "s"), Column::new("torque", "N m")]);
        s.rows.push(vec![0.0, 1.0 / 3.0]);
        s.rows.push(vec![1e-3, -2.5e-12]);
        assert_eq!(Series::from_csv(&s.to_csv()).unwrap(), s);
        assert!(Series::from_csv("time,torque\n1,2\n").is_err());
        assert!(Series::from_csv("time [s],x [m]\n1,2,3\n").is_err());
        assert!(Series::from_csv("time [s],x [m]\n1,abc\n").is_err());
        assert_eq!(
            Series::from_csv(" time [s] , x [m]\n 1 , 2 \n\n").unwrap().rows,
            vec![vec![1.0, 2.0]]
        );
    }
}
