//! The result table as Parquet (`table.parquet`, beside the CSV): the same columns, typed, for tools that read columns (pandas, polars, DuckDB, dask.dataframe).
//!
//! Columns: `run` (INT64), each input column of the CSV by the same name (DOUBLE), `outcome`
//! (UTF8: `converged`, `walking`, `fell`, `error`), `steps` (INT64), `steps_to_converge` (INT64,
//! null where the CSV's field is empty), `t_end` (DOUBLE, s), `failure` (UTF8, empty if none).
//! One row group, Snappy pages, and `created_by` without a version, so that the file is a
//! function of the rows alone: the same bytes for any number of threads or workers.

use analysis::hybrid_loop::AllocationPeaks;
use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use ::parquet::basic::{Compression, LogicalType, Repetition, Type as Physical};
use ::parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use ::parquet::file::properties::WriterProperties;
use ::parquet::file::writer::SerializedFileWriter;
use ::parquet::schema::types::Type;

use crate::table::OUTCOME_COLUMNS;
use crate::Row;

/// One column's values.
enum Column {
    Int(Vec<i64>),
    /// Values of the rows that have one, and each row's definition level (1: present, 0: null).
    OptionalInt(Vec<i64>, Vec<i16>),
    Double(Vec<f64>),
    /// As [`Column::OptionalInt`].
    OptionalDouble(Vec<f64>, Vec<i16>),
    Text(Vec<ByteArray>),
}

impl Column {
    fn field(&self, name: &str) -> ::parquet::errors::Result<Type> {
        let (physical, repetition, logical) = match self {
            Column::Int(_) => (Physical::INT64, Repetition::REQUIRED, None),
            Column::OptionalInt(..) => (Physical::INT64, Repetition::OPTIONAL, None),
            Column::Double(_) => (Physical::DOUBLE, Repetition::REQUIRED, None),
            Column::OptionalDouble(..) => (Physical::DOUBLE, Repetition::OPTIONAL, None),
            Column::Text(_) => (Physical::BYTE_ARRAY, Repetition::REQUIRED, Some(LogicalType::String)),
        };
        Type::primitive_type_builder(name, physical).with_repetition(repetition).with_logical_type(logical).build()
    }
}

/// Writes `rows` to `path` with the CSV's input `columns` (each quantity's targets, repeated for
/// its `also`; [`crate::table::write_csv`]).
pub fn write_parquet(path: &Path, columns: &[(String, usize)], rows: &[Row]) -> Result<(), String> {
    let mut cols: Vec<(String, Column)> =
        vec![("run".into(), Column::Int(rows.iter().map(|r| r.run as i64).collect()))];
    for (name, j) in columns {
        cols.push((name.clone(), Column::Double(rows.iter().map(|r| r.values[*j]).collect())));
    }
    let text = |f: &dyn Fn(&Row) -> &str| Column::Text(rows.iter().map(|r| ByteArray::from(f(r))).collect());
    let [outcome, steps, to_cycle, t_end, failure, peak_ratio, peak_torque] = OUTCOME_COLUMNS;
    cols.push((outcome.into(), text(&|r| r.result.outcome.name())));
    cols.push((steps.into(), Column::Int(rows.iter().map(|r| r.result.steps as i64).collect())));
    let present: Vec<i64> = rows.iter().filter_map(|r| r.result.steps_to_converge.map(|n| n as i64)).collect();
    let levels = rows.iter().map(|r| r.result.steps_to_converge.is_some() as i16).collect();
    cols.push((to_cycle.into(), Column::OptionalInt(present, levels)));
    cols.push((t_end.into(), Column::Double(rows.iter().map(|r| r.result.t_end).collect())));
    cols.push((failure.into(), text(&|r| r.result.failure.as_str())));
    let optional = |f: &dyn Fn(&AllocationPeaks) -> f64| {
        let present = rows.iter().filter_map(|r| r.result.limits.as_ref().map(f)).collect();
        let levels = rows.iter().map(|r| r.result.limits.is_some() as i16).collect();
        Column::OptionalDouble(present, levels)
    };
    cols.push((peak_ratio.into(), optional(&|l| l.friction_ratio)));
    cols.push((peak_torque.into(), optional(&|l| l.torque)));
    write_columns(path, &cols).map_err(|e| format!("{}: {e}", path.display()))
}

fn write_columns(path: &Path, cols: &[(String, Column)]) -> ::parquet::errors::Result<()> {
    let fields = cols.iter().map(|(n, c)| c.field(n).map(Arc::new)).collect::<Result<Vec<_>, _>>()?;
    let schema = Arc::new(Type::group_type_builder("sweep").with_fields(fields).build()?);
    let props =
        WriterProperties::builder().set_compression(Compression::SNAPPY).set_created_by("biped sweep".into()).build();
    let mut w = SerializedFileWriter::new(File::create(path)?, schema, Arc::new(props))?;
    let mut group = w.next_row_group()?;
    for (_, c) in cols {
        let mut cw = group.next_column()?.expect("one writer per field of the schema");
        match c {
            Column::Int(v) => cw.typed::<Int64Type>().write_batch(v, None, None)?,
            Column::OptionalInt(v, levels) => cw.typed::<Int64Type>().write_batch(v, Some(levels), None)?,
            Column::Double(v) => cw.typed::<DoubleType>().write_batch(v, None, None)?,
            Column::OptionalDouble(v, levels) => cw.typed::<DoubleType>().write_batch(v, Some(levels), None)?,
            Column::Text(v) => cw.typed::<ByteArrayType>().write_batch(v, None, None)?,
        };
        cw.close()?;
    }
    group.close()?;
    w.close()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classify::{Classified, Outcome};
    use ::parquet::file::reader::{FileReader, SerializedFileReader};
    use ::parquet::record::{Field, RowAccessor};

    #[test]
    fn the_parquet_table_holds_the_rows_typed_and_is_a_function_of_them() {
        let row = |run: usize, v: f64, outcome, stc: Option<usize>, failure: &str| Row {
            run,
            values: vec![v, -v],
            result: Classified {
                outcome,
                steps: run + 2,
                steps_to_converge: stc,
                t_end: 1.5 * v,
                failure: failure.into(),
                // the allocation acted in the runs that converged
                limits: (outcome == Outcome::Converged)
                    .then_some(AllocationPeaks { friction_ratio: v, torque: 100.0 * v }),
            },
        };
        let rows = vec![
            row(0, 0.1, Outcome::Converged, Some(1), ""),
            row(1, 0.2, Outcome::Fell, None, "scuff"),
            row(2, 1.0 / 3.0, Outcome::Walking, Some(4), ""),
        ];
        let columns = vec![("plant.qd0[2]".to_string(), 0), ("controller.C".to_string(), 1)];
        let dir = std::env::temp_dir().join(format!("sweep-parquet-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (a, b) = (dir.join("a.parquet"), dir.join("b.parquet"));
        write_parquet(&a, &columns, &rows).unwrap();
        write_parquet(&b, &columns, &rows).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "the same rows, the same bytes");
        let r = SerializedFileReader::new(File::open(&a).unwrap()).unwrap();
        let names: Vec<String> =
            r.metadata().file_metadata().schema_descr().columns().iter().map(|c| c.name().to_string()).collect();
        assert_eq!(
            names,
            [
                "run",
                "plant.qd0[2]",
                "controller.C",
                "outcome",
                "steps",
                "steps_to_converge",
                "t_end",
                "failure",
                "peak_friction_ratio",
                "peak_torque"
            ]
        );
        let read: Vec<_> = r.get_row_iter(None).unwrap().map(|x| x.unwrap()).collect();
        assert_eq!(read.len(), 3);
        for (got, want) in read.iter().zip(&rows) {
            assert_eq!(got.get_long(0).unwrap(), want.run as i64);
            assert_eq!(got.get_double(1).unwrap().to_bits(), want.values[0].to_bits());
            assert_eq!(got.get_double(2).unwrap().to_bits(), want.values[1].to_bits());
            assert_eq!(got.get_string(3).unwrap(), want.result.outcome.name());
            assert_eq!(got.get_long(4).unwrap(), want.result.steps as i64);
            let stc = got.get_column_iter().nth(5).unwrap().1;
            match want.result.steps_to_converge {
                Some(n) => assert_eq!(stc, &Field::Long(n as i64)),
                None => assert_eq!(stc, &Field::Null),
            }
            assert_eq!(got.get_double(6).unwrap(), want.result.t_end);
            assert_eq!(got.get_string(7).unwrap(), &want.result.failure);
            for (k, f) in [(8, want.result.limits.map(|l| l.friction_ratio)), (9, want.result.limits.map(|l| l.torque))]
            {
                let field = got.get_column_iter().nth(k).unwrap().1;
                match f {
                    Some(x) => assert_eq!(field, &Field::Double(x)),
                    None => assert_eq!(field, &Field::Null),
                }
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
