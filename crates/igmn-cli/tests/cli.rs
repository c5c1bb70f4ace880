//! End-to-end tests of the `igmn` binary on small CSV files.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_igmn"))
}

struct Dir(PathBuf);

impl Dir {
    fn new(tag: &str) -> Dir {
        let p = std::env::temp_dir().join(format!("igmn-cli-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Dir(p)
    }
    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
    fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.path(name);
        std::fs::write(&p, text).unwrap();
        p
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

fn run_stdin(args: &[&str], input: &str) -> Output {
    run_in(None, args, Some(input))
}

/// Runs the command in `dir` (or here), feeding `input` on standard input if given.
fn run_in(dir: Option<&Path>, args: &[&str], input: Option<&str>) -> Output {
    let mut c = bin();
    c.args(args);
    if let Some(d) = dir {
        c.current_dir(d);
    }
    let Some(input) = input else {
        return c.output().unwrap();
    };
    let mut child = c
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    child.wait_with_output().unwrap()
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "failed: {}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn fails_with(o: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "should fail; stderr: {err}");
    assert!(err.contains(needle), "stderr `{err}` lacks `{needle}`");
}

/// Noisy sine: x swept over [−π, π], y = sin x + small deterministic noise.
fn sine_csv(n: usize) -> String {
    let mut s = String::from("x,y\n");
    let mut h: u64 = 12345;
    for i in 0..n {
        h = h
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let noise = ((h >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.04;
        let x = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * i as f64 / n as f64;
        s.push_str(&format!("{x},{}\n", x.sin() + noise));
    }
    s
}

fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let head = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    (head, rows)
}

/// A folder with `sine.csv` of `n` rows, and the paths of that file and of a model `m.igmn`.
fn sine_dir(tag: &str, n: usize) -> (Dir, String, String) {
    let d = Dir::new(tag);
    let data = d
        .write("sine.csv", &sine_csv(n))
        .to_str()
        .unwrap()
        .to_string();
    let model = d.path("m.igmn").to_str().unwrap().to_string();
    (d, data, model)
}

#[test]
fn learn_inspect_recall_recovers_the_sine() {
    let (_d, data, model) = sine_dir("sine", 2000);
    let (data, model) = (data.as_str(), model.as_str());
    ok(&run(&[
        "learn",
        data,
        "--model",
        model,
        "--range-from-data",
        "--quiet",
    ]));
    let text = ok(&run(&["inspect", "--model", model]));
    assert!(text.contains("D = 2"), "{text}");
    let json = ok(&run(&["inspect", "--model", model, "--json"]));
    assert!(json.contains("\"components\""));
    // Recall y at fresh x values from stdin.
    let mut query = String::from("x\n");
    let xs: Vec<f64> = (0..200).map(|i| -3.0 + 6.0 * i as f64 / 199.0).collect();
    for x in &xs {
        query.push_str(&format!("{x}\n"));
    }
    let out = ok(&run_stdin(
        &[
            "recall",
            "--model",
            model,
            "--given",
            "x",
            "--predict",
            "y",
            "-",
        ],
        &query,
    ));
    let (head, rows) = parse_csv(&out);
    assert_eq!(head, vec!["x", "y", "y_std"]);
    assert_eq!(rows.len(), xs.len());
    let rmse = (rows
        .iter()
        .map(|r| (r[1] - r[0].sin()).powi(2))
        .sum::<f64>()
        / rows.len() as f64)
        .sqrt();
    // Same bound as the library's sine test: well inside ε_max's tolerance of 0.2 in y.
    assert!(rmse < 0.1, "RMSE {rmse}");
    assert!(rows.iter().all(|r| r[2] > 0.0));
    // Score: every row gets a finite log-likelihood; summary gives the mean.
    let s = ok(&run(&["score", "--model", model, data, "--summary"]));
    assert!(s.starts_with("rows,mean_log_likelihood"), "{s}");
    let per_row = ok(&run(&["score", "--model", model, data, "--quiet"]));
    assert_eq!(per_row.lines().count(), 2001);
}

#[test]
fn a_columns_own_delta_sets_its_initial_spread_and_is_checked() {
    let (_d, data, model) = sine_dir("column-delta", 300);
    let (data, model) = (data.as_str(), model.as_str());
    let learn = |extra: &[&str]| {
        let mut a = vec![
            "learn",
            data,
            "--model",
            model,
            "--range-from-data",
            "--quiet",
        ];
        a.extend_from_slice(extra);
        run(&a)
    };
    ok(&learn(&[
        "--delta",
        "0.2",
        "--column-delta",
        "y=0.02",
        "--new",
    ]));
    let json = ok(&run(&["inspect", "--model", model, "--json"]));
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let cfg = &v["config"];
    let lo_hi = |r: usize| {
        let r = &cfg["regions"][r];
        (r["min"][0].as_f64().unwrap(), r["max"][0].as_f64().unwrap())
    };
    let ((x0, x1), (y0, y1)) = (lo_hi(0), lo_hi(1));
    let sigma: Vec<f64> = cfg["sigma_ini"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_f64().unwrap())
        .collect();
    // σ_ini = δ·range: x at --delta, y at its own.
    assert!((sigma[0] - 0.2 * (x1 - x0)).abs() < 1e-12, "{sigma:?}");
    assert!((sigma[1] - 0.02 * (y1 - y0)).abs() < 1e-12, "{sigma:?}");
    assert_eq!(cfg["regions"][1]["deltas"][0].as_f64(), Some(0.02));
    assert!(cfg["regions"][0].get("deltas").is_none());
    let text = ok(&run(&["inspect", "--model", model]));
    assert!(text.contains("δ 0.02"), "{text}");
    // Continuing a model with its own settings: the option would be ignored.
    fails_with(
        &learn(&["--column-delta", "y=0.05"]),
        "--column-delta, --range-from-data would",
    );
    for (bad, why) in [
        ("y", "is not COL=δ"),
        ("z=0.1", "z"),
        ("y=0", "δ must be a number > 0"),
        ("y=abc", "is not a number"),
        ("y=0.1,1=0.2", "given twice"),
    ] {
        fails_with(&learn(&["--column-delta", bad, "--new"]), why);
    }
    fails_with(
        &learn(&["--column-delta", "y=0.1", "--ignore", "y", "--new"]),
        "not learned",
    );
}

#[test]
fn cluster_gives_one_component_per_blob() {
    let d = Dir::new("blobs");
    // Four well-separated blobs, visited one after another (a data flow).
    let centres = [(1.0, 1.0), (9.0, 1.0), (1.0, 9.0), (9.0, 9.0)];
    let mut s = String::from("a,b\n");
    let mut h: u64 = 7;
    let mut rnd = || {
        h = h
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (h >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for &(cx, cy) in &centres {
        for _ in 0..300 {
            s.push_str(&format!("{},{}\n", cx + 0.6 * rnd(), cy + 0.6 * rnd()));
        }
    }
    let data = d.write("blobs.csv", &s);
    let ranges = d.write("ranges.csv", "a,b\n0,0\n10,10\n");
    let model = d.path("m.igmn");
    let (data, ranges, model) = (
        data.to_str().unwrap(),
        ranges.to_str().unwrap(),
        model.to_str().unwrap(),
    );
    ok(&run(&[
        "learn",
        data,
        "--model",
        model,
        "--ranges",
        ranges,
        "--regions",
        "p:a+b",
        "--beta",
        "0.01",
        "--delta",
        "0.05",
        "--quiet",
    ]));
    let out = ok(&run(&["cluster", "--model", model, data]));
    let (head, rows) = parse_csv(&out);
    assert_eq!(head, vec!["a", "b", "component", "posterior"]);
    let mut seen: Vec<f64> = Vec::new();
    for (b, chunk) in rows.chunks(300).enumerate() {
        let c = chunk[0][2];
        assert!(
            chunk.iter().all(|r| r[2] == c),
            "blob {b} split over components"
        );
        assert!(!seen.contains(&c), "blob {b} shares component {c}");
        seen.push(c);
    }
    let json = ok(&run(&["inspect", "--model", model, "--json"]));
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["components"].as_array().unwrap().len(), 4, "{json}");
    // The documented schema (docs/cli.md): the config in the flags' spellings, and every
    // component's full mean and covariance, also per region.
    assert_eq!(v["schema"], 1);
    assert_eq!(v["config"]["novelty"], "beta");
    assert_eq!(v["config"]["removal"], "off");
    let regions = v["config"]["regions"].as_array().unwrap();
    let c = &v["components"][0];
    assert_eq!(c["covariance"].as_array().unwrap().len(), 4);
    for (r, part) in regions.iter().zip(c["regions"].as_array().unwrap()) {
        let n = r["columns"].as_array().unwrap().len();
        assert_eq!(part["covariance"].as_array().unwrap().len(), n * n);
        assert_eq!(part["mean"].as_array().unwrap().len(), n);
    }
    for key in ["id", "prior", "sp", "age", "mean"] {
        assert!(!c[key].is_null(), "{key}");
    }
    let text = ok(&run(&["inspect", "--model", model]));
    assert!(
        text.contains("correlations:") && text.contains("--removal off"),
        "{text}"
    );
}

#[test]
fn learning_from_a_pipe_and_continuing() {
    let d = Dir::new("pipe");
    let ranges = d.write("r.csv", "-3.2,-1.2\n3.2,1.2\n");
    let model = d.path("m.igmn");
    let (ranges, model) = (ranges.to_str().unwrap(), model.to_str().unwrap());
    let csv = sine_csv(500);
    ok(&run_stdin(
        &["learn", "-", "--model", model, "--ranges", ranges, "-q"],
        &csv,
    ));
    let before = std::fs::read(model).unwrap();
    ok(&run_stdin(&["learn", "-", "--model", model, "-q"], &csv));
    assert_ne!(
        std::fs::read(model).unwrap(),
        before,
        "continued learning changes the model"
    );
    // cluster --learn updates it too.
    let mid = std::fs::read(model).unwrap();
    ok(&run_stdin(
        &["cluster", "--model", model, "-", "--learn", "-q"],
        &csv,
    ));
    assert_ne!(std::fs::read(model).unwrap(), mid);
}

/// Every error exits non-zero with a message a user can act on, and leaves the model as it was.
#[test]
fn errors_are_reported_and_leave_the_model_unchanged() {
    let d = Dir::new("errors");
    let good = d.write("good.csv", &sine_csv(300));
    let model = d.path("m.igmn");
    let (good, model) = (good.to_str().unwrap(), model.to_str().unwrap());
    ok(&run(&[
        "learn",
        good,
        "--model",
        model,
        "--range-from-data",
        "-q",
    ]));
    let before = std::fs::read(model).unwrap();
    let unchanged = || assert_eq!(std::fs::read(model).unwrap(), before, "model changed");
    let write = |name: &str, text: &str| d.write(name, text).to_str().unwrap().to_string();

    let ragged = write("ragged.csv", "x,y\n0.1,0.2\n0.3\n");
    fails_with(
        &run(&["learn", &ragged, "--model", model]),
        "line 3: 1 fields, but the header has 2",
    );
    unchanged();
    let text = write("text.csv", "x,y\n0.1,0.2\n0.3,abc\n");
    fails_with(
        &run(&["learn", &text, "--model", model]),
        "line 3, column `y`: not a number (a text column? `learn --classes COLUMN` learns it as classes, `--ignore COLUMN` leaves it out) (`abc`)",
    );
    unchanged();
    let nan = write("nan.csv", "x,y\n0.1,NaN\n");
    fails_with(
        &run(&["learn", &nan, "--model", model]),
        "line 2, column `y`: not a finite number",
    );
    unchanged();
    let inf = write("inf.csv", "x,y\n0.1,0.2\n0.1,-inf\n");
    fails_with(
        &run(&["learn", &inf, "--model", model]),
        "not a finite number",
    );
    unchanged();
    // Dimension mismatch with the model: the data lacks a column the model needs.
    let lacks = write("lacks.csv", "x,z\n0.1,0.2\n");
    fails_with(&run(&["learn", &lacks, "--model", model]), "no column `y`");
    fails_with(
        &run(&["cluster", "--model", model, &lacks]),
        "no column `y`",
    );
    fails_with(&run(&["score", "--model", model, &lacks]), "no column `y`");
    unchanged();
    // Unknown names.
    fails_with(
        &run(&[
            "recall",
            "--model",
            model,
            "--given",
            "nope",
            "--predict",
            "y",
            good,
        ]),
        "unknown region `nope`",
    );
    fails_with(
        &run(&[
            "recall",
            "--model",
            model,
            "--given",
            "x",
            "--predict",
            "x",
            good,
        ]),
        "recalled from itself",
    );
    fails_with(
        &run(&[
            "learn",
            good,
            "--model",
            model,
            "--new",
            "--range-from-data",
            "--regions",
            "a:x+q",
        ]),
        "`q` is neither a column name",
    );
    unchanged();
    // Settings cannot silently be ignored when continuing.
    fails_with(
        &run(&["learn", good, "--model", model, "--delta", "0.5"]),
        "--delta would be ignored",
    );
    unchanged();
    // A new model needs domains; stdin cannot give them from data; constant columns are empty.
    let fresh = d.path("fresh.igmn");
    let fresh = fresh.to_str().unwrap();
    fails_with(
        &run(&["learn", good, "--model", fresh]),
        "--ranges FILE or --range-from-data",
    );
    fails_with(
        &run_stdin(
            &["learn", "-", "--model", fresh, "--range-from-data"],
            &sine_csv(10),
        ),
        "standard input can be read only once",
    );
    let constant = write("constant.csv", "x,y\n1,0.5\n1,0.7\n");
    fails_with(
        &run(&["learn", &constant, "--model", fresh, "--range-from-data"]),
        "column `x` is constant",
    );
    let bad_ranges = write("badr.csv", "0,0\n1\n");
    fails_with(
        &run(&["learn", good, "--model", fresh, "--ranges", &bad_ranges]),
        "different lengths",
    );
    let bad_delta = run(&[
        "learn",
        good,
        "--model",
        fresh,
        "--range-from-data",
        "--delta",
        "-1",
    ]);
    fails_with(&bad_delta, "--delta must be a number > 0");
    assert!(!Path::new(fresh).exists(), "no model is written on failure");
    // Unreadable and corrupt model files.
    fails_with(
        &run(&["inspect", "--model", "/nonexistent/m.igmn"]),
        "no such model file",
    );
    let corrupt = write("corrupt.igmn", "IGMN-RS\0garbage garbage garbage");
    fails_with(
        &run(&["inspect", "--model", &corrupt]),
        "corrupt or unsupported model file",
    );
    let mut truncated = before.clone();
    truncated.truncate(before.len() / 2);
    let trunc = d.path("trunc.igmn");
    std::fs::write(&trunc, &truncated).unwrap();
    fails_with(
        &run(&["score", "--model", trunc.to_str().unwrap(), good]),
        "truncated",
    );
    fails_with(
        &run(&["learn", good, "--model", trunc.to_str().unwrap()]),
        "corrupt",
    );
    assert_eq!(std::fs::read(&trunc).unwrap(), truncated);
    // Empty input.
    let empty = write("empty.csv", "");
    fails_with(&run(&["learn", &empty, "--model", model]), "no header row");
    unchanged();
}

#[test]
fn help_prints_the_library_defaults() {
    let out = ok(&run(&["learn", "--help"]));
    // The defaults of docs/bench/defaults.md: δ 0.15, χ² β 0.1, no removal.
    for needle in [
        "[default: 0.15]",
        "[default: 0.1]",
        "[default: off]",
        "[default: exact]",
        "[default: fast]",
    ] {
        assert!(out.contains(needle), "help lacks {needle}");
    }
}

fn components_of(model: &str) -> usize {
    let json = ok(&run(&["inspect", "--model", model, "--json"]));
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["components"].as_array().unwrap().len()
}

/// `--removal off`, then `igmn compact --target-k 3` on three clusters, then `igmn refine`;
/// bad uses are errors that leave the model as it was.
#[test]
fn removal_compact_and_refine_end_to_end() {
    let dir = Dir::new("compact");
    let mut csv = String::from("a,b\n");
    for i in 0..900 {
        let c = (i * 7) % 3;
        let (x, y) = [(0.0, 0.0), (5.0, 5.0), (10.0, 0.0)][c];
        let t = i as f64;
        csv.push_str(&format!(
            "{},{}\n",
            x + 0.3 * (t * 0.37).sin(),
            y + 0.3 * (t * 0.91).cos()
        ));
    }
    let data = dir.write("d.csv", &csv);
    let data = data.to_str().unwrap();
    let model = dir.path("m.igmn");
    let model = model.to_str().unwrap();
    ok(&run(&[
        "learn",
        data,
        "--model",
        model,
        "--range-from-data",
        "--delta",
        "0.02",
        "--removal",
        "off",
        "--quiet",
    ]));
    let k = components_of(model);
    assert!(k > 3, "without removal a pass keeps its fragments: {k}");
    let refused = dir.path("x.igmn");
    let err = run(&[
        "learn",
        data,
        "--model",
        refused.to_str().unwrap(),
        "--range-from-data",
        "--rho",
        "2",
    ]);
    assert!(!err.status.success());
    assert!(String::from_utf8_lossy(&err.stderr).contains("rho"));
    // A refused new model leaves nothing behind, not even its lock file.
    assert!(!refused.exists());
    assert!(!dir.path("x.igmn.lock").exists());
    // Compact needs a stopping rule.
    assert!(!run(&["compact", "--model", model]).status.success());
    let before = std::fs::read(model).unwrap();
    let bad = run(&["compact", "--model", model, "--target-k", "0"]);
    assert!(!bad.status.success());
    assert_eq!(
        std::fs::read(model).unwrap(),
        before,
        "a failed compaction changes nothing"
    );
    let out = run(&["compact", "--model", model, "--target-k", "3"]);
    ok(&out);
    assert!(String::from_utf8_lossy(&out.stderr).contains("→ 3 components"));
    assert_eq!(components_of(model), 3);
    // Refine twice over the file: the log-likelihood does not fall.
    let out = run(&["refine", "--model", model, data, "--iters", "2"]);
    ok(&out);
    let lls: Vec<f64> = String::from_utf8_lossy(&out.stderr)
        .lines()
        .filter_map(|l| {
            l.split("log-likelihood ")
                .nth(1)?
                .split(' ')
                .next()?
                .parse()
                .ok()
        })
        .collect();
    assert_eq!(lls.len(), 2);
    assert!(lls[1] >= lls[0] - 1e-9, "{lls:?}");
    assert!(
        !run(&["refine", "--model", model, "-"]).status.success(),
        "no stdin"
    );
    // A model over other columns cannot refine on this file.
    let other = dir.write("o.csv", "c\n1\n2\n");
    assert!(
        !run(&["refine", "--model", model, other.to_str().unwrap()])
            .status
            .success()
    );
}

/// `igmn tune` runs its whole grid on a small stream, prints one CSV row per setting best
/// first, and recommends flags that `igmn learn` accepts.
#[test]
fn tune_prints_the_grid_and_flags_learn_accepts() {
    let dir = Dir::new("tune");
    let mut csv = String::from("a,b,c\n");
    for i in 0..1500 {
        let c = (i * 5) % 4;
        let t = i as f64;
        csv.push_str(&format!(
            "{},{},{}\n",
            3.0 * c as f64 + 0.2 * (t * 0.37).sin(),
            -2.0 * c as f64 + 0.2 * (t * 0.91).cos(),
            (c % 2) as f64 + 0.1 * (t * 1.3).sin()
        ));
    }
    let data = dir.write("d.csv", &csv);
    let data = data.to_str().unwrap();
    let out = run(&["tune", data, "--rows", "1200"]);
    let table = ok(&out);
    let lines: Vec<&str> = table.lines().collect();
    assert!(lines[0].starts_with("delta,novelty,removal,k,"));
    // 27 settings, and 9 more per δ the search adds past an edge the best lies on.
    assert!(
        lines.len() > 27 && (lines.len() - 1).is_multiple_of(9),
        "{table}"
    );
    // Best first: settings neither stopped nor churning by held-out score, then the churning
    // ones, then the stopped ones.
    let rows: Vec<Vec<&str>> = lines[1..].iter().map(|l| l.split(',').collect()).collect();
    let rank = |r: &Vec<&str>| (r[7] == "true") as u8 * 2 + (r[8] == "true") as u8;
    assert!(
        rows.windows(2).all(|w| rank(&w[0]) <= rank(&w[1])),
        "{table}"
    );
    let lls: Vec<f64> = rows
        .iter()
        .filter(|r| rank(r) == 0)
        .map(|r| r[5].parse().unwrap())
        .collect();
    assert!(lls.windows(2).all(|w| w[0] >= w[1]), "best first: {lls:?}");
    let advice = String::from_utf8_lossy(&out.stderr).to_string();
    let flags = advice
        .split("--range-from-data")
        .nth(1)
        .expect("a recommendation")
        .lines()
        .next()
        .unwrap()
        .trim();
    let model = dir.path("m.igmn");
    let mut args = vec![
        "learn",
        data,
        "--model",
        model.to_str().unwrap(),
        "--range-from-data",
        "--quiet",
    ];
    args.extend(flags.split_whitespace());
    ok(&run(&args));
    assert!(!run(&["tune", data, "--holdout", "1.5"]).status.success());
}

/// Every `igmn` command of the README's `sh` blocks runs as written (with and without its
/// optional `[…]` flags), on small files with the names it uses: the README cannot drift from
/// the tool.
#[test]
fn every_readme_command_runs() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md")).unwrap();
    let dir = Dir::new("readme");
    let rows = |n: usize, phase: f64| {
        let mut s = String::from("x,y\n");
        for i in 0..n {
            let x = -3.0 + 6.0 * ((i * 37) % n) as f64 / n as f64 + phase;
            s.push_str(&format!("{x},{}\n", x.sin()));
        }
        s
    };
    dir.write("data.csv", &rows(600, 0.0));
    dir.write("more.csv", &rows(200, 0.001));
    dir.write("query.csv", "x\n-1\n0\n0.5\n2\n");
    let mut labelled = String::from("x,y,label\n");
    for i in 0..300 {
        let x = -3.0 + 6.0 * ((i * 37) % 300) as f64 / 300.0;
        let label = if x.sin() > 0.0 { "up" } else { "down" };
        labelled.push_str(&format!("{x},{},{label}\n", x.sin()));
    }
    dir.write("labelled.csv", &labelled);
    dir.write("ranges.csv", "x,y\n-3.2,-1.1\n3.2,1.1\n");
    dir.write("intel.log", &intel_excerpt(2000));
    let mut in_sh = false;
    let mut commands = Vec::new();
    for line in readme.lines() {
        if line.starts_with("```") {
            in_sh = line.trim() == "```sh";
            continue;
        }
        let cmd = line.split('#').next().unwrap().trim();
        if in_sh && cmd.starts_with("igmn ") {
            commands.push(cmd.to_string());
        }
    }
    assert!(commands.len() >= 8, "{commands:?}");
    for cmd in &commands {
        // Optional parts: run without them, then with them.
        let plain: String = cmd
            .split(' ')
            .filter(|t| !t.starts_with('['))
            .collect::<Vec<_>>()
            .join(" ");
        let full = cmd.replace(['[', ']'], "");
        let variants = if full == plain {
            vec![plain]
        } else {
            vec![plain, full]
        };
        for variant in variants {
            let (args, stdin) = match variant.split_once(" < ") {
                Some((a, f)) => (
                    a.to_string(),
                    Some(std::fs::read_to_string(dir.path(f.trim())).unwrap()),
                ),
                None => (variant.clone(), None),
            };
            let argv: Vec<&str> = args.split_whitespace().skip(1).collect();
            let out = run_in(Some(&dir.0), &argv, stdin.as_deref());
            assert!(
                out.status.success(),
                "README command failed: {variant}\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
}

/// A header-less CSV is refused with a hint, and read with --no-header; extra columns are an
/// error unless ignored; numbers print in the shortest form that reads back, with an exponent
/// when huge; model-file errors name the file.
#[test]
fn nothing_silently_wrong() {
    let dir = Dir::new("silent");
    let data = dir.write("d.csv", "1,2\n3,4\n5,6.5\n");
    let model = dir.path("m.igmn");
    let (data, model) = (data.to_str().unwrap(), model.to_str().unwrap());
    let out = run(&["learn", data, "--model", model, "--range-from-data"]);
    assert!(!out.status.success());
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(
        msg.contains("--no-header") && msg.contains("looks like data"),
        "{msg}"
    );
    ok(&run(&[
        "learn",
        data,
        "--model",
        model,
        "--range-from-data",
        "--no-header",
        "--quiet",
    ]));
    let json = ok(&run(&[
        "inspect",
        "--model",
        model,
        "--json",
        "--no-header",
    ]));
    assert!(json.contains("\"0\"") || json.contains("0"), "{json}");
    // Extra columns: continuing a model over a,b with a file a,b,c is an error, unless ignored.
    let ab = dir.write("ab.csv", "a,b\n0,0\n1,1\n2,0.5\n");
    let abc = dir.write("abc.csv", "a,b,c\n0,0,7\n1,1,7\n");
    let m2 = dir.path("m2.igmn");
    let m2 = m2.to_str().unwrap();
    ok(&run(&[
        "learn",
        ab.to_str().unwrap(),
        "--model",
        m2,
        "--range-from-data",
        "--quiet",
    ]));
    let before = std::fs::read(m2).unwrap();
    let out = run(&["learn", abc.to_str().unwrap(), "--model", m2]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--ignore c"));
    assert_eq!(std::fs::read(m2).unwrap(), before);
    ok(&run(&[
        "learn",
        abc.to_str().unwrap(),
        "--model",
        m2,
        "--ignore",
        "c",
        "--quiet",
    ]));
    // --regions that leave a column out is an error too; --ignore of a label column works.
    let m3 = dir.path("m3.igmn");
    let m3 = m3.to_str().unwrap();
    let out = run(&[
        "learn",
        abc.to_str().unwrap(),
        "--model",
        m3,
        "--range-from-data",
        "--regions",
        "pos:0-1",
    ]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("`c`"));
    let lab = dir.write("lab.csv", "a,b,label\n0,0,1\n1,1,2\n2,0.5,1\n");
    ok(&run(&[
        "learn",
        lab.to_str().unwrap(),
        "--model",
        m3,
        "--range-from-data",
        "--ignore",
        "label",
        "--quiet",
    ]));
    // A column of 1e300: the error names the column and the cause.
    let huge = dir.write("h.csv", "a,b\n0,-1e300\n1,1e300\n");
    let out = run(&[
        "learn",
        huge.to_str().unwrap(),
        "--model",
        dir.path("h.igmn").to_str().unwrap(),
        "--range-from-data",
    ]);
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && msg.contains("column `b`") && msg.contains("2e300"),
        "{msg}"
    );
    // Rows echo every input column (a label included), then the new ones; --only prints just
    // the new ones; rows keep their order; cluster --learn starts a missing model.
    let out = ok(&run(&["score", "--model", m3, lab.to_str().unwrap()]));
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "a,b,label,log_likelihood");
    assert!(
        lines[1].starts_with("0,0,1,") && lines[3].starts_with("2,0.5,1,"),
        "{out}"
    );
    let out = ok(&run(&[
        "cluster",
        "--model",
        m3,
        lab.to_str().unwrap(),
        "--only",
    ]));
    assert_eq!(out.lines().next().unwrap(), "component,posterior");
    let summary = ok(&run(&[
        "score",
        "--model",
        m3,
        lab.to_str().unwrap(),
        "--summary",
    ]));
    assert_eq!(summary.lines().count(), 2, "one CSV summary: {summary}");
    let fresh = dir.path("fresh.igmn");
    let fresh = fresh.to_str().unwrap();
    assert!(
        !run(&["cluster", "--model", fresh, ab.to_str().unwrap(), "--learn"])
            .status
            .success()
    );
    let out = ok(&run(&[
        "cluster",
        "--model",
        fresh,
        ab.to_str().unwrap(),
        "--learn",
        "--range-from-data",
        "-q",
    ]));
    assert_eq!(out.lines().count(), 4);
    assert!(std::path::Path::new(fresh).exists());
    // Values far outside a ranges file: learned, and the model still answers.
    let far = dir.write("far.csv", "a,b\n0,0\n0.5,0.5\n1e300,0.2\n0.3,0.3\n");
    let rng = dir.write("rng.csv", "a,b\n0,0\n1,1\n");
    let m4 = dir.path("m4.igmn");
    let m4 = m4.to_str().unwrap();
    ok(&run(&[
        "learn",
        far.to_str().unwrap(),
        "--model",
        m4,
        "--ranges",
        rng.to_str().unwrap(),
        "--quiet",
    ]));
    let q = dir.write("q.csv", "a\n0.4\n");
    ok(&run(&[
        "recall",
        "--model",
        m4,
        "--given",
        "a",
        "--predict",
        "b",
        q.to_str().unwrap(),
    ]));
    let printed = ok(&run(&["score", "--model", m4, far.to_str().unwrap()]));
    assert!(
        printed.contains("1e300,"),
        "shortest form with an exponent: {printed}"
    );
    // A recall that cannot run writes nothing at all (not even the header).
    let out = run(&[
        "recall",
        "--model",
        m2,
        "--given",
        "a",
        "--predict",
        "a",
        ab.to_str().unwrap(),
    ]);
    assert!(
        !out.status.success() && out.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    // Settings that churn get one warning with what to change.
    let mut noisy = String::from("a,b\n");
    for i in 0..400 {
        let t = i as f64;
        noisy.push_str(&format!("{},{}\n", (t * 0.7).sin(), (t * 1.3).cos()));
    }
    let noisy = dir.write("noisy.csv", &noisy);
    let out = run(&[
        "learn",
        noisy.to_str().unwrap(),
        "--model",
        dir.path("n.igmn").to_str().unwrap(),
        "--range-from-data",
        "--delta",
        "0.001",
        "--eps-max",
        "0.01",
    ]);
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && msg.matches("warning").count() == 1 && msg.contains("igmn tune"),
        "{msg}"
    );
    // Model-file errors name the file; a directory is not a model.
    let bad = dir.write("bad.igmn", "not a model");
    let out = run(&["inspect", "--model", bad.to_str().unwrap()]);
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(
        msg.contains("bad.igmn: corrupt or unsupported model file"),
        "{msg}"
    );
    let out = run(&[
        "learn",
        ab.to_str().unwrap(),
        "--model",
        dir.0.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("is a directory"));
    // A bad row in the middle of a stream says how many rows were written before it.
    let mut rows = String::from("a,b\n");
    for i in 0..50 {
        rows.push_str(&format!("{},{}\n", i % 3, (i % 2) as f64 * 0.5));
    }
    rows.push_str("1,oops\n");
    let mid = dir.write("mid.csv", &rows);
    let out = run(&["score", "--model", m2, mid.to_str().unwrap()]);
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && msg.contains("50 rows were written"),
        "{msg}"
    );
}

/// `igmn concepts` on a sonar-like log with positions and a label column: one concept per
/// regime, Pioneer labels, every row echoed in order, the concept table on stderr.
#[test]
fn concepts_on_a_sonar_log() {
    let dir = Dir::new("concepts");
    let regimes = [
        [1.0, 1.3, 2.0, 5.0, 5.0, 2.0, 1.3, 1.0, 0.4, 0.4],
        [5.0, 5.0, 5.0, 5.0, 5.0, 2.0, 1.3, 1.0, 0.4, 0.4],
    ];
    let mut csv = String::from("s0,s1,s2,s3,s4,s5,s6,s7,vl,vr,x,y,place\n");
    for t in 0..240 {
        let r = (t / 60) % 2;
        let row: Vec<String> = regimes[r]
            .iter()
            .enumerate()
            .map(|(i, v)| format!("{}", v + 0.01 * ((t as f64) * 0.7 + i as f64).sin()))
            .collect();
        csv.push_str(&format!(
            "{},{},{},{}\n",
            row.join(","),
            t as f64 * 0.1,
            r,
            ["hall", "door"][r]
        ));
    }
    // Ranges: sonars 0.1–5 m, wheels ±0.5 m/s (and the position columns, not learned).
    let ranges = dir.write(
        "r.csv",
        "s0,s1,s2,s3,s4,s5,s6,s7,vl,vr,x,y,place\n0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,-0.5,-0.5,0,0,0\n5,5,5,5,5,5,5,5,0.5,0.5,30,2,1\n",
    );
    let data = dir.write("log.csv", &csv);
    let out = bin()
        .args([
            "concepts",
            data.to_str().unwrap(),
            "--regions",
            "sonar:0-7,wheels:8-9",
            "--position",
            "x,y",
            "--ignore",
            "place",
            "--ranges",
            ranges.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let text = ok(&out);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 241);
    assert!(lines[0].ends_with(",place,concept,label,posterior"));
    assert!(lines[1].contains(",hall,0,corridor,"), "{}", lines[1]);
    assert!(lines[61].contains(",door,1,bifurcation,"), "{}", lines[61]);
    let table = String::from_utf8_lossy(&out.stderr);
    assert!(
        table.contains("2 concepts") && table.contains("corridor"),
        "{table}"
    );
    // Without --ignore the label column is an error, not silently learned or dropped.
    let bad = bin()
        .args([
            "concepts",
            data.to_str().unwrap(),
            "--regions",
            "sonar:0-7,wheels:8-9",
            "--position",
            "x,y",
            "--range-from-data",
        ])
        .output()
        .unwrap();
    assert!(!bad.status.success());
}

/// What a new user met (second review): --ignore with either source of ranges, an --ignore that
/// contradicts the model, recall without --given, tune on a labelled file and into a closed
/// pipe, an error on the first row leaving stdout empty, an empty summary.
#[test]
fn second_review_findings() {
    let dir = Dir::new("review");
    let mut csv = String::from("u,v,label\n");
    for i in 0..300 {
        let c = i % 3;
        let t = i as f64;
        csv.push_str(&format!(
            "{},{},{}\n",
            4.0 * c as f64 + 0.3 * (t * 0.37).sin(),
            (t * 0.91).cos(),
            ["a", "b", "c"][c]
        ));
    }
    let data = dir.write("blobs.csv", &csv);
    let data = data.to_str().unwrap();
    let m = dir.path("m.igmn");
    let m = m.to_str().unwrap();
    ok(&run(&[
        "learn",
        data,
        "--model",
        m,
        "--range-from-data",
        "--ignore",
        "label",
        "--quiet",
    ]));
    let ranges = dir.write("r.csv", "u,v\n-1,-1.5\n10,1.5\n");
    let m2 = dir.path("m2.igmn");
    ok(&run(&[
        "learn",
        data,
        "--model",
        m2.to_str().unwrap(),
        "--ranges",
        ranges.to_str().unwrap(),
        "--ignore",
        "label",
        "--quiet",
    ]));
    // An ignore of a learned column is an error, not silently dropped.
    let nums = dir.write("n.csv", "u,v\n0,0\n1,1\n");
    let out = run(&[
        "learn",
        nums.to_str().unwrap(),
        "--model",
        m,
        "--ignore",
        "v",
    ]);
    assert!(
        !out.status.success()
            && String::from_utf8_lossy(&out.stderr).contains("cannot be --ignore'd")
    );
    // An unknown region lists the model's regions.
    let out = run(&[
        "recall",
        "--model",
        m,
        "--given",
        "q",
        "--predict",
        "u",
        data,
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("the model's regions are: u, v"));
    // Recall with no given region: the prior mixture, no panic.
    let out = run(&["recall", "--model", m, "--predict", "u", data]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // tune on a labelled file; into a closed pipe it exits quietly.
    let out = run(&["tune", data, "--ignore", "label"]);
    ok(&out);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--ignore label"));
    // Or with the label learned as classes, as `learn --classes` would: the recommended
    // command says so and runs as printed.
    let out = run(&["tune", data, "--classes", "label"]);
    ok(&out);
    let advice = String::from_utf8_lossy(&out.stderr).to_string();
    let cmd = advice
        .lines()
        .find_map(|l| l.trim().strip_prefix("igmn learn "))
        .expect("a recommended command");
    assert!(cmd.contains("--classes label"), "{cmd}");
    let mc = dir.path("mc.igmn");
    let cmd = cmd.replace("MODEL", mc.to_str().unwrap());
    let mut args: Vec<&str> = vec!["learn"];
    args.extend(cmd.split_whitespace());
    args.push("--quiet");
    ok(&run(&args));
    assert!(components_of(mc.to_str().unwrap()) > 0);
    let json = ok(&run(&[
        "inspect",
        "--model",
        mc.to_str().unwrap(),
        "--json",
    ]));
    assert!(
        json.contains("\"label\""),
        "a class region named label: {json}"
    );
    let both = run(&["tune", data, "--classes", "label", "--ignore", "label"]);
    assert!(!both.status.success());
    assert!(String::from_utf8_lossy(&both.stderr).contains("both a --classes column"));
    let mut child = bin()
        .args(["tune", data, "--ignore", "label", "--quiet"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert!(
        !String::from_utf8_lossy(&out.stderr).contains("panicked"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A bad first row: nothing on stdout.
    let bad = dir.write("bad.csv", "u,v,label\n,1,a\n");
    let out = run(&["score", "--model", m, bad.to_str().unwrap()]);
    assert!(!out.status.success() && out.stdout.is_empty());
    // An empty file cannot be summarised.
    let empty = dir.write("e.csv", "u,v,label\n");
    assert!(
        !run(&["score", "--model", m, empty.to_str().unwrap(), "--summary"])
            .status
            .success()
    );
    // The continuing message names the flag that was given.
    let out = run(&[
        "learn",
        data,
        "--model",
        m,
        "--range-from-data",
        "--ignore",
        "label",
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--range-from-data would be ignored"));
}

/// The first `lines` lines of the Intel Research Lab log (datasets/carmen), as text.
fn intel_excerpt(lines: usize) -> String {
    use std::io::Read;
    let f = std::fs::File::open(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../datasets/carmen/intel-corrected.log.gz"
    ))
    .unwrap();
    let mut s = String::new();
    flate2::read::GzDecoder::new(f)
        .read_to_string(&mut s)
        .unwrap();
    s.lines().take(lines).map(|l| format!("{l}\n")).collect()
}

#[test]
fn map_writes_a_ros_map_server_pair_from_a_carmen_log() {
    let dir = Dir::new("map");
    let log = dir.write("intel.log", &intel_excerpt(3000));
    let out = dir.path("out");
    let o = run(&[
        "map",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--evaluate",
        "--resolution",
        "0.1",
    ]);
    let text = ok(&o);
    assert!(
        text.contains("scans: ") && text.contains("corrected: ATE"),
        "{text}"
    );
    // PGM: binary P5, width × height grey bytes after the header.
    let pgm = std::fs::read(out.join("map.pgm")).unwrap();
    let head = String::from_utf8_lossy(&pgm[..40]).to_string();
    let mut parts = head.lines();
    assert_eq!(parts.next(), Some("P5"));
    assert!(parts.next().unwrap().starts_with('#'));
    let dims: Vec<usize> = parts
        .next()
        .unwrap()
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(parts.next(), Some("255"));
    let header_len = head.lines().take(4).map(|l| l.len() + 1).sum::<usize>();
    assert_eq!(pgm.len(), header_len + dims[0] * dims[1]);
    // YAML: the origin is the lower-left corner of the grid, which spans the components
    // (mean ± 3σ): compare with components.csv.
    let yaml = std::fs::read_to_string(out.join("map.yaml")).unwrap();
    assert!(
        yaml.contains("image: map.pgm") && yaml.contains("resolution: 0.1"),
        "{yaml}"
    );
    let origin: Vec<f64> = yaml
        .lines()
        .find_map(|l| l.strip_prefix("origin: ["))
        .unwrap()
        .trim_end_matches(']')
        .split(',')
        .map(|v| v.trim().parse().unwrap())
        .collect();
    let comps = std::fs::read_to_string(out.join("components.csv")).unwrap();
    let (mut lx, mut ly) = (f64::INFINITY, f64::INFINITY);
    for row in comps.lines().skip(1) {
        let v: Vec<f64> = row.split(',').map(|x| x.parse().unwrap()).collect();
        lx = lx.min(v[0] - 3.0 * v[2].sqrt());
        ly = ly.min(v[1] - 3.0 * v[4].sqrt());
    }
    assert!(
        (origin[0] - lx).abs() < 1e-9 && (origin[1] - ly).abs() < 1e-9,
        "{origin:?}"
    );
    assert_eq!(origin[2], 0.0);
    // trajectory.csv: one row per scan of the excerpt.
    let scans = intel_excerpt(3000)
        .lines()
        .filter(|l| l.starts_with("FLASER"))
        .count();
    let traj = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert_eq!(traj.lines().count(), scans + 1);
    assert!(traj.starts_with("timestamp,x,y,theta\n"));
    // trajectory.tum: the same poses, `timestamp x y z qx qy qz qw` with a unit quaternion.
    let tum = std::fs::read_to_string(out.join("trajectory.tum")).unwrap();
    assert_eq!(tum.lines().count(), scans);
    for l in tum.lines() {
        let v: Vec<f64> = l.split(' ').map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), 8);
        assert!((v[6].hypot(v[7]) - 1.0).abs() < 1e-9 && v[3] == 0.0, "{l}");
    }
    // The no-return value was found in the log, and the summary says so.
    assert!(
        text.contains("are no return (the log's no-return value"),
        "{text}"
    );
    // The other novelty criteria are flags too.
    let o = run(&[
        "map",
        log.to_str().unwrap(),
        "--out",
        dir.path("beta").to_str().unwrap(),
        "--beta",
        "0.05",
        "-q",
    ]);
    assert!(ok(&o).contains("components: "));
    // A garbled log: an error with the line number, nothing written.
    let bad = dir.write("bad.log", "ODOM 0 0 0 0 0 0 1 h 1\nFLASER 3 1 2\n");
    let o = run(&[
        "map",
        bad.to_str().unwrap(),
        "--out",
        dir.path("o2").to_str().unwrap(),
    ]);
    fails_with(&o, "line 2");
    assert!(!dir.path("o2").join("map.pgm").exists());
}

#[test]
fn the_paper_preset_measures_the_last_regions_error_and_keeps_every_component() {
    let d = Dir::new("preset");
    let data = d.write("sine.csv", &sine_csv(500));
    let model = d.path("m.igmn");
    let (data, model) = (data.to_str().unwrap(), model.to_str().unwrap());
    ok(&run(&[
        "learn",
        data,
        "--model",
        model,
        "--range-from-data",
        "--preset",
        "paper",
        "--quiet",
    ]));
    let json: serde_json::Value =
        serde_json::from_str(&ok(&run(&["inspect", "--model", model, "--json"]))).unwrap();
    let c = &json["config"];
    assert_eq!(c["error_regions"], serde_json::json!(["y"]), "{c}");
    assert_eq!(c["removal"], "off");
    assert_eq!(c["spread"], "range");
    // Explicit options apply on top of the preset.
    ok(&run(&[
        "learn",
        data,
        "--model",
        model,
        "--new",
        "--range-from-data",
        "--preset",
        "paper",
        "--error-regions",
        "x,y",
        "--spread",
        "variance",
        "--recency",
        "0.05",
        "--quiet",
    ]));
    let json: serde_json::Value =
        serde_json::from_str(&ok(&run(&["inspect", "--model", model, "--json"]))).unwrap();
    let c = &json["config"];
    assert_eq!(c["error_regions"], serde_json::json!(["x", "y"]));
    assert_eq!(c["spread"], "variance");
    assert_eq!(c["recency"], 0.05);
    // An unknown region is a usage error naming it, and writes nothing.
    let _ = std::fs::remove_file(model);
    let o = run(&[
        "learn",
        data,
        "--model",
        model,
        "--range-from-data",
        "--error-regions",
        "nope",
        "--quiet",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("nope"));
    assert!(!std::path::Path::new(model).exists());
}

/// Σ sp over the model's components (with removal off: every row learned adds 1).
fn rows_seen(model: &Path) -> f64 {
    let o = run(&["inspect", "--model", model.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&ok(&o)).unwrap();
    v["components"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["sp"].as_f64().unwrap())
        .sum()
}

/// Starts `model` from `data` with removal off (so that Σ sp counts the rows learned).
fn start_model(data: &Path, model: &Path) {
    // The paper's δ and error test: many components, so that a 100,000-row continuation runs
    // long enough (seconds) to be interrupted.
    ok(&run(&[
        "learn",
        data.to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--range-from-data",
        "--delta",
        "0.01",
        "--eps-max",
        "0.1",
        "--removal",
        "off",
        "-q",
    ]));
}

/// `igmn learn DATA --model MODEL -q EXTRA…`, continuing the model.
fn learn_cmd(data: &Path, model: &Path, extra: &[&str]) -> Command {
    let mut c = bin();
    c.args([
        "learn",
        data.to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "-q",
    ])
    .args(extra)
    .stdout(Stdio::piped())
    .stderr(Stdio::piped());
    c
}

/// Waits until the lock file names process `pid` (that writer has taken the lock).
fn wait_for_lock(model: &Path, pid: u32) {
    let lock = model.with_file_name(format!(
        "{}.lock",
        model.file_name().unwrap().to_string_lossy()
    ));
    for _ in 0..400 {
        if std::fs::read_to_string(&lock).is_ok_and(|s| s.starts_with(&format!("process {pid} "))) {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    panic!("the first writer never took the lock");
}

#[test]
fn two_writers_on_one_model_lose_nothing() {
    let d = Dir::new("lock");
    let big = d.write("big.csv", &sine_csv(30_000));
    let small = d.write("small.csv", &sine_csv(500));
    let model = d.path("m.igmn");
    start_model(&small, &model);
    // A second writer without --wait fails at once, naming the file and the holder, while the
    // first goes on and saves all its rows.
    let first = learn_cmd(&big, &model, &[]).spawn().unwrap();
    wait_for_lock(&model, first.id());
    let second = learn_cmd(&small, &model, &[]).output().unwrap();
    fails_with(&second, "is being written by another process (process ");
    assert!(String::from_utf8_lossy(&second.stderr).contains("m.igmn"));
    let first = first.wait_with_output().unwrap();
    ok(&first);
    let seen = rows_seen(&model);
    assert!((seen - 30_500.0).abs() < 1e-3, "{seen}");
    // With --wait the second writer continues the model once the first has saved: the model
    // has seen every row both reported.
    let first = learn_cmd(&big, &model, &[]).spawn().unwrap();
    wait_for_lock(&model, first.id());
    let second = learn_cmd(&small, &model, &["--wait", "120"])
        .output()
        .unwrap();
    ok(&first.wait_with_output().unwrap());
    ok(&second);
    let seen = rows_seen(&model);
    assert!((seen - 61_000.0).abs() < 1e-3, "{seen}");
    // Readers take no lock: inspect works while a writer runs.
    let first = learn_cmd(&small, &model, &[]).spawn().unwrap();
    ok(&run(&["inspect", "--model", model.to_str().unwrap()]));
    ok(&first.wait_with_output().unwrap());
}

#[test]
fn a_writer_killed_mid_run_leaves_the_old_model_and_no_lock() {
    let d = Dir::new("kill");
    let big = d.write("big.csv", &sine_csv(100_000));
    let small = d.write("small.csv", &sine_csv(300));
    let model = d.path("m.igmn");
    start_model(&small, &model);
    let before = std::fs::read(&model).unwrap();
    let mut writer = learn_cmd(&big, &model, &[]).spawn().unwrap();
    wait_for_lock(&model, writer.id());
    std::thread::sleep(std::time::Duration::from_millis(200));
    writer.kill().unwrap(); // SIGKILL on Unix
    writer.wait().unwrap();
    assert_eq!(
        std::fs::read(&model).unwrap(),
        before,
        "the model on disk changed"
    );
    // The next writer starts at once (no --wait): the lock died with the process.
    let t = std::time::Instant::now();
    ok(&learn_cmd(&small, &model, &[]).output().unwrap());
    assert!(t.elapsed().as_secs_f64() < 30.0);
    let seen = rows_seen(&model);
    assert!((seen - 600.0).abs() < 1e-3, "{seen}");
}

/// The third review's findings (issue: defaults, and what a new user hit): each failed before.
#[test]
fn third_pass_findings() {
    let dir = Dir::new("third");
    let s = |p: &PathBuf| p.to_str().unwrap().to_string();
    let data = s(&dir.write("d.csv", &sine_csv(300)));
    let model = s(&dir.path("m.igmn"));
    ok(&run(&[
        "learn",
        &data,
        "--model",
        &model,
        "--range-from-data",
        "-q",
    ]));
    let before = std::fs::read(&model).unwrap();

    // recall without --given uses every other region the file has (x), not nothing.
    let text = ok(&run(&[
        "recall",
        "--model",
        &model,
        "--predict",
        "y",
        &data,
    ]));
    let (head, rows) = parse_csv(&text);
    assert_eq!(head, ["x", "y", "y_recalled", "y_recalled_std"]);
    let spread = rows.iter().map(|r| r[2]).fold(f64::NEG_INFINITY, f64::max)
        - rows.iter().map(|r| r[2]).fold(f64::INFINITY, f64::min);
    assert!(spread > 1.0, "the recall follows x: {spread}");
    let only_y = s(&dir.write("y.csv", "y\n0.5\n"));
    fails_with(
        &run(&["recall", "--model", &model, "--predict", "y", &only_y]),
        "--given",
    );

    // -o/--output: the same CSV as standard output; an error leaves no file behind.
    let out = s(&dir.path("out.csv"));
    ok(&run(&[
        "recall",
        "--model",
        &model,
        "--predict",
        "y",
        &data,
        "-o",
        &out,
    ]));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), text);
    let scored = ok(&run(&["score", "--model", &model, &data, "-q"]));
    ok(&run(&[
        "score", "--model", &model, &data, "-q", "--output", &out,
    ]));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), scored);
    let clustered = ok(&run(&["cluster", "--model", &model, &data, "--only"]));
    ok(&run(&[
        "cluster", "--model", &model, &data, "--only", "-o", &out,
    ]));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), clustered);
    let bad = s(&dir.write("bad.csv", "x,y\n0.1,0.2\nnope,0.3\n"));
    let failed = s(&dir.path("failed.csv"));
    fails_with(
        &run(&["score", "--model", &model, &bad, "-o", &failed]),
        "line 3",
    );
    assert!(!Path::new(&failed).exists(), "no half-written output");
    fails_with(
        &run(&[
            "score",
            "--model",
            &model,
            &data,
            "-o",
            &s(&dir.path("no/such/out.csv")),
        ]),
        "cannot be written",
    );

    // learn checks where the model goes before reading a row: the bad row at line 3 is never
    // reached.
    fails_with(
        &run(&[
            "learn",
            &bad,
            "--model",
            &s(&dir.path("no/such/m.igmn")),
            "--range-from-data",
        ]),
        "cannot be written",
    );
    // A data file given as --model is neither continued nor overwritten, unless --new --force.
    let csv_model = s(&dir.write("looks.csv", "x,y\n1,2\n"));
    for extra in [&[][..], &["--new", "--range-from-data"][..]] {
        let mut args = vec!["learn", &data, "--model", &csv_model];
        args.extend_from_slice(extra);
        fails_with(&run(&args), "not an igmn model file");
        assert_eq!(std::fs::read_to_string(&csv_model).unwrap(), "x,y\n1,2\n");
    }
    ok(&run(&[
        "learn",
        &data,
        "--model",
        &csv_model,
        "--new",
        "--force",
        "--range-from-data",
        "-q",
    ]));
    ok(&run(&["inspect", "--model", &csv_model, "--summary"]));

    // δ is blamed for δ's mistakes.
    for d in ["0", "NaN", "-1"] {
        fails_with(
            &run(&[
                "learn",
                &data,
                "--model",
                &s(&dir.path("d.igmn")),
                "--new",
                "--range-from-data",
                "--delta",
                d,
            ]),
            "--delta must be a number > 0",
        );
    }
    fails_with(
        &run(&[
            "learn",
            &data,
            "--model",
            &s(&dir.path("d.igmn")),
            "--new",
            "--range-from-data",
            "--delta",
            "1e300",
        ]),
        "--delta 1e300 with column",
    );
    fails_with(
        &run(&["compact", "--model", &model, "--max-cost", "-1"]),
        "--max-cost",
    );
    assert_eq!(std::fs::read(&model).unwrap(), before, "model unchanged");

    // A model remembers --ignore: continuing it on the same labelled file needs no --ignore.
    let labelled = s(&dir.write("lab.csv", "x,y,label\n0.1,0.2,a\n0.3,0.1,b\n-0.2,0.4,a\n"));
    let lm = s(&dir.path("lab.igmn"));
    ok(&run(&[
        "learn",
        &labelled,
        "--model",
        &lm,
        "--range-from-data",
        "--ignore",
        "label",
        "-q",
    ]));
    ok(&run(&["learn", &labelled, "--model", &lm, "-q"]));
    let text = ok(&run(&["inspect", "--model", &lm]));
    assert!(text.contains("note igmn.ignore: label"), "{text}");
    assert_eq!(
        ok(&run(&["inspect", "--model", &lm, "--json"]))
            .matches("\"igmn.ignore\": \"label\"")
            .count(),
        1
    );

    // A header-only file continuing a model: a warning with this run's counts, no save.
    let empty = s(&dir.write("empty.csv", "x,y\n"));
    let o = run(&["learn", &empty, "--model", &model]);
    assert!(o.status.success());
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(
        msg.contains("no data rows") && !msg.contains("created"),
        "{msg}"
    );
    assert_eq!(std::fs::read(&model).unwrap(), before, "model unchanged");
    // A second run's churn warning counts that run's components, not the model's lifetime.
    let o = run(&["learn", &data, "--model", &model]);
    let msg = String::from_utf8_lossy(&o.stderr);
    if msg.contains("this run created") {
        assert!(msg.contains("over 300 rows"), "{msg}");
    }

    // A value far outside its domain is learned, with one warning naming it in exponent form.
    let far = s(&dir.write("far.csv", "x,y\n0.5,0.4\n1e150,0.1\n-0.5,-0.4\n"));
    let o = run(&["learn", &far, "--model", &model]);
    assert!(o.status.success());
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(
        msg.contains("1 row held values") && msg.contains("line 3") && msg.contains("1e150"),
        "{msg}"
    );

    // A folder as data, and gzipped data.
    fails_with(
        &run(&["score", "--model", &model, dir.0.to_str().unwrap()]),
        "is a directory",
    );
    let gz = dir.path("d.csv.gz");
    {
        use std::io::Write as _;
        let mut e = flate2::write::GzEncoder::new(
            std::fs::File::create(&gz).unwrap(),
            flate2::Compression::fast(),
        );
        e.write_all(std::fs::read(&data).unwrap().as_slice())
            .unwrap();
        e.finish().unwrap();
    }
    assert_eq!(
        ok(&run(&["score", "--model", &model, "--summary", &s(&gz)])),
        ok(&run(&["score", "--model", &model, "--summary", &data]))
    );

    // New columns never repeat an input column's name: concepts with a `label` column, and
    // cluster --learn --ignore on a new model.
    let labelled = s(&dir.write("l.csv", "a,label,component\n0.1,x,1\n0.9,y,2\n0.5,z,3\n"));
    let text = ok(&run(&[
        "concepts",
        &labelled,
        "--ignore",
        "label,component",
        "--range-from-data",
        "-q",
    ]));
    let head: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    assert_eq!(
        head,
        [
            "a",
            "label",
            "component",
            "concept",
            "label_igmn",
            "posterior"
        ]
    );
    let text = ok(&run(&[
        "cluster",
        "--learn",
        "--model",
        &s(&dir.path("c.igmn")),
        "--range-from-data",
        "--ignore",
        "label",
        "--ignore",
        "component",
        &labelled,
        "-q",
    ]));
    assert!(
        text.starts_with("a,label,component,component_igmn,posterior\n"),
        "{text}"
    );
    let json = ok(&run(&[
        "inspect",
        "--model",
        &s(&dir.path("c.igmn")),
        "--json",
    ]));
    assert!(
        json.contains("\"columns\": [\n          \"a\"\n        ]"),
        "{json}"
    );

    // tune: on one correlated Gaussian the best δ of the first grid is its largest (0.2), so
    // the grid is extended until the best lies inside, and the recommendation is that best.
    let mut csv = String::from("a,b\n");
    let mut state = 12345u64;
    let mut uniform = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    for _ in 0..2000 {
        let r = (-2.0 * uniform().ln()).sqrt();
        let t = std::f64::consts::TAU * uniform();
        let (x, e) = (r * t.cos(), r * t.sin());
        csv.push_str(&format!("{x},{}\n", 0.8 * x + 0.6 * e));
    }
    let gauss = s(&dir.write("gauss.csv", &csv));
    let o = run(&["tune", &gauss]);
    let table = ok(&o);
    let advice = String::from_utf8_lossy(&o.stderr).to_string();
    let deltas: Vec<f64> = table
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    let best = deltas[0];
    let top = deltas.iter().copied().fold(0.0, f64::max);
    assert!(top > 0.2, "extended past 0.2: {advice}");
    let bottom = deltas.iter().copied().fold(1.0, f64::min);
    assert!(
        best > bottom && best < top,
        "the best lies inside: {best} of {deltas:?}"
    );
    assert!(
        advice.contains("edge of the grid") && advice.contains(&format!("--delta {best} ")),
        "{advice}"
    );
    assert!(advice.contains("refinement"), "{advice}");
}

/// `learn --classes` and `igmn classify`: a text label column becomes a region of indicator
/// columns, and classify recalls the class of new rows.
#[test]
fn classes_are_learned_and_classified() {
    let dir = Dir::new("classify");
    let s = |p: &PathBuf| p.to_str().unwrap().to_string();
    let blob = |i: usize| {
        let c = (i * 7) % 3;
        let t = i as f64;
        let (x, y) = [(0.0, 0.0), (4.0, 1.0), (1.0, 5.0)][c];
        (
            x + 0.8 * (t * 0.37).sin(),
            y + 0.8 * (t * 0.91).cos(),
            ["red", "green", "blue"][c],
        )
    };
    let mut train = String::from("x,y,colour\n");
    for i in 0..600 {
        let (x, y, c) = blob(i);
        train.push_str(&format!("{x},{y},{c}\n"));
    }
    let mut test = String::from("x,y,colour\n");
    let mut truth = Vec::new();
    for i in 600..900 {
        let (x, y, c) = blob(i);
        test.push_str(&format!("{x},{y},{c}\n"));
        truth.push(c);
    }
    let (train, test) = (
        s(&dir.write("train.csv", &train)),
        s(&dir.write("test.csv", &test)),
    );
    let model = s(&dir.path("m.igmn"));
    ok(&run(&[
        "learn",
        &train,
        "--model",
        &model,
        "--range-from-data",
        "--classes",
        "colour",
        "-q",
    ]));
    let json = ok(&run(&["inspect", "--model", &model, "--json"]));
    assert!(json.contains("\"colour=blue\""), "{json}");
    let out = ok(&run(&["classify", "--model", &model, &test]));
    let mut lines = out.lines();
    assert_eq!(
        lines.next().unwrap(),
        "x,y,colour,colour_predicted,p(colour=blue),p(colour=green),p(colour=red)"
    );
    let mut right = 0;
    for (line, t) in lines.zip(&truth) {
        let f: Vec<&str> = line.split(',').collect();
        let p: Vec<f64> = f[4..].iter().map(|v| v.parse().unwrap()).collect();
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-9 && p.iter().all(|&v| v >= 0.0));
        right += (f[3] == *t) as usize;
    }
    assert!(right * 10 > truth.len() * 9, "{right} of {}", truth.len());
    // The model continues on labelled rows, and scores them; a class it was not made with
    // is an error naming the line, and the model is unchanged.
    ok(&run(&["learn", &test, "--model", &model, "-q"]));
    ok(&run(&["score", "--model", &model, &test, "--summary"]));
    let before = std::fs::read(&model).unwrap();
    let bad = s(&dir.write("bad.csv", "x,y,colour\n0,0,red\n1,1,purple\n"));
    fails_with(&run(&["learn", &bad, "--model", &model]), "line 3");
    assert_eq!(std::fs::read(&model).unwrap(), before);
    // Classes need a first pass and more than one class; a model without classes has none
    // to predict.
    let o = run_stdin(
        &[
            "learn",
            "-",
            "--model",
            &s(&dir.path("n.igmn")),
            "--ranges",
            &s(&dir.write("r.csv", "x,y\n-5,-5\n10,10\n")),
            "--classes",
            "colour",
        ],
        "x,y,colour\n0,0,red\n",
    );
    fails_with(&o, "first pass");
    let one = s(&dir.write("one.csv", "x,y,colour\n0,0,red\n1,2,red\n"));
    fails_with(
        &run(&[
            "learn",
            &one,
            "--model",
            &s(&dir.path("o.igmn")),
            "--range-from-data",
            "--classes",
            "colour",
        ]),
        "nothing to tell apart",
    );
    let plain = s(&dir.path("p.igmn"));
    ok(&run(&[
        "learn",
        &train,
        "--model",
        &plain,
        "--range-from-data",
        "--ignore",
        "colour",
        "-q",
    ]));
    fails_with(
        &run(&["classify", "--model", &plain, &test]),
        "no class region",
    );
}

/// `igmn learn` over several files: in order they are one stream (bit for bit); with --jobs
/// they are learned in parallel and merged, close to the single pass.
#[test]
fn several_files_in_order_or_in_parallel() {
    let dir = Dir::new("jobs");
    let s = |p: &PathBuf| p.to_str().unwrap().to_string();
    let row = |i: usize| {
        let c = (i * 7) % 4;
        let t = i as f64;
        let (x, y) = [(-3.0, 0.0), (2.0, 2.0), (0.0, -3.0), (4.0, -2.0)][c];
        format!(
            "{},{}\n",
            x + 0.4 * (t * 0.37).sin(),
            y + 0.4 * (t * 0.91).cos()
        )
    };
    let mut all = String::from("a,b\n");
    let mut files = Vec::new();
    for f in 0..4 {
        let mut text = String::from("a,b\n");
        for i in f * 1500..(f + 1) * 1500 {
            text.push_str(&row(i));
            all.push_str(&row(i));
        }
        files.push(s(&dir.write(&format!("p{f}.csv"), &text)));
    }
    let mut held = String::from("a,b\n");
    for i in 6000..7000 {
        held.push_str(&row(i));
    }
    let held = s(&dir.write("held.csv", &held));
    let all = s(&dir.write("all.csv", &all));
    let (one, seq, par) = (
        s(&dir.path("one.igmn")),
        s(&dir.path("seq.igmn")),
        s(&dir.path("par.igmn")),
    );
    ok(&run(&[
        "learn",
        &all,
        "--model",
        &one,
        "--range-from-data",
        "-q",
    ]));
    let mut args = vec!["learn"];
    args.extend(files.iter().map(String::as_str));
    args.extend(["--model", &seq, "--range-from-data", "-q"]);
    ok(&run(&args));
    assert_eq!(
        std::fs::read(&one).unwrap(),
        std::fs::read(&seq).unwrap(),
        "files in order are one stream"
    );
    let mut args = vec!["learn"];
    args.extend(files.iter().map(String::as_str));
    args.extend(["--model", &par, "--range-from-data", "--jobs", "2", "-q"]);
    ok(&run(&args));
    let mean = |m: &str| -> f64 {
        let out = ok(&run(&["score", "--model", m, &held, "--summary"]));
        out.lines()
            .nth(1)
            .unwrap()
            .split(',')
            .nth(1)
            .unwrap()
            .parse()
            .unwrap()
    };
    let gap = mean(&one) - mean(&par);
    assert!(gap.abs() < 0.1, "merged {gap} nats per row from one pass");
    fails_with(
        &run(&["learn", &files[0], "-", "--model", &par]),
        "standard input",
    );
    fails_with(
        &run(&["learn", &files[0], "--model", &par, "--jobs", "0"]),
        "at least 1",
    );
}

/// The fourth review's findings: tune prefers settings learn will not warn about; -o errors do
/// not claim rows on standard output; failed writers leave no lock file beside a model that
/// does not exist; a truncated gzip is a read error, not "line 0"; a class model names its
/// class column.
#[test]
fn fourth_review_findings() {
    let dir = Dir::new("fourth");
    let s = |p: &PathBuf| p.to_str().unwrap().to_string();
    let data = s(&dir.write("d.csv", &sine_csv(400)));
    let model = s(&dir.path("m.igmn"));
    ok(&run(&[
        "learn",
        &data,
        "--model",
        &model,
        "--range-from-data",
        "-q",
    ]));
    // -o: nothing reached standard output, so the error does not say it did.
    let bad = s(&dir.write("bad.csv", "x,y\n0.1,0.2\nnope,0.3\n"));
    let o = run(&[
        "score",
        "--model",
        &model,
        &bad,
        "-o",
        &s(&dir.path("o.csv")),
    ]);
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && !msg.contains("standard output"),
        "{msg}"
    );
    // No lock file is left beside a model that a failed run never wrote, nor beside a CSV.
    let header_only = s(&dir.write("h.csv", "x,y\n"));
    let never = s(&dir.path("never.igmn"));
    assert!(
        !run(&[
            "learn",
            &header_only,
            "--model",
            &never,
            "--range-from-data"
        ])
        .status
        .success()
    );
    assert!(!Path::new(&format!("{never}.lock")).exists());
    assert!(!run(&["learn", &data, "--model", &bad]).status.success());
    assert!(!Path::new(&format!("{bad}.lock")).exists());
    // A truncated gzip.
    let gz = dir.path("t.csv.gz");
    {
        use std::io::Write as _;
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        e.write_all(sine_csv(20_000).as_bytes()).unwrap();
        let bytes = e.finish().unwrap();
        std::fs::write(&gz, &bytes[..bytes.len() / 2]).unwrap();
    }
    let o = run(&["score", "--model", &model, &s(&gz), "--summary"]);
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && msg.contains("truncated or damaged") && !msg.contains("line 0"),
        "{msg}"
    );
    // A class model scored on a file without its class column names that column.
    let lab = s(&dir.write("lab.csv", "a,label\n0.1,x\n0.9,y\n0.5,x\n0.3,y\n"));
    let cm = s(&dir.path("c.igmn"));
    ok(&run(&[
        "learn",
        &lab,
        "--model",
        &cm,
        "--range-from-data",
        "--classes",
        "label",
        "-q",
    ]));
    let nolab = s(&dir.write("nolab.csv", "a\n0.2\n"));
    fails_with(
        &run(&["score", "--model", &cm, &nolab]),
        "`label` is the model's class column",
    );
}
