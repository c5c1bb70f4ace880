//! The `--regions` specification: which CSV columns form which region.
//!
//! `NAME:COLS[,NAME:COLS…]`, where `COLS` joins items with `+` and each item is a column name,
//! a 0-based column index `i`, or an inclusive index range `i-j`. Examples: `x:0-1,y:2`,
//! `pos:px+py,target:y`. Without `--regions`, every column is a region of its own, named after it.

use crate::error::{CliError, Result};

/// A region of the command line: its name and the data columns (indices into the header).
#[derive(Debug, Clone, PartialEq)]
pub struct RegionSpec {
    /// Region name.
    pub name: String,
    /// Column indices, in order.
    pub columns: Vec<usize>,
}

/// Parses `spec` against the data's header.
pub fn parse_regions(spec: &str, header: &[String]) -> Result<Vec<RegionSpec>> {
    let err = |m: String| CliError::Spec(format!("--regions `{spec}`: {m}"));
    let mut out: Vec<RegionSpec> = Vec::new();
    let mut used = vec![false; header.len()];
    for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (name, cols) = part
            .split_once(':')
            .ok_or_else(|| err(format!("`{part}` is not NAME:COLUMNS")))?;
        let name = name.trim();
        if name.is_empty() {
            return Err(err(format!("`{part}` has an empty region name")));
        }
        if out.iter().any(|r| r.name == name) {
            return Err(err(format!("region `{name}` is defined twice")));
        }
        let mut columns = Vec::new();
        for item in cols.split('+').map(str::trim) {
            if item.is_empty() {
                return Err(err(format!("region `{name}` has an empty column item")));
            }
            let found: Vec<usize> = if let Some(i) = header.iter().position(|h| h == item) {
                vec![i]
            } else if let Some((a, b)) = item.split_once('-') {
                let (a, b) = (index(a.trim(), header.len()), index(b.trim(), header.len()));
                match (a, b) {
                    (Some(a), Some(b)) if a <= b => (a..=b).collect(),
                    _ => return Err(unknown(item, header)),
                }
            } else if let Some(i) = index(item, header.len()) {
                vec![i]
            } else {
                return Err(unknown(item, header));
            };
            for c in found {
                if std::mem::replace(&mut used[c], true) {
                    return Err(err(format!("column `{}` is used twice", header[c])));
                }
                columns.push(c);
            }
        }
        out.push(RegionSpec {
            name: name.to_string(),
            columns,
        });
    }
    if out.is_empty() {
        return Err(err("no region given".into()));
    }
    Ok(out)
}

/// Every column its own region.
pub fn default_regions(header: &[String]) -> Vec<RegionSpec> {
    header
        .iter()
        .enumerate()
        .map(|(i, h)| RegionSpec {
            name: h.clone(),
            columns: vec![i],
        })
        .collect()
}

fn index(s: &str, n: usize) -> Option<usize> {
    s.parse::<usize>().ok().filter(|&i| i < n)
}

fn unknown(item: &str, header: &[String]) -> CliError {
    CliError::Spec(format!(
        "`{item}` is neither a column name nor a column index 0–{} (columns are: {})",
        header.len().saturating_sub(1),
        header.join(", ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn h(names: &[&str]) -> Vec<String> {
        names.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn indices_ranges_and_names() {
        let hd = h(&["a", "b", "c", "d"]);
        let r = parse_regions("x:0-1,y:3", &hd).unwrap();
        assert_eq!(r[0].columns, vec![0, 1]);
        assert_eq!(r[1].columns, vec![3]);
        let r = parse_regions("p:a+c, q: d", &hd).unwrap();
        assert_eq!(r[0].columns, vec![0, 2]);
        assert_eq!(r[1].columns, vec![3]);
    }

    #[test]
    fn rejects_bad_specs() {
        let hd = h(&["a", "b"]);
        for bad in [
            "x", "x:", ":a", "x:a,x:b", "x:a+a", "x:z", "x:5", "x:1-0", ",",
        ] {
            assert!(parse_regions(bad, &hd).is_err(), "{bad}");
        }
    }

    #[test]
    fn default_is_one_region_per_column() {
        let r = default_regions(&h(&["u", "v"]));
        assert_eq!(r.len(), 2);
        assert_eq!(r[1].name, "v");
    }
}
