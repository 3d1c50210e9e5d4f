//! Parquet tables as Hugging Face datasets and pandas write them: the frames, the episode index,
//! the tasks.

use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{
    ArrayRef, BinaryArray, FixedSizeListArray, Float32Array, Float64Array, Int64Array, ListArray,
    RecordBatch, StringArray, StructArray,
};
use arrow_buffer::OffsetBuffer;
use arrow_schema::{DataType, Field, Fields, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;
use serde_json::{json, Value};

use crate::episode::Frames;
use crate::features::{image_key, TCP_KEY, TCP_NAMES};
use crate::{io_error, Error};

fn item(dtype: DataType) -> Arc<Field> {
    Arc::new(Field::new("item", dtype, true))
}

fn image_fields() -> Fields {
    Fields::from(vec![
        Field::new("bytes", DataType::Binary, true),
        Field::new("path", DataType::Utf8, true),
    ])
}

/// The frame table's schema; `embedded_cameras` are the cameras stored as PNG in the table.
pub fn frame_schema(state_dim: usize, action_dim: usize, embedded_cameras: &[String]) -> Schema {
    let vector = |n| DataType::FixedSizeList(item(DataType::Float32), n as i32);
    let mut fields = vec![
        Field::new("observation.state", vector(state_dim), true),
        Field::new(TCP_KEY, vector(TCP_NAMES.len()), true),
        Field::new("action", vector(action_dim), true),
    ];
    for camera in embedded_cameras {
        fields.push(Field::new(
            image_key(camera),
            DataType::Struct(image_fields()),
            true,
        ));
    }
    fields.push(Field::new("timestamp", DataType::Float32, true));
    for name in ["frame_index", "episode_index", "index", "task_index"] {
        fields.push(Field::new(name, DataType::Int64, true));
    }
    // How `datasets` would describe the columns, so that `load_dataset("parquet", ...)` decodes
    // the images without LeRobot's help.
    let mut hf = serde_json::Map::new();
    let sequence = |n: usize| json!({"feature": {"dtype": "float32", "_type": "Value"}, "length": n, "_type": "Sequence"});
    hf.insert("observation.state".into(), sequence(state_dim));
    hf.insert(TCP_KEY.into(), sequence(TCP_NAMES.len()));
    hf.insert("action".into(), sequence(action_dim));
    for camera in embedded_cameras {
        hf.insert(image_key(camera), json!({"_type": "Image"}));
    }
    hf.insert(
        "timestamp".into(),
        json!({"dtype": "float32", "_type": "Value"}),
    );
    for name in ["frame_index", "episode_index", "index", "task_index"] {
        hf.insert(name.into(), json!({"dtype": "int64", "_type": "Value"}));
    }
    let metadata = json!({"info": {"features": hf}}).to_string();
    Schema::new(fields).with_metadata(HashMap::from([("huggingface".to_string(), metadata)]))
}

/// Where an episode's frames start.
#[derive(Debug, Clone, Copy)]
pub struct Offsets {
    pub episode_index: i64,
    pub first_index: i64,
    pub task_index: i64,
    pub fps: u32,
}

pub fn frame_batch(
    schema: &Arc<Schema>,
    frames: &Frames,
    embedded: bool,
    at: Offsets,
) -> Result<RecordBatch, Error> {
    let n = frames.len();
    let vectors = |rows: &[Vec<f32>]| -> ArrayRef {
        let dim = rows[0].len();
        let values: Float32Array = rows.iter().flatten().copied().collect();
        Arc::new(FixedSizeListArray::new(
            item(DataType::Float32),
            dim as i32,
            Arc::new(values),
            None,
        ))
    };
    let mut columns: Vec<ArrayRef> = vec![
        vectors(&frames.state),
        vectors(&frames.tcp),
        vectors(&frames.action),
    ];
    if embedded {
        for images in &frames.images {
            let bytes: BinaryArray = images.iter().map(|i| Some(i.png.as_slice())).collect();
            let paths: StringArray = (0..n).map(|_| None::<&str>).collect();
            columns.push(Arc::new(StructArray::new(
                image_fields(),
                vec![Arc::new(bytes), Arc::new(paths)],
                None,
            )));
        }
    }
    let timestamps: Float32Array = (0..n).map(|k| (k as f64 / at.fps as f64) as f32).collect();
    columns.push(Arc::new(timestamps));
    let ints =
        |f: &dyn Fn(usize) -> i64| -> ArrayRef { Arc::new((0..n).map(f).collect::<Int64Array>()) };
    columns.push(ints(&|k| k as i64));
    columns.push(ints(&|_| at.episode_index));
    columns.push(ints(&|k| at.first_index + k as i64));
    columns.push(ints(&|_| at.task_index));
    RecordBatch::try_new(schema.clone(), columns)
        .map_err(|e| Error::Io(format!("building the frame table: {e}")))
}

/// A parquet file being written; `close` writes its footer (without it the file is unreadable).
pub struct Table {
    pub path: PathBuf,
    writer: ArrowWriter<File>,
}

impl Table {
    pub fn create(path: &Path, schema: Arc<Schema>) -> Result<Table, Error> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| io_error(dir, e))?;
        }
        let file = File::create(path).map_err(|e| io_error(path, e))?;
        let properties = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .build();
        let writer =
            ArrowWriter::try_new(file, schema, Some(properties)).map_err(|e| io_error(path, e))?;
        Ok(Table {
            path: path.to_path_buf(),
            writer,
        })
    }

    pub fn write(&mut self, batch: &RecordBatch) -> Result<(), Error> {
        self.writer
            .write(batch)
            .map_err(|e| io_error(&self.path, e))?;
        // One row group per episode keeps memory flat and lets readers skip to an episode.
        self.writer.flush().map_err(|e| io_error(&self.path, e))
    }

    pub fn bytes(&self) -> u64 {
        (self.writer.bytes_written() + self.writer.in_progress_size()) as u64
    }

    pub fn close(self) -> Result<(), Error> {
        self.writer
            .close()
            .map(|_| ())
            .map_err(|e| io_error(&self.path, e))
    }
}

/// An arrow column from JSON values of one type: integers, floats, strings and lists of them
/// (nested as deep as needed), which is all the episode index holds.
fn column(values: &[&Value], dtype: &DataType) -> ArrayRef {
    match dtype {
        DataType::Int64 => Arc::new(values.iter().map(|v| v.as_i64()).collect::<Int64Array>()),
        DataType::Float64 => Arc::new(values.iter().map(|v| v.as_f64()).collect::<Float64Array>()),
        DataType::Utf8 => Arc::new(values.iter().map(|v| v.as_str()).collect::<StringArray>()),
        DataType::List(child) => {
            let mut offsets = vec![0i32];
            let mut items = Vec::new();
            for v in values {
                let list = v.as_array().map(Vec::as_slice).unwrap_or(&[]);
                items.extend(list.iter());
                offsets.push(items.len() as i32);
            }
            let inner = column(&items, child.data_type());
            Arc::new(ListArray::new(
                child.clone(),
                OffsetBuffer::new(offsets.into()),
                inner,
                None,
            ))
        }
        other => unreachable!("no {other} columns are written"),
    }
}

/// The JSON value's arrow type: lists take their first element's type.
fn dtype_of(value: &Value) -> DataType {
    match value {
        Value::Number(n) if n.is_i64() || n.is_u64() => DataType::Int64,
        Value::Number(_) => DataType::Float64,
        Value::String(_) => DataType::Utf8,
        Value::Array(items) => {
            let child = items.first().map_or(DataType::Float64, dtype_of);
            DataType::List(item(child))
        }
        _ => DataType::Utf8,
    }
}

/// Writes rows of JSON objects with the same keys (in the first row's order) as one parquet
/// file; `pandas` adds the metadata that makes pandas read `index_column` as the index.
pub fn write_rows(path: &Path, rows: &[Value], index_column: Option<&str>) -> Result<(), Error> {
    let first = rows[0].as_object().expect("rows are objects");
    let mut fields = Vec::new();
    let mut columns = Vec::new();
    for (key, sample) in first {
        let dtype = dtype_of(sample);
        let values: Vec<&Value> = rows.iter().map(|r| &r[key]).collect();
        columns.push(column(&values, &dtype));
        fields.push(Field::new(key, dtype, true));
    }
    let mut schema = Schema::new(fields);
    if let Some(index) = index_column {
        let pandas = pandas_metadata(first, index);
        schema = schema.with_metadata(HashMap::from([("pandas".to_string(), pandas)]));
    }
    let schema = Arc::new(schema);
    let batch = RecordBatch::try_new(schema.clone(), columns)
        .map_err(|e| Error::Io(format!("{}: {e}", path.display())))?;
    let mut table = Table::create(path, schema)?;
    table.write(&batch)?;
    table.close()
}

fn pandas_metadata(first: &serde_json::Map<String, Value>, index: &str) -> String {
    let columns: Vec<Value> = first
        .iter()
        .map(|(name, sample)| {
            let (pandas_type, numpy_type) = match sample {
                Value::String(_) => ("unicode", "object"),
                Value::Number(n) if n.is_i64() || n.is_u64() => ("int64", "int64"),
                _ => ("float64", "float64"),
            };
            json!({"name": name, "field_name": name, "pandas_type": pandas_type,
                   "numpy_type": numpy_type, "metadata": null})
        })
        .collect();
    json!({
        "index_columns": [index],
        "column_indexes": [{"name": null, "field_name": null, "pandas_type": "unicode",
                            "numpy_type": "object", "metadata": {"encoding": "UTF-8"}}],
        "columns": columns,
        "creator": {"library": "harness", "version": env!("CARGO_PKG_VERSION")},
        "pandas_version": "2.2.3",
    })
    .to_string()
}
