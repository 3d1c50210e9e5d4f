//! `episodes.csv`: one row per finished episode, appended and flushed as each finishes, so a crash or
//! a kill loses nothing finished; read back for `--resume` and `merge`.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::record::EpisodeRecord;

#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}, line {line}: not an episode record: {message}")]
    Parse {
        path: PathBuf,
        line: usize,
        message: String,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CsvError + '_ {
    move |source| CsvError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Appends records to an `episodes.csv`, writing the header first when the file is new or empty.
pub struct EpisodeWriter {
    path: PathBuf,
    file: File,
    header_written: bool,
    /// Whether an existing file's header was compared with this version's.
    layout_checked: bool,
}

impl EpisodeWriter {
    pub fn append(path: &Path) -> Result<EpisodeWriter, CsvError> {
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(io(path))?;
        let empty = file.metadata().map_err(io(path))?.len() == 0;
        Ok(EpisodeWriter {
            path: path.to_path_buf(),
            file,
            header_written: !empty,
            layout_checked: false,
        })
    }

    /// A file an older version wrote (other columns) is rewritten in this version's layout before
    /// a row is appended to it: the row must match the header.
    fn match_layout(&mut self, record: &EpisodeRecord) -> Result<(), CsvError> {
        let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
        let _ = w.serialize(record);
        let bytes = w.into_inner().unwrap_or_default();
        let ours = String::from_utf8_lossy(&bytes);
        let ours = ours.lines().next().unwrap_or("");
        let text = std::fs::read_to_string(&self.path).map_err(io(&self.path))?;
        if text.lines().next().unwrap_or("") == ours {
            return Ok(());
        }
        let (records, _) = read(&self.path)?;
        rewrite(&self.path, &records)?;
        self.file = OpenOptions::new()
            .append(true)
            .open(&self.path)
            .map_err(io(&self.path))?;
        Ok(())
    }

    /// Writes one record as one line and flushes it to the file.
    pub fn write(&mut self, record: &EpisodeRecord) -> Result<(), CsvError> {
        let mut clean = record.clone();
        // One record, one line: resuming reads the file line by line.
        clean.error = clean.error.replace(['\n', '\r'], " ");
        clean.instruction = clean.instruction.replace(['\n', '\r'], " ");
        if self.header_written && !self.layout_checked {
            self.match_layout(&clean)?;
        }
        self.layout_checked = true;
        let mut bytes = Vec::new();
        {
            let mut w = csv::WriterBuilder::new()
                .has_headers(!self.header_written)
                .from_writer(&mut bytes);
            w.serialize(&clean).map_err(|e| CsvError::Io {
                path: self.path.clone(),
                source: std::io::Error::other(e.to_string()),
            })?;
            w.flush().map_err(io(&self.path))?;
        }
        // A single write of whole lines: a kill leaves at most one partial last line behind.
        self.file.write_all(&bytes).map_err(io(&self.path))?;
        self.file.flush().map_err(io(&self.path))?;
        self.header_written = true;
        Ok(())
    }
}

/// Reads an `episodes.csv`. A last line cut short (the process killed while writing it) is dropped
/// and reported in the second value; a broken line anywhere else is an error.
pub fn read(path: &Path) -> Result<(Vec<EpisodeRecord>, bool), CsvError> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    let complete = text.ends_with('\n');
    let mut lines: Vec<&str> = text.lines().collect();
    let mut truncated = false;
    if !complete && !lines.is_empty() {
        lines.pop();
        truncated = true;
    }
    if lines.is_empty() {
        return Ok((Vec::new(), truncated));
    }
    let header = lines[0];
    let mut records = Vec::with_capacity(lines.len().saturating_sub(1));
    for (i, line) in lines.iter().enumerate().skip(1) {
        let row = format!("{header}\n{line}\n");
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .from_reader(row.as_bytes());
        let parsed: Option<Result<EpisodeRecord, csv::Error>> = reader.deserialize().next();
        match parsed {
            Some(Ok(record)) => records.push(record),
            Some(Err(e)) => {
                return Err(CsvError::Parse {
                    path: path.to_path_buf(),
                    line: i + 1,
                    message: e.to_string(),
                })
            }
            None => {}
        }
    }
    Ok((records, truncated))
}

/// Writes records as a fresh `episodes.csv` (for `merge`).
pub fn write_all(path: &Path, records: &[EpisodeRecord]) -> Result<(), CsvError> {
    if path.exists() {
        std::fs::remove_file(path).map_err(io(path))?;
    }
    let mut writer = EpisodeWriter::append(path)?;
    for r in records {
        writer.write(r)?;
    }
    Ok(())
}

/// Rewrites `path` with only `records` (dropping a cut-short last line before appending to it).
pub fn rewrite(path: &Path, records: &[EpisodeRecord]) -> Result<(), CsvError> {
    let tmp = path.with_extension("csv.tmp");
    write_all(&tmp, records)?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// The records of a run: a run folder (its `episodes.csv`) or an `episodes.csv` itself; a cut-short
/// last line is dropped.
pub fn read_run(path: &Path) -> Result<Vec<EpisodeRecord>, String> {
    let file = if path.is_dir() {
        path.join("episodes.csv")
    } else {
        path.to_path_buf()
    };
    read(&file)
        .map(|(records, _)| records)
        .map_err(|e| format!("{e} (give a run folder with episodes.csv)"))
}
