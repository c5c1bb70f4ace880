//! The subcommands, one module each (learn, recall, cluster, score, compact, refine, inspect,
//! concepts), and what they share: loading a model, matching its regions to a file's columns,
//! the domains of a new model, number formatting and standard output.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

use igmn_core::{Igmn, Region};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::error::{CliError, Result};
use crate::spec::RegionSpec;
use crate::table::Table;

mod classify;
mod cluster;
mod compact;
mod concepts;
mod inspect;
mod learn;
mod recall;
mod refine;
mod score;

pub use classify::classify;
pub use cluster::{ClusterArgs, cluster};
pub use compact::compact;
pub use concepts::concepts;
pub use inspect::inspect;
pub use learn::{LearnArgs, learn};
pub(crate) use learn::{churns, class_columns, one_hot_classes};
pub use recall::recall;
pub use refine::refine;
pub use score::score;

/// Where `learn` takes the domains of the columns from.
#[derive(Debug, Clone)]
pub enum Ranges {
    /// A ranges file.
    File(String),
    /// A first pass over the data file.
    FromData,
}

/// A progress bar on standard error when it is a terminal (none when quiet or piped).
pub(crate) fn progress(table: &Table, quiet: bool) -> Option<ProgressBar> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = match table.size {
        Some(n) => ProgressBar::with_draw_target(Some(n), ProgressDrawTarget::stderr()),
        None => ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr()),
    };
    let style = if table.size.is_some() {
        ProgressStyle::with_template("{bar:40} {percent:>3}% {bytes}/{total_bytes} {msg}")
    } else {
        ProgressStyle::with_template("{spinner} {bytes} {msg}")
    };
    if let Ok(s) = style {
        bar.set_style(s);
    }
    Some(bar)
}

/// The class regions of a model (made by `learn --classes NAME`): regions whose column labels
/// are all `NAME=class`, NAME the region's name — (region index, its classes).
pub(crate) fn class_regions(net: &Igmn) -> Vec<(usize, Vec<String>)> {
    net.config()
        .regions()
        .iter()
        .enumerate()
        .filter_map(|(i, r)| {
            let prefix = format!("{}=", r.name);
            let classes: Option<Vec<String>> = r
                .labels
                .iter()
                .map(|l| l.strip_prefix(&prefix).map(str::to_string))
                .collect();
            classes.filter(|c| !c.is_empty()).map(|c| (i, c))
        })
        .collect()
}

/// Reads each class region's column of `table` as its indicator columns, when the table has
/// the class column (and not the indicator columns themselves).
pub(crate) fn attach_classes(net: &Igmn, table: &mut Table) -> Result<()> {
    for (r, classes) in class_regions(net) {
        let region = &net.config().regions()[r];
        let name = region.name.clone();
        if region.labels.iter().all(|l| table.header().contains(l)) {
            continue;
        }
        if table.header().contains(&name) {
            table.one_hot(&name, classes)?;
        }
    }
    Ok(())
}

/// The note under which a model keeps the columns `learn --ignore` named.
pub(crate) const IGNORE_NOTE: &str = "igmn.ignore";

/// The columns a model was told to ignore (by name), from its note.
pub(crate) fn remembered_ignore(net: &Igmn) -> Vec<String> {
    net.note(IGNORE_NOTE)
        .map(|s| {
            s.split('\n')
                .filter(|c| !c.is_empty())
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default()
}

/// Notes the ignored columns (by name; one per line, so a name may hold a comma).
pub(crate) fn remember_ignore(net: &mut Igmn, ignored: &[usize], header: &[String]) {
    let names: Vec<&str> = ignored.iter().map(|&c| header[c].as_str()).collect();
    if names.is_empty() {
        net.remove_note(IGNORE_NOTE);
    } else {
        net.set_note(IGNORE_NOTE, names.join("\n"));
    }
}

/// Column indices of every dimension of the model's regions, found by label in `table` (a
/// class region's by its class column, read as indicator columns).
pub(crate) fn model_columns(net: &Igmn, table: &mut Table) -> Result<Vec<usize>> {
    attach_classes(net, table)?;
    let classes = class_regions(net);
    let mut cols = Vec::with_capacity(net.dim());
    for (i, r) in net.config().regions().iter().enumerate() {
        if classes.iter().any(|(c, _)| *c == i) && !table.has_column(&r.labels[0]) {
            return Err(CliError::UnknownColumn {
                file: table.name().to_string(),
                column: r.name.clone(),
                available: format!(
                    "{} — `{}` is the model's class column",
                    table.header().join(", "),
                    r.name
                ),
            });
        }
        if r.labels.is_empty() {
            return Err(CliError::Usage(format!(
                "region `{}` of the model has no column labels (was it made by igmn learn?)",
                r.name
            )));
        }
        for l in &r.labels {
            cols.push(table.column(l)?);
        }
    }
    Ok(cols)
}

/// Reads a model file, with errors that name the file (a folder, missing, corrupt).
pub(crate) fn load_model(path: &str) -> Result<Igmn> {
    let p = Path::new(path);
    if p.is_dir() {
        return Err(CliError::io(path, "is a directory, not a model file"));
    }
    if !p.exists() {
        return Err(CliError::io(path, "no such model file"));
    }
    Igmn::load(path).map_err(|e| match e {
        igmn_core::IgmnError::CorruptModel(m) => {
            CliError::io(path, format!("corrupt or unsupported model file: {m}"))
        }
        other => other.into(),
    })
}

/// The regions of `specs`, with the domains `lo`/`hi` of their columns and the column names as
/// labels.
pub(crate) fn regions_of(
    specs: &[RegionSpec],
    lo: &[f64],
    hi: &[f64],
    header: &[String],
) -> Vec<Region> {
    specs
        .iter()
        .map(|s| {
            Region::new(
                s.name.clone(),
                s.columns.iter().map(|&c| lo[c]).collect(),
                s.columns.iter().map(|&c| hi[c]).collect(),
            )
            .with_labels(s.columns.iter().map(|&c| header[c].clone()).collect())
        })
        .collect()
}

/// The indices of the `--ignore` columns (names or indices of `header`).
pub(crate) fn ignored_columns(
    ignore: &[String],
    header: &[String],
    file: &str,
) -> Result<Vec<usize>> {
    ignore
        .iter()
        .map(|c| {
            let c = c.trim();
            header
                .iter()
                .position(|h| h == c)
                .or_else(|| c.parse::<usize>().ok().filter(|&i| i < header.len()))
                .ok_or_else(|| CliError::UnknownColumn {
                    file: file.into(),
                    column: c.into(),
                    available: header.join(", "),
                })
        })
        .collect()
}

/// Refuses a file with columns that are neither learned nor ignored.
pub(crate) fn check_all_columns_used(
    used: &[usize],
    ignored: &[usize],
    table: &Table,
) -> Result<()> {
    // A class column is used through its indicator columns.
    let used: Vec<usize> = used.iter().map(|&c| table.source_of(c)).collect();
    let extra: Vec<&str> = (0..table.header().len())
        .filter(|c| !used.contains(c) && !ignored.contains(c))
        .map(|c| table.header()[c].as_str())
        .collect();
    if extra.is_empty() {
        Ok(())
    } else {
        Err(CliError::Usage(format!(
            "{}: column{} `{}` {} not in the model; learn {} (new model), or say --ignore {}",
            table.name(),
            if extra.len() > 1 { "s" } else { "" },
            extra.join("`, `"),
            if extra.len() > 1 { "are" } else { "is" },
            if extra.len() > 1 { "them" } else { "it" },
            extra.join(",")
        )))
    }
}

/// A number as the shortest text that reads back to the same double, with an exponent when
/// it is very large or very small (`1e300`, not 301 digits).
pub fn fmt_num(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-5..1e16).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Minimum and maximum of every column of a file but the `skip` ones (the first pass of
/// `--range-from-data`; skipped columns, e.g. labels, are not parsed and get NaN).
pub(crate) fn ranges_from_data(path: &str, skip: &[usize]) -> Result<(Vec<f64>, Vec<f64>)> {
    let mut t = Table::open(path)?;
    let n = t.header().len();
    let cols: Vec<usize> = (0..n).filter(|c| !skip.contains(c)).collect();
    let mut lo = vec![f64::NAN; n];
    let mut hi = vec![f64::NAN; n];
    for &c in &cols {
        lo[c] = f64::INFINITY;
        hi[c] = f64::NEG_INFINITY;
    }
    let mut z = vec![0.0; cols.len()];
    let mut rows = 0;
    while t.next_row(&cols, &mut z)? {
        for (k, &i) in cols.iter().enumerate() {
            lo[i] = lo[i].min(z[k]);
            hi[i] = hi[i].max(z[k]);
        }
        rows += 1;
    }
    if rows == 0 {
        return Err(CliError::Empty {
            file: path.into(),
            msg: "no data rows to take ranges from".into(),
        });
    }
    for &i in &cols {
        if lo[i] >= hi[i] {
            return Err(CliError::Spec(format!(
                "{path}: column `{}` is constant ({}) over the file, so its range is empty; \
                 give its domain in a --ranges file",
                t.header()[i],
                lo[i]
            )));
        }
    }
    Ok((lo, hi))
}

/// The domain of every column of a new model: from a ranges file, or from a first pass over
/// `data` (not standard input; `table` is then opened again at its first row). `skip`: columns
/// not parsed by the first pass.
pub(crate) fn domains(
    ranges: &Ranges,
    table: &mut Table,
    data: &str,
    skip: &[usize],
) -> Result<(Vec<f64>, Vec<f64>)> {
    match ranges {
        Ranges::File(f) => crate::table::read_ranges(f, table.header()),
        Ranges::FromData => {
            if table.is_stdin() {
                return Err(CliError::Usage(
                    "--range-from-data needs two passes over a file, not standard input".into(),
                ));
            }
            let r = ranges_from_data(data, skip)?;
            *table = Table::open(data)?;
            Ok(r)
        }
    }
}

/// Names given as repeated options and/or comma lists, trimmed, empty ones dropped.
pub(crate) fn split_list(s: &[String]) -> Vec<String> {
    s.iter()
        .flat_map(|x| x.split(','))
        .map(|x| x.trim().to_string())
        .filter(|x| !x.is_empty())
        .collect()
}

/// An output error: a closed pipe (`| head`) ends quietly, anything else names stdout.
pub(crate) fn write_err(e: impl std::fmt::Display) -> CliError {
    let msg = e.to_string();
    if msg.contains("Broken pipe") || msg.contains("os error 32") {
        CliError::BrokenPipe
    } else {
        CliError::io("<stdout>", msg)
    }
}

/// A temporary file's path beside `path` (same folder, so a rename is atomic), for this process.
fn beside(path: &Path, what: &str) -> Result<PathBuf> {
    let name = path
        .file_name()
        .ok_or_else(|| CliError::io(path.display(), "not a file path"))?;
    let tmp = format!(".{}.{what}-{}", name.to_string_lossy(), std::process::id());
    Ok(match path.parent().filter(|p| !p.as_os_str().is_empty()) {
        Some(d) => d.join(tmp),
        None => PathBuf::from(tmp),
    })
}

/// Fails unless a file can be written at `path` (its folder exists and is writable): checked
/// before the first row is read, so a long run does not end in "No such file".
pub(crate) fn check_writable(path: &str) -> Result<()> {
    let p = Path::new(path);
    if p.is_dir() {
        return Err(CliError::io(path, "is a directory, not a file"));
    }
    if let Some(d) = p.parent().filter(|d| !d.as_os_str().is_empty())
        && !d.is_dir()
    {
        return Err(CliError::io(
            path,
            format!("cannot be written: no folder {}", d.display()),
        ));
    }
    let probe = beside(p, "probe")?;
    std::fs::File::create(&probe)
        .map_err(|e| CliError::io(path, format!("cannot be written: {e}")))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// The names of a command's new columns: with the input columns in front (`only` false), a new
/// name that repeats an input column's gets `suffix` (again, until it is unique), so no header
/// repeats a name — `recall` uses `_recalled`, the other commands `_igmn`.
pub(crate) fn new_columns(
    header: &[String],
    names: &[String],
    suffix: &str,
    only: bool,
) -> Vec<String> {
    let mut taken: Vec<String> = if only { Vec::new() } else { header.to_vec() };
    let mut out = Vec::with_capacity(names.len());
    for n in names {
        let mut name = n.clone();
        while taken.contains(&name) {
            name.push_str(suffix);
        }
        taken.push(name.clone());
        out.push(name);
    }
    out
}

/// Where a command's CSV goes: standard output, or the file of `-o/--output`, written beside
/// its name and renamed into place when the command succeeds (an error leaves no half-written
/// file; an unwritable path fails before any row is read). The header goes out with the first
/// row, or at the end: an error on row 1 leaves standard output empty.
pub(crate) struct Output {
    writer: csv::Writer<Box<dyn Write>>,
    /// (temporary file, final path) when writing a file.
    file: Option<(PathBuf, PathBuf)>,
    head: Option<Vec<String>>,
    flush_each: bool,
}

impl Output {
    /// Opens the output; `flush_each`: flush after every row (for a stream on standard input).
    pub(crate) fn open(path: Option<&str>, head: Vec<String>, flush_each: bool) -> Result<Output> {
        let (inner, file): (Box<dyn Write>, _) = match path {
            None | Some("-") => (Box::new(std::io::BufWriter::new(std::io::stdout())), None),
            Some(p) => {
                check_writable(p)?;
                let tmp = beside(Path::new(p), "tmp")?;
                let f = std::fs::File::create(&tmp).map_err(|e| CliError::io(p, e))?;
                (
                    Box::new(std::io::BufWriter::new(f)),
                    Some((tmp, PathBuf::from(p))),
                )
            }
        };
        Ok(Output {
            writer: csv::WriterBuilder::new().from_writer(inner),
            file,
            head: Some(head),
            flush_each: flush_each && path.is_none(),
        })
    }

    /// The rows to report as written before an error: none when writing a file (it is
    /// removed, nothing reached standard output).
    pub(crate) fn shown(&self, rows: u64) -> u64 {
        if self.file.is_some() { 0 } else { rows }
    }

    fn err(&self, e: impl std::fmt::Display) -> CliError {
        match &self.file {
            Some((_, p)) => CliError::io(p.display(), e),
            None => write_err(e),
        }
    }

    /// Writes one row (the header first, if it has not gone out yet).
    pub(crate) fn row(&mut self, rec: &[String]) -> Result<()> {
        if let Some(h) = self.head.take() {
            self.writer.write_record(&h).map_err(|e| self.err(e))?;
        }
        self.writer.write_record(rec).map_err(|e| self.err(e))?;
        if self.flush_each {
            self.writer.flush().map_err(|e| self.err(e))?;
        }
        Ok(())
    }

    /// Writes the header if no row did, flushes, and moves a file into place.
    pub(crate) fn finish(mut self) -> Result<()> {
        if let Some(h) = self.head.take() {
            self.writer.write_record(&h).map_err(|e| self.err(e))?;
        }
        self.writer.flush().map_err(|e| self.err(e))?;
        if let Some((tmp, path)) = self.file.take() {
            std::fs::rename(&tmp, &path).map_err(|e| {
                let _ = std::fs::remove_file(&tmp);
                CliError::io(path.display(), e)
            })?;
        }
        Ok(())
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        if let Some((tmp, _)) = self.file.take() {
            let _ = std::fs::remove_file(tmp);
        }
    }
}
