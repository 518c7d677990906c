//! CSV tables: a header line, then one row per record, each row written
//! whole with one call.

use std::fs::File;
use std::io::{self, Write};
use std::path::Path;

/// Appends rows of numbers under a fixed header.
#[derive(Debug)]
pub struct CsvWriter {
    file: File,
    columns: usize,
    buf: String,
}

impl CsvWriter {
    /// Create (truncate) the file and write the header.
    pub fn create(path: &Path, header: &[String]) -> io::Result<Self> {
        let mut file = File::create(path)?;
        file.write_all(format!("{}\n", header.join(",")).as_bytes())?;
        Ok(Self {
            file,
            columns: header.len(),
            buf: String::new(),
        })
    }

    /// Append one row; it must have one value per column.
    pub fn write_row(&mut self, values: &[f64]) -> io::Result<()> {
        if values.len() != self.columns {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "row has {} values for {} columns",
                    values.len(),
                    self.columns
                ),
            ));
        }
        self.buf.clear();
        for (n, v) in values.iter().enumerate() {
            if n > 0 {
                self.buf.push(',');
            }
            super::push_f64(&mut self.buf, *v);
        }
        self.buf.push('\n');
        self.file.write_all(self.buf.as_bytes())
    }

    /// Flush to disk.
    pub fn finish(self) -> io::Result<()> {
        self.file.sync_all()
    }
}
