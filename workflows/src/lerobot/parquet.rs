//! The export's Parquet files through arrow-rs, with the schemas LeRobot's own writer gives
//! them (lerobot 0.4: fixed-size float lists for vectors, `int64` indices, `float32`
//! timestamps; the episode table's `stats/<feature>/<stat>` lists; the task table indexed by
//! its text through pandas' metadata).

use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use arrow_array::builder::{Float64Builder, Int64Builder, ListBuilder, StringBuilder};
use arrow_array::{
    Array, ArrayRef, FixedSizeListArray, Float32Array, Float64Array, Int64Array, RecordBatch,
    StringArray,
};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::WriterProperties;

use super::stats::{FeatureStats, QUANTILES, StatsShape};
use crate::{Error, Result};

fn problem(path: &Path, what: &'static str, e: impl std::fmt::Display) -> Error {
    Error::Serialise {
        path: path.to_path_buf(),
        what,
        problem: e.to_string(),
    }
}

fn properties() -> WriterProperties {
    WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::default()))
        .build()
}

/// Writes `batches` (one schema) to `path`, synced.
fn write(
    path: &Path,
    what: &'static str,
    schema: Arc<Schema>,
    batches: &[RecordBatch],
) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "creating the folder", e))?;
    }
    let file = File::create(path).map_err(|e| Error::io(path, "creating", e))?;
    let mut w = ArrowWriter::try_new(file, schema, Some(properties()))
        .map_err(|e| problem(path, what, e))?;
    for b in batches {
        w.write(b).map_err(|e| problem(path, what, e))?;
    }
    let file = w.into_inner().map_err(|e| problem(path, what, e))?;
    file.sync_all().map_err(|e| Error::io(path, "syncing", e))
}

/// A float vector feature of the data table.
pub struct VectorColumn<'a> {
    /// Its key.
    pub key: &'a str,
    /// Its width.
    pub dim: usize,
    /// Per episode, its values row-major.
    pub episodes: &'a [Vec<f32>],
}

fn element() -> Arc<Field> {
    Arc::new(Field::new("element", DataType::Float32, true))
}

/// `data/chunk-000/file-000.parquet`: one row per frame, episodes in order.
pub fn write_data(
    path: &Path,
    vectors: &[VectorColumn<'_>],
    lengths: &[usize],
    fps: u32,
    task_index: i64,
) -> Result<()> {
    let mut fields: Vec<Field> = vectors
        .iter()
        .map(|v| {
            Field::new(
                v.key,
                DataType::FixedSizeList(element(), v.dim as i32),
                true,
            )
        })
        .collect();
    fields.push(Field::new("timestamp", DataType::Float32, true));
    for k in ["frame_index", "episode_index", "index", "task_index"] {
        fields.push(Field::new(k, DataType::Int64, true));
    }
    let schema = Arc::new(Schema::new(fields));
    let mut batches = Vec::with_capacity(lengths.len());
    let mut first = 0i64;
    for (e, &n) in lengths.iter().enumerate() {
        let mut cols: Vec<ArrayRef> = Vec::new();
        for v in vectors {
            let values = Float32Array::from(v.episodes[e].clone());
            let list = FixedSizeListArray::try_new(element(), v.dim as i32, Arc::new(values), None)
                .map_err(|err| problem(path, "the frames", err))?;
            cols.push(Arc::new(list));
        }
        let frames = 0..n as i64;
        cols.push(Arc::new(Float32Array::from_iter_values(
            frames.clone().map(|i| (i as f64 / f64::from(fps)) as f32),
        )));
        cols.push(Arc::new(Int64Array::from_iter_values(frames.clone())));
        cols.push(Arc::new(Int64Array::from_iter_values(
            frames.clone().map(|_| e as i64),
        )));
        cols.push(Arc::new(Int64Array::from_iter_values(
            frames.clone().map(|i| first + i),
        )));
        cols.push(Arc::new(Int64Array::from_iter_values(
            frames.map(|_| task_index),
        )));
        batches.push(
            RecordBatch::try_new(schema.clone(), cols)
                .map_err(|err| problem(path, "the frames", err))?,
        );
        first += n as i64;
    }
    write(path, "the frames", schema, &batches)
}

/// `meta/tasks.parquet`: `task_index` indexed by the task's text, with the pandas metadata
/// that makes the text the index (without it lerobot reads a default integer index and
/// every frame's task becomes task 0's).
pub fn write_tasks(path: &Path, tasks: &[String]) -> Result<()> {
    let index = "__index_level_0__";
    let pandas = serde_json::json!({
        "index_columns": [index],
        "column_indexes": [{"name": null, "field_name": null, "pandas_type": "unicode",
            "numpy_type": "object", "metadata": {"encoding": "UTF-8"}}],
        "columns": [
            {"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
                "numpy_type": "int64", "metadata": null},
            {"name": null, "field_name": index, "pandas_type": "unicode",
                "numpy_type": "object", "metadata": null}
        ],
        "attributes": {},
        "creator": {"library": "dynamac", "version": env!("CARGO_PKG_VERSION")},
        "pandas_version": "2.2.3"
    });
    let schema = Arc::new(
        Schema::new(vec![
            Field::new("task_index", DataType::Int64, true),
            Field::new(index, DataType::Utf8, true),
        ])
        .with_metadata([("pandas".to_string(), pandas.to_string())].into()),
    );
    let batch = RecordBatch::try_new(
        schema.clone(),
        vec![
            Arc::new(Int64Array::from_iter_values(0..tasks.len() as i64)),
            Arc::new(StringArray::from_iter_values(tasks)),
        ],
    )
    .map_err(|e| problem(path, "the tasks", e))?;
    write(path, "the tasks", schema, &[batch])
}

/// Where one episode's frames sit in one camera's video file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VideoSpan {
    /// Seconds into the file of the episode's first frame.
    pub from: f64,
    /// Seconds into the file after its last frame.
    pub to: f64,
}

/// One episode's row of `meta/episodes/chunk-000/file-000.parquet`.
pub struct EpisodeRow<'a> {
    /// Frames.
    pub length: usize,
    /// Its tasks' texts.
    pub tasks: &'a [String],
    /// Per camera key its span in the camera's file.
    pub videos: Vec<(&'a str, VideoSpan)>,
    /// Per feature key, its statistics and how they are written.
    pub stats: Vec<(&'a str, StatsShape, FeatureStats)>,
}

/// `meta/episodes/chunk-000/file-000.parquet`: per episode its tasks, length, where its
/// frames and video spans are, and its statistics.
pub fn write_episodes(path: &Path, rows: &[EpisodeRow<'_>]) -> Result<()> {
    let Some(first) = rows.first() else {
        return Err(problem(path, "the episodes", "no episode"));
    };
    let mut fields = vec![Field::new("episode_index", DataType::Int64, true)];
    let mut cols: Vec<ArrayRef> =
        vec![Arc::new(Int64Array::from_iter_values(0..rows.len() as i64))];
    let mut tasks = ListBuilder::new(StringBuilder::new()).with_field(Arc::new(Field::new(
        "element",
        DataType::Utf8,
        true,
    )));
    for r in rows {
        for t in r.tasks {
            tasks.values().append_value(t);
        }
        tasks.append(true);
    }
    let tasks = tasks.finish();
    fields.push(Field::new("tasks", tasks.data_type().clone(), true));
    cols.push(Arc::new(tasks));
    let int = |name: String, v: Vec<i64>, fields: &mut Vec<Field>, cols: &mut Vec<ArrayRef>| {
        fields.push(Field::new(name, DataType::Int64, true));
        cols.push(Arc::new(Int64Array::from(v)));
    };
    int(
        "length".into(),
        rows.iter().map(|r| r.length as i64).collect(),
        &mut fields,
        &mut cols,
    );
    int(
        "data/chunk_index".into(),
        vec![0; rows.len()],
        &mut fields,
        &mut cols,
    );
    int(
        "data/file_index".into(),
        vec![0; rows.len()],
        &mut fields,
        &mut cols,
    );
    let mut from = Vec::with_capacity(rows.len());
    let mut to = Vec::with_capacity(rows.len());
    let mut at = 0i64;
    for r in rows {
        from.push(at);
        at += r.length as i64;
        to.push(at);
    }
    int("dataset_from_index".into(), from, &mut fields, &mut cols);
    int("dataset_to_index".into(), to, &mut fields, &mut cols);
    for (k, (key, _)) in first.videos.iter().enumerate() {
        int(
            format!("videos/{key}/chunk_index"),
            vec![0; rows.len()],
            &mut fields,
            &mut cols,
        );
        int(
            format!("videos/{key}/file_index"),
            vec![0; rows.len()],
            &mut fields,
            &mut cols,
        );
        for (name, pick) in [("from_timestamp", true), ("to_timestamp", false)] {
            let v: Vec<f64> = rows
                .iter()
                .map(|r| {
                    let s = r.videos[k].1;
                    if pick { s.from } else { s.to }
                })
                .collect();
            fields.push(Field::new(
                format!("videos/{key}/{name}"),
                DataType::Float64,
                true,
            ));
            cols.push(Arc::new(Float64Array::from(v)));
        }
    }
    for (k, (key, shape, _)) in first.stats.iter().enumerate() {
        let mut add = |name: &str, values: &dyn Fn(&FeatureStats) -> Vec<f64>, int: bool| {
            let col = stats_column(rows.iter().map(|r| values(&r.stats[k].2)), *shape, int);
            fields.push(Field::new(
                format!("stats/{key}/{name}"),
                col.data_type().clone(),
                true,
            ));
            cols.push(col);
        };
        let int_minmax = *shape == StatsShape::Int;
        add("min", &|s| s.min.clone(), int_minmax);
        add("max", &|s| s.max.clone(), int_minmax);
        add("mean", &|s| s.mean.clone(), false);
        add("std", &|s| s.std.clone(), false);
        add("count", &|s| vec![s.count as f64], true);
        for (q, (_, name)) in QUANTILES.iter().enumerate() {
            add(name, &|s| s.quantiles[q].clone(), false);
        }
    }
    int(
        "meta/episodes/chunk_index".into(),
        vec![0; rows.len()],
        &mut fields,
        &mut cols,
    );
    int(
        "meta/episodes/file_index".into(),
        vec![0; rows.len()],
        &mut fields,
        &mut cols,
    );
    let schema = Arc::new(Schema::new(fields));
    let batch =
        RecordBatch::try_new(schema.clone(), cols).map_err(|e| problem(path, "the episodes", e))?;
    write(path, "the episodes", schema, &[batch])
}

/// One statistic of every episode as a list column: `int64` or `double` lists, or for a
/// camera's per-channel values (not its count) lists of `(3, 1, 1)` nested lists.
fn stats_column(
    per_episode: impl Iterator<Item = Vec<f64>>,
    shape: StatsShape,
    int: bool,
) -> ArrayRef {
    let item = |t: DataType| Arc::new(Field::new("element", t, true));
    if int {
        let mut b = ListBuilder::new(Int64Builder::new()).with_field(item(DataType::Int64));
        for v in per_episode {
            b.values()
                .append_slice(&v.iter().map(|x| *x as i64).collect::<Vec<_>>());
            b.append(true);
        }
        return Arc::new(b.finish());
    }
    if shape == StatsShape::Image {
        let inner = ListBuilder::new(Float64Builder::new()).with_field(item(DataType::Float64));
        let inner_t = DataType::List(item(DataType::Float64));
        let middle = ListBuilder::new(inner).with_field(item(inner_t.clone()));
        let mut b = ListBuilder::new(middle).with_field(item(DataType::List(item(inner_t))));
        for v in per_episode {
            for x in v {
                let m = b.values();
                m.values().values().append_value(x);
                m.values().append(true);
                m.append(true);
            }
            b.append(true);
        }
        return Arc::new(b.finish());
    }
    let mut b = ListBuilder::new(Float64Builder::new()).with_field(item(DataType::Float64));
    for v in per_episode {
        b.values().append_slice(&v);
        b.append(true);
    }
    Arc::new(b.finish())
}
