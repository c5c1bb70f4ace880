//! `igmn learn`: a new model from a CSV stream, or one continued.
use std::path::Path;
use std::time::Instant;

use super::{
    Ranges, check_all_columns_used, check_writable, fmt_num, ignored_columns, load_model,
    model_columns, progress, ranges_from_data, regions_of,
};
use crate::error::{CliError, Result};
use crate::spec::{RegionSpec, default_regions, parse_regions};
use crate::table::{Table, read_ranges};
use igmn_core::{Igmn, IgmnConfig};

/// Everything `igmn learn` needs.
#[derive(Debug, Clone)]
pub struct LearnArgs {
    /// Data file or `-`.
    pub data: String,
    /// More data files (same header), learned after `data` — in order, or with `jobs` > 1 in
    /// parallel and merged.
    pub more: Vec<String>,
    /// Files learned at once (each into its own model, merged at the end); 1: in order.
    pub jobs: usize,
    /// Model file.
    pub model: String,
    /// `--regions` specification.
    pub regions: Option<String>,
    /// `--column-delta` items, `COL=δ`.
    pub column_delta: Vec<String>,
    /// Domains, required for a new model.
    pub ranges: Option<Ranges>,
    /// The configuration built from the options (regions are filled in here).
    pub config: IgmnConfig,
    /// Names of the configuration options the user gave explicitly.
    pub explicit: Vec<&'static str>,
    /// `--preset paper`: unless `config` names error regions, the error-driven test measures
    /// the last region (see `IgmnConfig::paper`).
    pub paper_preset: bool,
    /// Start a new model even if the file exists.
    pub new: bool,
    /// With `new`: overwrite MODEL even if it is not a model file (e.g. a CSV named by mistake).
    pub force: bool,
    /// No progress bar, no summary.
    pub quiet: bool,
    /// Columns of the file not to learn (names or indices).
    pub ignore: Vec<String>,
    /// Class columns (text labels), each learned as a region of indicator columns
    /// `NAME=class`, one per class found in a first pass over the file (`igmn classify`
    /// recalls them).
    pub classes: Vec<String>,
}

/// `igmn learn`.
pub fn learn(args: LearnArgs) -> Result<()> {
    let mut table = Table::open(&args.data)?;
    // Where the model goes is checked before the first row is read: a long run must not end
    // in "No such file", nor overwrite a file that is not a model.
    check_writable(&args.model)?;
    let exists = Path::new(&args.model).exists();
    if exists && !Igmn::is_model_file(&args.model) && !(args.new && args.force) {
        return Err(CliError::Usage(format!(
            "{} exists and is not an igmn model file (is it a data file given as --model?); \
             nothing was read or written. To replace it by a new model: --new --force",
            args.model
        )));
    }
    let continuing = exists && !args.new;
    let mut net = if continuing {
        if !args.explicit.is_empty() || args.regions.is_some() || args.ranges.is_some() {
            let mut given: Vec<&str> = args.explicit.clone();
            if args.regions.is_some() {
                given.push("regions");
            }
            if !args.classes.is_empty() {
                given.push("classes");
            }
            match args.ranges {
                Some(Ranges::FromData) => given.push("range-from-data"),
                Some(Ranges::File(_)) => given.push("ranges"),
                None => {}
            }
            return Err(CliError::Usage(format!(
                "{} exists, so learning continues it with its own settings; --{} would be \
                 ignored (pass --new to start a new model)",
                args.model,
                // The flags' spelling (clap's ids use `_`).
                given.join(", --").replace('_', "-")
            )));
        }
        load_model(&args.model)?
    } else {
        let ignored = ignored_columns(&args.ignore, table.header(), table.name())?;
        let class_cols = class_columns(&args.classes, &ignored, &table)?;
        let mut specs: Vec<RegionSpec> = match &args.regions {
            Some(s) => parse_regions(s, table.header())?,
            None => default_regions(table.header())
                .into_iter()
                .filter(|r| {
                    !r.columns
                        .iter()
                        .any(|c| ignored.contains(c) || class_cols.contains(c))
                })
                .collect(),
        };
        if let Some(s) = specs
            .iter()
            .find(|s| s.columns.iter().any(|c| class_cols.contains(c)))
        {
            return Err(CliError::Usage(format!(
                "region `{}` takes a --classes column as numbers; a class column makes its own \
                 region (leave it out of --regions)",
                s.name
            )));
        }
        if specs.is_empty() {
            return Err(CliError::Usage(
                "every column is ignored: nothing to learn".into(),
            ));
        }
        let (lo, hi) = match &args.ranges {
            None => {
                return Err(CliError::Usage(
                    "a new model needs the domain of each column: --ranges FILE or \
                     --range-from-data"
                        .into(),
                ));
            }
            Some(Ranges::File(f)) => read_ranges(f, table.header())?,
            Some(Ranges::FromData) => {
                if table.is_stdin() {
                    return Err(CliError::Usage(
                        "--range-from-data needs two passes over a file; standard input can be \
                         read only once (give --ranges FILE instead)"
                            .into(),
                    ));
                }
                let mut skip = ignored.clone();
                skip.extend(&class_cols);
                let mut r = ranges_from_data(&args.data, &skip)?;
                for f in &args.more {
                    let (lo, hi) = ranges_from_data(f, &skip)?;
                    for i in 0..r.0.len() {
                        r.0[i] = r.0[i].min(lo[i]);
                        r.1[i] = r.1[i].max(hi[i]);
                    }
                }
                table = Table::open(&args.data)?;
                r
            }
        };
        let (mut lo, mut hi) = (lo, hi);
        let mut header = table.header().to_vec();
        if !class_cols.is_empty() {
            let mut sources = vec![args.data.clone()];
            sources.extend(args.more.iter().cloned());
            for (name, cols, classes) in one_hot_classes(&mut table, &sources, &class_cols)? {
                for (&v, class) in cols.iter().zip(&classes) {
                    if header.len() <= v {
                        header.resize(v + 1, String::new());
                        lo.resize(v + 1, f64::NAN);
                        hi.resize(v + 1, f64::NAN);
                    }
                    header[v] = crate::table::class_column(&name, class);
                    (lo[v], hi[v]) = (0.0, 1.0);
                }
                specs.push(RegionSpec {
                    name,
                    columns: cols,
                });
            }
        }
        let learned: Vec<usize> = specs.iter().flat_map(|s| s.columns.clone()).collect();
        crate::table::require_ranges(&lo, &learned, &header, "the ranges")?;
        let delta = args.config.delta;
        if !(delta.is_finite() && delta > 0.0) {
            return Err(CliError::Usage(format!(
                "--delta must be a number > 0 (a fraction of each column's range, typically \
                 0.01 to 0.5), not {}",
                fmt_num(delta)
            )));
        }
        let own = column_deltas(&args.column_delta, &header, &learned, table.name())?;
        let delta_of = |c: usize| own.iter().find(|(i, _)| *i == c).map_or(delta, |o| o.1);
        for s in &specs {
            for &c in &s.columns {
                let delta = delta_of(c);
                let w = hi[c] - lo[c];
                let sd = delta * w;
                let ordinary = w.is_finite() && (w * w).is_finite() && w * w > 0.0;
                if ordinary && !((sd * sd).is_finite() && sd * sd > 0.0) {
                    return Err(CliError::Usage(format!(
                        "--delta {} with column `{}`'s range {} gives the initial variance \
                         (δ·range)² = {}, not a finite positive double: δ is a fraction of the \
                         range (typically 0.01 to 0.5)",
                        fmt_num(delta),
                        header[c],
                        fmt_num(w),
                        fmt_num(sd * sd)
                    )));
                }
                if !(w.is_finite() && (sd * sd).is_finite() && sd * sd > 0.0) {
                    return Err(CliError::Spec(format!(
                        "column `{}`: range [{}, {}] gives the initial variance (δ·range)² = \
                         ({}·{})², which is not a finite positive double; rescale the \
                         column or give its domain in a --ranges file",
                        header[c],
                        fmt_num(lo[c]),
                        fmt_num(hi[c]),
                        fmt_num(delta),
                        fmt_num(w)
                    )));
                }
            }
        }
        let mut cfg = args.config.clone();
        cfg.regions = regions_of(&specs, &lo, &hi, &header);
        for (r, s) in cfg.regions.iter_mut().zip(&specs) {
            if s.columns.iter().any(|c| own.iter().any(|(i, _)| i == c)) {
                r.deltas = s.columns.iter().map(|&c| delta_of(c)).collect();
            }
        }
        if args.paper_preset && cfg.error_regions.is_empty() {
            cfg.error_regions = igmn_core::IgmnConfig::paper(cfg.regions.clone()).error_regions;
        }
        Igmn::new(cfg)?
    };
    let cols = model_columns(&net, &mut table)?;
    // A model remembers the columns it was told to ignore: continuing it, they need not be
    // named again (those of them this file has are skipped); naming others replaces them.
    let ignore: Vec<String> = if args.ignore.is_empty() && continuing {
        super::remembered_ignore(&net)
            .into_iter()
            .filter(|c| table.header().contains(c))
            .collect()
    } else {
        args.ignore.clone()
    };
    let ignored = ignored_columns(&ignore, table.header(), table.name())?;
    if !ignored.is_empty() || !args.ignore.is_empty() {
        super::remember_ignore(&mut net, &ignored, table.header());
    }
    if let Some(&c) = ignored.iter().find(|c| cols.contains(c)) {
        return Err(CliError::Usage(format!(
            "column `{}` is learned by the model (or named by --regions), so it cannot be \
             --ignore'd",
            table.header()[c]
        )));
    }
    check_all_columns_used(&cols, &ignored, &table)?;
    let start = Instant::now();
    let before = net.stats().clone();
    let k_before = net.len();
    let mut far = FarValues::new(&net);
    let name = table.name().to_string();
    let mut rows = if args.jobs > 1 && !args.more.is_empty() {
        0
    } else {
        learn_table(&mut net, table, cols, args.quiet, &mut far)?
    };
    if args.jobs > 1 && !args.more.is_empty() {
        rows = learn_in_parallel(&mut net, &args, &ignore, &mut far)?;
    } else {
        for f in &args.more {
            let mut t = Table::open(f)?;
            let cols = model_columns(&net, &mut t)?;
            let ignored = ignored_columns(&ignore, t.header(), t.name())?;
            check_all_columns_used(&cols, &ignored, &t)?;
            rows += learn_table(&mut net, t, cols, args.quiet, &mut far)?;
        }
    }
    let secs = start.elapsed().as_secs_f64();
    if rows == 0 {
        // A header-only file: nothing learned, nothing written (a new model needs a row).
        if !continuing {
            return Err(CliError::Empty {
                file: name,
                msg: format!(
                    "no data rows: nothing learned, so no model was written to {}",
                    args.model
                ),
            });
        }
        if !args.quiet {
            eprintln!(
                "igmn: warning: {name} has no data rows: nothing learned, {} left as it was",
                args.model
            );
        }
        return Ok(());
    }
    net.save(&args.model)?;
    if !args.quiet {
        eprintln!(
            "learned {rows} rows in {secs:.2} s ({:.0} rows/s); {} components; model saved to {}",
            rows as f64 / secs.max(1e-9),
            net.len(),
            args.model
        );
        let st = net.stats();
        let created = st.created - before.created;
        let removed = st.removed - before.removed;
        if let Some(w) = churn_warning(created, removed, k_before, net.len(), rows) {
            eprintln!("{w}");
        }
        if let Some(w) = far.warning() {
            eprintln!("{w}");
        }
    }
    Ok(())
}

/// Learns every row of `table` (columns `cols`) into `net`, with a progress bar; returns the rows.
fn learn_table(
    net: &mut Igmn,
    table: Table,
    cols: Vec<usize>,
    quiet: bool,
    far: &mut FarValues,
) -> Result<u64> {
    let bar = progress(&table, quiet);
    let width = cols.len();
    let name = table.name().to_string();
    let mut rows = 0u64;
    for block in crate::table::parse_ahead(table, cols, 1024) {
        let block = block?;
        for (z, &line) in block.values.chunks_exact(width).zip(&block.lines) {
            far.check(net, z, line);
            net.learn(z).map_err(|e| CliError::Cell {
                file: name.clone(),
                line,
                column: "(row)".into(),
                value: format!("{z:?}"),
                msg: match e {
                    igmn_core::IgmnError::Numerical(_) => "numerically impossible to learn",
                    _ => "rejected by the model",
                },
            })?;
            rows += 1;
        }
        if let Some(b) = &bar {
            b.set_position(block.position);
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(rows)
}

/// `--jobs N` over several files: each file learned into a new model with `net`'s settings,
/// N at a time, the models merged in file order by a tree (absorb, then compact by Runnalls
/// merges to the larger K), and the result absorbed into `net` (compacted to the larger of
/// the two K when `net` already has components). Returns the rows learned.
fn learn_in_parallel(
    net: &mut Igmn,
    args: &LearnArgs,
    ignore: &[String],
    far: &mut FarValues,
) -> Result<u64> {
    use rayon::prelude::*;
    let files: Vec<&String> = std::iter::once(&args.data).chain(&args.more).collect();
    let empty = Igmn::new(net.config().raw().clone())?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs)
        .build()
        .map_err(|e| CliError::Usage(format!("--jobs {}: {e}", args.jobs)))?;
    let parts: Vec<Result<(Igmn, u64, FarValues)>> = pool.install(|| {
        files
            .par_iter()
            .map(|f| {
                let mut part = empty.clone();
                let mut t = Table::open(f)?;
                let cols = model_columns(&part, &mut t)?;
                let ignored = ignored_columns(ignore, t.header(), t.name())?;
                check_all_columns_used(&cols, &ignored, &t)?;
                let mut far = FarValues::new(&part);
                let rows = learn_table(&mut part, t, cols, true, &mut far)?;
                Ok((part, rows, far))
            })
            .collect()
    });
    let mut models = Vec::with_capacity(parts.len());
    let mut rows = 0;
    for p in parts {
        let (m, r, f) = p?;
        rows += r;
        far.absorb(f);
        models.push(m);
    }
    let merge = |mut a: Igmn, b: Igmn| -> Result<Igmn> {
        if b.is_empty() {
            return Ok(a);
        }
        if a.is_empty() {
            return Ok(b);
        }
        let k = a.len().max(b.len());
        a.absorb(&b, igmn_core::Absorb::Insert)?;
        a.compact(0.0, igmn_core::CompactTo::Count(k))?;
        Ok(a)
    };
    while models.len() > 1 {
        let mut next = Vec::with_capacity(models.len().div_ceil(2));
        let mut it = models.into_iter();
        while let Some(a) = it.next() {
            next.push(match it.next() {
                Some(b) => merge(a, b)?,
                None => a,
            });
        }
        models = next;
    }
    let merged = models.pop().expect("at least one file");
    let notes = net.notes().clone();
    *net = merge(std::mem::replace(net, empty), merged)?;
    for (k, v) in notes {
        net.set_note(k, v);
    }
    Ok(rows)
}

/// The indices of the `--classes` columns of `table`; a column also `--ignore`d is refused.
pub(crate) fn class_columns(
    classes: &[String],
    ignored: &[usize],
    table: &Table,
) -> Result<Vec<usize>> {
    let cols = ignored_columns(classes, table.header(), table.name())?;
    if let Some(&c) = cols.iter().find(|c| ignored.contains(c)) {
        return Err(CliError::Usage(format!(
            "column `{}` is both a --classes column and --ignore'd",
            table.header()[c]
        )));
    }
    Ok(cols)
}

/// A class column as `--classes` learns it: (name, its indicator columns, its classes).
pub(crate) type ClassColumn = (String, Vec<usize>, Vec<String>);

/// Each class column as `--classes` learns it: its classes found in a first pass over
/// `sources` (refused for standard input), then its 0/1 indicator columns in `table`, which is
/// reopened at `sources[0]`.
pub(crate) fn one_hot_classes(
    table: &mut Table,
    sources: &[String],
    class_cols: &[usize],
) -> Result<Vec<ClassColumn>> {
    if table.is_stdin() {
        return Err(CliError::Usage(
            "--classes finds the classes in a first pass over a file; standard input can be \
             read only once"
                .into(),
        ));
    }
    let found = classes_in(sources, class_cols)?;
    *table = Table::open(&sources[0])?;
    class_cols
        .iter()
        .zip(found)
        .map(|(&c, classes)| {
            let name = table.header()[c].clone();
            let cols = table.one_hot(&name, classes.clone())?;
            Ok((name, cols, classes))
        })
        .collect()
}

/// The classes of each of `cols` (text columns) in a first pass over the files, sorted; a
/// column with a single class is an error (there is nothing to tell apart).
fn classes_in(paths: &[String], cols: &[usize]) -> Result<Vec<Vec<String>>> {
    let path = paths[0].as_str();
    let mut sets = vec![std::collections::BTreeSet::new(); cols.len()];
    let mut t = Table::open(path)?;
    for p in paths {
        let mut tp = Table::open(p)?;
        let mut none: [f64; 0] = [];
        while tp.next_row(&[], &mut none)? {
            let raw = tp.raw();
            for (set, &c) in sets.iter_mut().zip(cols) {
                set.insert(raw[c].trim().to_string());
            }
        }
        t = tp;
    }
    sets.into_iter()
        .zip(cols)
        .map(|(set, &c)| {
            if set.len() < 2 {
                Err(CliError::Spec(format!(
                    "{path}: class column `{}` holds {} class{} ({}): nothing to tell apart",
                    t.header()[c],
                    set.len(),
                    if set.len() == 1 { "" } else { "es" },
                    set.iter().cloned().collect::<Vec<_>>().join(", ")
                )))
            } else {
                Ok(set.into_iter().collect())
            }
        })
        .collect()
}

/// Rows with a value far outside its column's domain ([`Igmn::far_outside`], the rule the
/// Python package warns by too): learned like any other, counted for one warning at the end.
struct FarValues {
    /// (min, max) of each learned column, in the order of the row.
    domain: Vec<(f64, f64)>,
    /// The columns' names, in the same order.
    names: Vec<String>,
    rows: u64,
    first: Option<(u64, usize, f64)>,
}

impl FarValues {
    fn new(net: &Igmn) -> FarValues {
        let regions = net.config().regions();
        let domain = regions
            .iter()
            .flat_map(|r| r.min.iter().copied().zip(r.max.iter().copied()))
            .collect();
        FarValues {
            domain,
            names: regions.iter().flat_map(|r| r.labels.clone()).collect(),
            rows: 0,
            first: None,
        }
    }

    fn check(&mut self, net: &Igmn, z: &[f64], line: u64) {
        if let Some(c) = net.far_outside(z) {
            self.rows += 1;
            self.first.get_or_insert((line, c, z[c]));
        }
    }

    /// Adds the counts of another file's rows (the first far value stays the earlier file's).
    fn absorb(&mut self, o: FarValues) {
        self.rows += o.rows;
        if self.first.is_none() {
            self.first = o.first;
        }
    }

    fn warning(&self) -> Option<String> {
        let (line, c, v) = self.first?;
        let (lo, hi) = self.domain[c];
        Some(format!(
            "igmn: warning: {} row{} held values more than {} ranges outside their column's \
             domain (first: line {line}, column `{}` = {} for the domain [{}, {}]); they were \
             learned. Check the data (units, a parse error, a sentinel such as 1e308) or the \
             ranges.",
            self.rows,
            if self.rows == 1 { "" } else { "s" },
            igmn_core::FAR_OUTSIDE_RANGES,
            self.names[c],
            fmt_num(v),
            fmt_num(lo),
            fmt_num(hi)
        ))
    }
}

/// One warning when this run's settings churn: many more components created than kept, or
/// about one new component per few rows (this run's counts, not the model's lifetime ones).
fn churn_warning(
    created: u64,
    removed: u64,
    k_before: usize,
    k: usize,
    rows: u64,
) -> Option<String> {
    churns(created, k, rows).map(|why| {
        format!(
            "igmn: warning: this run created {created} components and removed {removed} over \
             {rows} rows ({k_before} → {k} components): the settings fit this stream poorly \
             ({}). Try a larger --delta (it should match the spread within a cluster as a \
             fraction of the range), a laxer novelty (--eps-max higher, or --beta lower), or let \
             `igmn tune DATA` search.",
            why
        )
    })
}

/// Whether a run that created `created` components over `rows` rows, ending with `k`, churns
/// (and why): the rule of `learn`'s warning, which `tune` applies to its best setting too.
pub(crate) fn churns(created: u64, k: usize, rows: u64) -> Option<&'static str> {
    if created > 20 && created > 10 * (k as u64).max(1) {
        Some("most components are created only to be removed")
    } else if rows > 100 && created * 5 > rows {
        Some("about one component per few rows")
    } else {
        None
    }
}

/// The `--column-delta` items `COL=δ` as (column index, δ): each column named once (by name or
/// index), learned by the model, with a δ > 0.
fn column_deltas(
    items: &[String],
    header: &[String],
    learned: &[usize],
    file: &str,
) -> Result<Vec<(usize, f64)>> {
    let mut out: Vec<(usize, f64)> = Vec::new();
    for item in items.iter().map(|i| i.trim()).filter(|i| !i.is_empty()) {
        let (col, d) = item.rsplit_once('=').ok_or_else(|| {
            CliError::Usage(format!(
                "--column-delta `{item}` is not COL=δ (e.g. bearing=0.05)"
            ))
        })?;
        let c = ignored_columns(&[col.trim().to_string()], header, file)?[0];
        let d: f64 = d.trim().parse().map_err(|_| {
            CliError::Usage(format!(
                "--column-delta `{item}`: `{}` is not a number",
                d.trim()
            ))
        })?;
        if !(d.is_finite() && d > 0.0) {
            return Err(CliError::Usage(format!(
                "--column-delta `{item}`: δ must be a number > 0 (a fraction of the column's \
                 range), not {}",
                fmt_num(d)
            )));
        }
        if !learned.contains(&c) {
            return Err(CliError::Usage(format!(
                "--column-delta `{item}`: column `{}` is not learned by the model",
                header[c]
            )));
        }
        if out.iter().any(|(i, _)| *i == c) {
            return Err(CliError::Usage(format!(
                "--column-delta: column `{}` is given twice",
                header[c]
            )));
        }
        out.push((c, d));
    }
    Ok(out)
}
